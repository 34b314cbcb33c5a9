"""Generator of the native (C99) HSVControlSurface FMU's sources and modelDescription.

The FMU's C code has three parts, all written by this module into the FMU's
``sources/``:

- the generic FMI 2.0 layer ``fmi2_layer.c`` with its model interface
  ``fmu_model.h`` (shared with the benchmark's trivial FMU, :func:`trivial_sources`);
- the model ``hsvcs_model.c`` / ``hsvcs_model.h`` and the small dense linear
  algebra ``linalg.c`` (matrix exponential, eigenvalues);
- the generated tables: ``model_config.h`` (value references, sizes, stepper
  settings, message formats and their arguments, GUID), ``model_data.c`` (per
  configuration the modal operators of :class:`hsvcs.model.system.ReducedModel`, the fixed
  parameter values, the buckling temperature, the profile numbers of the wall
  temperatures (:class:`hsvcs.fmu.heating.ProfileTemperatures`); the input and
  parameter ranges),
  ``linalg_pade.h``
  (Pade coefficients computed exactly with fractions).

The hand-written parts live as templates in ``hsvcs/native/c/``; the variable
table, ranges, messages and stepper settings come from :mod:`hsvcs.native.spec`
(the only module here that reads the pythonfmu runtime).
"""

from __future__ import annotations

import hashlib
import math
import uuid
from collections.abc import Sequence
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path
from typing import Any
from xml.dom import minidom
from xml.etree.ElementTree import Element, SubElement, tostring

import numpy as np

from ..fmu.compiled import thermal_tables
from ..model.system import ReducedModel
from . import spec as S

TEMPLATES = Path(__file__).resolve().parent / "c"
MODEL_NAME = "HSVControlSurface"
MODEL_IDENTIFIER = "HSVControlSurfaceNative"
#: the hand-written templates copied into sources/ (besides the generated files)
LAYER_FILES = ("fmu_model.h", "fmi2_layer.c")
MODEL_FILES = (
    "hsvcs_model.h",
    "hsvcs_model.c",
    "linalg.h",
    "linalg.c",
    "edgeflow.h",
    "edgeflow.c",
    "aeroheat.h",
    "aeroheat.c",
)
#: compiled source files, in the order listed in modelDescription.xml
SOURCE_FILES = (
    "fmi2_layer.c",
    "hsvcs_model.c",
    "linalg.c",
    "edgeflow.c",
    "aeroheat.c",
    "model_data.c",
)
NU = 5  # rigid inputs alpha, alpha_dot, alpha_ddot, h_dot, h_ddot
#: the Real parameters (RPAR_* tables, hsvcs_model.c's rpar): the four baked ones, then
#: thermal_step (range-checked only), then damping_ratio (baked: the structural damping)
REAL_PARAMETERS = ("taper", "sweep", "plate_thickness", "pivot", "thermal_step", "damping_ratio")


def baked_damping_ratio(model: ReducedModel) -> float | None:
    """The one damping ratio zeta of ``model``'s retained modes that the FMU parameter
    ``damping_ratio`` stands for, None when ``[damping] zeta`` is a per-mode list with
    different values (then no value of the parameter equals the baked damping)."""
    z = model.damping_ratio
    return float(z[0]) if z.size and bool(np.all(z == z[0])) else None


def _damping_text(model: ReducedModel) -> str:
    """The baked damping as the native FMU's messages name it."""
    z = baked_damping_ratio(model)
    if z is not None:
        return repr(z)
    return "per mode [" + ", ".join(f"{v:g}" for v in model.damping_ratio) + "]"


@dataclass(frozen=True)
class BakedConfig:
    """One configuration baked into the FMU: its name (the ``config`` value) and model."""

    name: str
    model: ReducedModel
    source: str  # file it was read from


def load_configs(configs: Sequence[str | Path], models_dir: Path) -> list[BakedConfig]:
    """Build the models of ``configs``: names of ``models_dir/<name>.toml`` or TOML paths."""
    from ..model.system import load_model

    out: list[BakedConfig] = []
    for c in configs:
        p = Path(c).expanduser()
        if not p.is_file():
            cand = models_dir / f"{c}.toml"
            if not cand.is_file():
                shipped = ", ".join(sorted(q.stem for q in models_dir.glob("*.toml")))
                raise FileNotFoundError(
                    f"--config {c!r}: no such file and not a shipped "
                    f"configuration (shipped: {shipped})"
                )
            p = cand
        name = p.stem
        if any(b.name == name for b in out):
            raise ValueError(f"--config {c!r}: two configurations named {name!r}")
        model = load_model(p)
        assert model.theory in S.AERO_NATIVE, model.theory
        out.append(BakedConfig(name, model, str(p)))
    if not out:
        raise ValueError("no configuration to bake (give at least one --config)")
    return out


# ---------------------------------------------------------------- C helpers


def _f(x: float) -> str:
    """A C double literal that reads back exactly (Python's shortest repr)."""
    x = float(x)
    if not math.isfinite(x):
        raise ValueError(f"non-finite value {x!r} in the generated tables")
    r = repr(x)
    return r if ("." in r or "e" in r or "inf" in r) else r + ".0"


def _cstr(s: str) -> str:
    """A C string literal."""
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'


def _array(name: str, a: np.ndarray, per_line: int = 4) -> str:
    flat = [_f(v) for v in np.asarray(a, dtype=float).ravel()]
    lines = [", ".join(flat[i : i + per_line]) for i in range(0, len(flat), per_line)]
    return f"static const double {name}[{len(flat)}] = {{\n    " + ",\n    ".join(lines) + "\n};\n"


def _range(s: S.VarSpec) -> tuple[int, int, int, int, float, float]:
    return (
        int(s.min is not None),
        int(s.max is not None),
        int(s.min_exclusive),
        int(s.max_exclusive),
        0.0 if s.min is None else float(s.min),
        0.0 if s.max is None else float(s.max),
    )


def _list(ctype: str, name: str, values: Sequence[str]) -> str:
    return f"const {ctype} {name}[{len(values)}] = {{{', '.join(values)}}};\n"


def pade_header() -> str:
    """linalg_pade.h: diagonal Pade coefficients b_j of degrees 3, 5, 7, 9, 13 and
    the 1-norm bounds theta_m of Higham (2005), Table 2.3 (double precision)."""
    degrees = (3, 5, 7, 9, 13)
    theta = (
        1.495585217958292e-2,
        2.539398330063230e-1,
        9.504178996162932e-1,
        2.097847961257068e0,
        5.371920351148152e0,
    )
    rows = []
    for m in degrees:
        # p_m(x) = sum_j (2m - j)! m! / ((2m)! j! (m - j)!) x^j, padded to 14 entries
        b = [
            Fraction(
                math.factorial(2 * m - j) * math.factorial(m),
                math.factorial(2 * m) * math.factorial(j) * math.factorial(m - j),
            )
            for j in range(m + 1)
        ]
        vals = [_f(float(x)) for x in b] + ["0.0"] * (14 - len(b))
        rows.append("    {" + ", ".join(vals) + "}")
    return (
        "/* linalg_pade.h -- generated by hsvcs.native.generator: coefficients of the\n"
        " * diagonal Pade approximants r_m = p_m(x) / p_m(-x) of exp(x) and the 1-norm\n"
        " * bounds theta_m below which r_m is exact to double precision. */\n"
        "#ifndef HSVN_LINALG_PADE_H\n#define HSVN_LINALG_PADE_H\n"
        f"#define PADE_NDEG {len(degrees)}\n"
        f"static const int PADE_DEGREE[PADE_NDEG] = {{{', '.join(map(str, degrees))}}};\n"
        f"static const double PADE_THETA[PADE_NDEG] = {{{', '.join(_f(t) for t in theta)}}};\n"
        "static const double PADE_COEF[PADE_NDEG][14] = {\n" + ",\n".join(rows) + "\n};\n"
        "#endif\n"
    )


# ------------------------------------------------------------ the tables


@dataclass(frozen=True)
class Layout:
    """Value references of the native FMU: the common table (vr = position),
    then the continuous states x[1..nx] and their derivatives."""

    specs: tuple[S.VarSpec, ...]
    n_exposed: int
    nmax: int

    @property
    def vr(self) -> dict[str, int]:
        return {s.name: i for i, s in enumerate(self.specs)}

    @property
    def nx(self) -> int:
        return 2 * self.nmax

    @property
    def vr_x1(self) -> int:
        return len(self.specs)

    @property
    def vr_dx1(self) -> int:
        return len(self.specs) + self.nx


def layout(configs: Sequence[BakedConfig], n_exposed: int) -> Layout:
    """The variable layout for ``configs`` with Q[k], q_modal[k] exposed for k <= ``n_exposed``."""
    specs = tuple(S.variable_specs(n_exposed))
    inputs = [s.name for s in specs if s.causality == "input"]
    if [s.name for s in specs[: len(inputs)]] != inputs:
        raise AssertionError("the inputs must come first in the variable table")
    if inputs[:NU] != ["alpha", "alpha_dot", "alpha_ddot", "h_dot", "h_ddot"]:
        raise AssertionError(f"unexpected rigid inputs {inputs[:NU]}")
    return Layout(specs, n_exposed, max(int(c.model.n) for c in configs))


def model_config_h(lay: Layout, configs: Sequence[BakedConfig], guid: str, default: int) -> str:
    """model_config.h: sizes, value references, thresholds and message formats."""
    vr = lay.vr
    N = lay.n_exposed
    names = [s.name for s in lay.specs if s.causality == "input"]
    msg = S.messages()
    # the layout hsvcs_model.c relies on: tip, Q[1..N], lift, moment, q_modal[1..N], margin
    assert vr["Q[1]"] == vr["tip_displacement"] + 1 and vr["lift"] == vr["Q[1]"] + N
    assert vr["pivot_moment"] == vr["lift"] + 1 and vr["q_modal[1]"] == vr["pivot_moment"] + 1
    assert vr["stability_margin"] == vr["q_modal[1]"] + N
    assert [vr[p] for p in ("taper", "sweep", "plate_thickness", "pivot")] == list(
        range(vr["taper"], vr["taper"] + 4)
    )
    assert vr["piston_order"] == vr["n_modes"] + 1
    # the wall temperatures: consecutive, in ProfileTemperatures.outputs' order
    tw = [vr[k] for k in S.THERMAL_OUTPUT_NAMES]
    assert tw == list(range(tw[0], tw[0] + 4)), tw
    assert S.HEATING_NATIVE == ("prescribed", "aerodynamic"), S.HEATING_NATIVE
    assert S.AERO_NATIVE == tuple(S.THEORIES), S.THEORIES  # HsvConfig.local_theory
    d = {
        "MODEL_GUID": _cstr(guid),
        "NMAX": lay.nmax,
        "MODEL_NX": lay.nx,
        "N_EXPOSED": N,
        "NU": NU,
        "NIN": len(names),
        "NCFG": len(configs),
        "CFG_DEFAULT": default,
        "IN_ALPHA": vr["alpha"],
        "IN_MACH": vr["mach"],
        "IN_Q": vr["q_inf"],
        "IN_T": vr["delta_T"],
        "IN_A": vr["a_inf"],
        "VR_TIP": vr["tip_displacement"],
        "VR_Q1": vr["Q[1]"],
        "VR_LIFT": vr["lift"],
        "VR_MOMENT": vr["pivot_moment"],
        "VR_QM1": vr["q_modal[1]"],
        "VR_MARGIN": vr["stability_margin"],
        "VR_BUCKLED": vr["buckled"],
        "VR_CONFIG": vr["config"],
        "VR_TAPER": vr["taper"],
        "VR_PIVOT": vr["pivot"],
        "VR_NMODES": vr["n_modes"],
        "VR_ORDER": vr["piston_order"],
        "VR_PROFILE": vr["temperature_profile"],
        "VR_TWALL": vr[S.THERMAL_OUTPUT_NAMES[0]],
        "VR_HEATING": vr["heating"],
        "VR_AERO": vr["aero_theory"],
        "VR_TSTEP": vr["thermal_step"],
        "VR_ZETA": vr["damping_ratio"],
        "NTWALL": len(S.THERMAL_OUTPUT_NAMES),
        "NRPAR": len(REAL_PARAMETERS),
        "VR_X1": lay.vr_x1,
        "VR_DX1": lay.vr_dx1,
        "MACH_MIN_VALUE": _f(S.MACH_MIN),
        "MACH_THICKNESS_MAX_VALUE": _f(S.MACH_THICKNESS_MAX),
        "MACH_ALPHA_MAX_VALUE": _f(S.MACH_ALPHA_MAX),
    }
    g = S.grid_settings()
    d.update(
        {
            "GRID_TOL": _f(g["tol"]),
            "GRID_DT0": _f(g["dt0"]),
            "GRID_MAX_HALVINGS": int(g["max_halvings"]),
            "GRID_T_CHECK_FRACTION": _f(g["t_check_fraction"]),
            "STEP_KEY_BITS": int(g["step_key_bits"]),
            "NWARN": len(S.WARNING_KINDS),
            "NPROFILES": len(S.PROFILES),
            "NHEATING": len(S.HEATING_MODES),
            "NAERO": len(S.THEORIES),
        }
    )
    kinds = [k.upper() for k in S.WARNING_KINDS]
    if set(kinds) != {"MACH_LOW", "MACH_THICKNESS", "MACH_ALPHA", "BUCKLED"}:
        raise AssertionError(f"warning kinds {S.WARNING_KINDS}: hsvcs_model.c knows four")
    d.update({f"W_{k}": i for i, k in enumerate(kinds)})
    lines = [
        "/* model_config.h -- generated by hsvcs.native.generator: sizes, value",
        " * references, stepper settings and message formats of the HSVControlSurface",
        " * native FMU. The messages are generated from the pythonfmu FMU's own",
        " * message code (hsvcs.native.spec); MSG_WARN_*_ARGS(R) are their arguments",
        " * over the locals mach, alpha, delta_T, tau_w, t_buckling and char R[][40]. */",
        "#ifndef HSVN_MODEL_CONFIG_H",
        "#define HSVN_MODEL_CONFIG_H",
    ]
    lines += [f"#define {k} {v}" for k, v in d.items()]
    for k, m in msg.items():
        lines.append(f"#define MSG_{k.upper()} {_cstr(m.fmt)}")
        if k.startswith("warn_"):
            if not m.args or len(m.args) > 4:
                raise AssertionError(
                    f"warning {k} has {len(m.args)} values; hsvcs_model.c passes 1 to 4 "
                    f"(char R[4][40] in warnings())"
                )
            lines.append(
                f"#define MSG_{k.upper()}_ARGS(R) "
                + ", ".join(
                    f"fmu_repr(({e}), R[{i}])" if kind == "r" else f"({e})"
                    for i, (e, kind) in enumerate(m.args)
                )
            )
    lines.append("#endif")
    return "\n".join(lines) + "\n"


#: bound of the thermal steps of one field update (aeroheat.c: dt / MAX_SUBSTEP above it
#: is an error, not a loop)
HEAT_MAX_STEPS = 1 << 20


def thermal_coupling(model: ReducedModel) -> Any:
    """The :class:`hsvcs.model.coupling.ThermalCoupling` the pythonfmu FMU's aerodynamic
    mode builds for ``model`` (:class:`hsvcs.fmu.heating.AerodynamicHeating`)."""
    from ..model.coupling import ThermalCoupling

    return ThermalCoupling.of(model)


def edgeflow_data_h(configs: Sequence[BakedConfig]) -> str:
    """edgeflow_data.h: the gas constants of :mod:`hsvcs.model.edgeflow`, the per-regime
    factors of Eckert's flux and the ROS2 settings of :mod:`hsvcs.model.heating`, and the
    sizes of the baked thermal models (aeroheat.c)."""
    from ..model import aero as AE
    from ..model import edgeflow as E
    from ..model import heating as H

    cps = [thermal_coupling(b.model) for b in configs]
    (k0, n0, r0), (k1, n1, r1) = H._SPAN_FACTORS  # laminar, turbulent
    d = {
        "EDGE_GAMMA": _f(E.GAMMA),
        "EDGE_R": _f(E.R_AIR),
        "HEAT_ROS2_GAMMA": _f(H._ROS2_GAMMA),
        "HEAT_MAX_SUBSTEP": _f(H.MAX_SUBSTEP),
        "HEAT_MAX_STEPS": HEAT_MAX_STEPS,
        "HEAT_NCELLS_MAX": max([c.thermal.n_cells for c in cps], default=2),
        "HEAT_NKT_MAX": max([c.degree + 1 for c in cps], default=1),
        # local piston theory (hsvcs.model.aero): the secant's smallest |alpha| [rad] and
        # the edge Mach number of the near-sonic warning
        "LOCAL_ALPHA_SECANT_MIN": _f(AE.ALPHA_SECANT_MIN),
        "LOCAL_SECANT_HALVINGS": int(AE.ALPHA_SECANT_HALVINGS),
        "LOCAL_MACH_MIN": _f(AE.LOCAL_MACH_MIN),
    }
    faces = [_cstr(f.replace("_", " ")) for f in E.FACES]
    lines = [
        "/* edgeflow_data.h -- generated by hsvcs.native.generator from hsvcs.model.edgeflow",
        " * and hsvcs.model.heating: do not edit. HEAT_SPAN_*(r): per regime r (0 laminar,",
        " * 1 turbulent) c Pr^-2/3 c_p 1.458e-6^n, n and r (gamma - 1) / 2 of Eckert's flux. */",
        "#ifndef HSVN_EDGEFLOW_DATA_H",
        "#define HSVN_EDGEFLOW_DATA_H",
        *(f"#define {k} {v}" for k, v in d.items()),
        f"#define HEAT_SPAN_K(r) ((r) == 0 ? {_f(k0)} : {_f(k1)})",
        f"#define HEAT_SPAN_N(r) ((r) == 0 ? {_f(n0)} : {_f(n1)})",
        f"#define HEAT_SPAN_R(r) ((r) == 0 ? {_f(r0)} : {_f(r1)})",
        "/* the faces' names in messages, in the order of hsvcs.model.edgeflow.FACES */",
        "#define EDGE_FACE_NAME(i) ((i) == 0 ? {} : (i) == 1 ? {} : (i) == 2 ? {} : {})".format(
            *faces
        ),
        "#endif",
    ]
    return "\n".join(lines) + "\n"


def thermal_data_c(pre: str, model: ReducedModel) -> str:
    """The HsvThermal ``<pre>thermal`` of ``model`` (aeroheat.h) and its arrays."""
    # the one packing of the thermal model, also handed to the compiled runtime
    tt = thermal_tables(thermal_coupling(model))
    sc = [_f(v) for _, v in tt.scalars]
    fields = [
        str(tt.n_cells),
        *sc[:7],
        "{" + ", ".join(sc[7:9]) + "}",  # m of the two regimes
        "{" + ", ".join(sc[9:11]) + "}",  # their weight factors
        pre + "th_powers",
        str(tt.nkt),
        pre + "th_projection",
        pre + "th_modal_kt",
        pre + "th_profile_weights",
        sc[11],
    ]
    return "".join(
        [
            *(_array(pre + "th_" + name, a) for name, a in tt.arrays),
            f"static const HsvThermal {pre}thermal = {{{', '.join(fields)}}};\n",
        ]
    )


def model_data_c(lay: Layout, configs: Sequence[BakedConfig]) -> str:
    """model_data.c: per configuration the operators, and the input and parameter tables."""
    by = {s.name: s for s in lay.specs}
    out = [
        "/* model_data.c -- generated by hsvcs.native.generator from the Python model",
        " * (hsvcs.model.system.ReducedModel of each configuration): do not edit. */",
        "#include <stddef.h>",
        '#include "hsvcs_model.h"',
        "",
    ]
    entries = []
    for i, b in enumerate(configs):
        m = b.model
        ops, cfg = m.ops, m.config
        n = int(m.n)
        pre = f"C{i}_"
        assert ops.aero.damping.shape == (3, n + 2, n) and ops.aero.forcing.shape == (3, n + 2, 2)
        out += [
            f"/* {b.name}: {b.source} */",
            _array(pre + "K", ops.K),
            _array(pre + "KT1", ops.KT1),
            _array(pre + "damping", ops.aero.damping),
            _array(pre + "stiffness", ops.aero.stiffness),
            _array(pre + "forcing", ops.aero.forcing),
            _array(pre + "inertial", ops.inertial),
            _array(pre + "tip", ops.tip),
            # structural damping 2 zeta_k |omega_k| [1/s] ([damping] zeta), 0 without
            _array(pre + "cs", m.structural_damping.diagonal()),
            thermal_data_c(pre, m),
        ]
        tb = m.buckling_t_ref
        d = cfg.discretization
        pt = S.ProfileTemperatures.of(cfg)
        entries.append(
            "    {"
            + ", ".join(
                [
                    _cstr(b.name),
                    str(n),
                    _f(cfg.airfoil.thickness_ratio),
                    _f(d.gamma),
                    str(int(d.piston_order)),
                    str(int(tb is not None)),
                    _f(tb if tb is not None else 0.0),
                    _f(cfg.planform.taper),
                    _f(cfg.planform.sweep),
                    _f(cfg.planform.plate_thickness),
                    _f(cfg.pivot),
                    str(n),
                    # n_modes = "auto" (issue 18): the modes it kept
                    str(n if d.n_modes == "auto" else int(d.n_modes or 0)),
                    _cstr(str(cfg.heating.profile)),
                    *(_f(v) for v in (pt.t0, pt.tau_max, pt.tau_min, pt.tau_mean)),
                    _f(pt.tau_leading_edge),
                    # damping_ratio: its baked value (0 and not uniform: per-mode list)
                    str(int(baked_damping_ratio(m) is not None)),
                    _f(baked_damping_ratio(m) or 0.0),
                    _cstr(_damping_text(m)),
                    *(
                        pre + k
                        for k in (
                            "K",
                            "KT1",
                            "damping",
                            "stiffness",
                            "forcing",
                            "inertial",
                            "tip",
                            "cs",
                        )
                    ),
                    f"&{pre}thermal",
                    # [aerodynamics] theory (used unless aero_theory is set): 1 local
                    str(S.AERO_NATIVE.index(m.theory)),
                ]
            )
            + "}"
        )
    out.append("const HsvConfig HSV_CONFIGS[NCFG] = {\n" + ",\n".join(entries) + "\n};")
    out.append(f"const char *const HSV_CONFIG_LIST = {_cstr(', '.join(b.name for b in configs))};")
    ins = [s for s in lay.specs if s.causality == "input"]
    rng = [_range(s) for s in ins]
    imsg = S.input_messages()
    pmsg = S.parameter_messages()
    fmt = lambda m: "NULL" if m is None else _cstr(m.fmt)
    out += [
        _list("char *const", "IN_NAME", [_cstr(s.name) for s in ins]),
        _list("double", "IN_START", [_f(s.start) for s in ins]),
        _list("int", "IN_HAS_LO", [str(r[0]) for r in rng]),
        _list("int", "IN_HAS_HI", [str(r[1]) for r in rng]),
        _list("int", "IN_LO_OPEN", [str(r[2]) for r in rng]),
        _list("int", "IN_HI_OPEN", [str(r[3]) for r in rng]),
        _list("double", "IN_LO", [_f(r[4]) for r in rng]),
        _list("double", "IN_HI", [_f(r[5]) for r in rng]),
        "/* messages of hsvcs.fmu.monitor.ValidityMonitor.errors: one %s, the value's repr */",
        _list("char *const", "IN_MSG_OUTSIDE", [fmt(m[0]) for m in imsg]),
        _list("char *const", "IN_MSG_NOT_FINITE", [fmt(m[1]) for m in imsg]),
    ]
    rp = [by[k] for k in REAL_PARAMETERS]
    rr = [_range(s) for s in rp]
    out += [
        _list("char *const", "RPAR_NAME", [_cstr(s.name) for s in rp]),
        _list("double", "RPAR_START", [_f(s.start) for s in rp]),
        _list("int", "RPAR_HAS_LO", [str(r[0]) for r in rr]),
        _list("int", "RPAR_HAS_HI", [str(r[1]) for r in rr]),
        _list("int", "RPAR_LO_OPEN", [str(r[2]) for r in rr]),
        _list("int", "RPAR_HI_OPEN", [str(r[3]) for r in rr]),
        _list("double", "RPAR_LO", [_f(r[4]) for r in rr]),
        _list("double", "RPAR_HI", [_f(r[5]) for r in rr]),
        "/* messages of hsvcs.fmu.slave.check_parameters: one %s (repr) or %d */",
        _list("char *const", "RPAR_MSG_OUTSIDE", [fmt(pmsg[s.name][0]) for s in rp]),
        _list("char *const", "RPAR_MSG_NOT_FINITE", [fmt(pmsg[s.name][1]) for s in rp]),
    ]
    ip = [by["n_modes"], by["piston_order"]]
    out += [
        _list("char *const", "IPAR_NAME", [_cstr(s.name) for s in ip]),
        _list("int", "IPAR_START", [str(int(s.start)) for s in ip]),
        _list("int", "IPAR_LO", [str(int(s.min or 0)) for s in ip]),
        _list("int", "IPAR_HI", [str(int(s.max or 0)) for s in ip]),
        _list("char *const", "IPAR_MSG_OUTSIDE", [fmt(pmsg[s.name][0]) for s in ip]),
        f"const char *const CONFIG_START = {_cstr(str(by['config'].start))};",
        f"const char *const PROFILE_START = {_cstr(str(by['temperature_profile'].start))};",
        _list("char *const", "PROFILE_ALLOWED", [_cstr(p) for p in S.PROFILES]),
        f"const char *const HEATING_START = {_cstr(str(by['heating'].start))};",
        _list("char *const", "HEATING_ALLOWED", [_cstr(p) for p in S.HEATING_MODES]),
        f"const char *const AERO_START = {_cstr(str(by['aero_theory'].start))};",
        _list("char *const", "AERO_ALLOWED", [_cstr(p) for p in S.THEORIES]),
    ]
    return "\n".join(out) + "\n"


# ------------------------------------------------------- modelDescription


def native_specs(
    specs: Sequence[S.VarSpec], configs: Sequence[BakedConfig], default: str
) -> tuple[S.VarSpec, ...]:
    """The common variable table as this native FMU has it (issue 20): ``config`` lists the
    baked configurations (no files, no resources); the parameters fixed at build time
    start at the values of the default configuration ``default`` (the one of config = "")
    and say so; ``piston_order`` and ``aero_theory`` start at its piston order and theory."""
    from dataclasses import replace

    by = {c.name: c for c in configs}
    cfg = by[default].model.config
    names = ", ".join(repr(c.name) for c in configs)
    starts: dict[str, object] = {
        "taper": float(cfg.planform.taper),
        "sweep": float(cfg.planform.sweep),
        "plate_thickness": float(cfg.planform.plate_thickness),
        "pivot": float(cfg.pivot),
        "n_modes": int(by[default].model.n),
        "piston_order": int(cfg.discretization.piston_order),
        "aero_theory": str(cfg.aerodynamics.theory),  # a file without theory: "local"
    }
    zeta = baked_damping_ratio(by[default].model)
    if zeta is not None:
        starts["damping_ratio"] = zeta
    if cfg.heating.profile in S.PROFILES:
        starts["temperature_profile"] = str(cfg.heating.profile)
    out = []
    for sp in specs:
        if sp.name == "config":
            sp = replace(
                sp,
                description=(
                    f"Model configuration, one of those baked into this native FMU: {names}; "
                    f"empty = {default!r}. It takes no file paths (a configuration of your "
                    "own: hsvcs build-fmu --native --config FILE)"
                ),
            )
        elif sp.name in starts:
            fixed = sp.name in S.FIXED_PARAMETERS
            sp = replace(
                sp,
                start=starts[sp.name],
                description=sp.description.replace("; start = shipped default", "")
                + (
                    f"; fixed at build time: start = the value of {default!r}, another "
                    "value than the selected configuration's is an error"
                    if fixed
                    else f"; start = the theory of {default!r}"
                    if sp.name == "aero_theory"
                    else f"; start = the piston order of {default!r}"
                ),
            )
        out.append(sp)
    return tuple(out)


def _dep(index: dict[str, int], names: Sequence[str]) -> str:
    return " ".join(str(j) for j in sorted({index[n] for n in names}))


def model_description(
    lay: Layout,
    configs: Sequence[BakedConfig],
    guid: str,
    sources: Sequence[str] = SOURCE_FILES,
    model_identifier: str = MODEL_IDENTIFIER,
    description: str | None = None,
) -> str:
    """modelDescription.xml: the common variable table (enriched by
    :func:`hsvcs.fmu.variables.enrich_model_description`, as in the pythonfmu FMU) plus
    Model Exchange, the continuous states and their derivatives."""
    ns = {n: int(c.model.n) for n, c in ((c.name, c) for c in configs)}
    uniform = len(set(ns.values())) == 1
    root = Element(
        "fmiModelDescription",
        {
            "fmiVersion": "2.0",
            "modelName": MODEL_NAME,
            "guid": guid,
            "description": description
            or (
                "Aerothermoelastic reduced-order model of a hypersonic all-moving control surface "
                "(piston theory, thermal stresses, modal structure); SI units; native C99 build of "
                f"the configurations {', '.join(ns)}"
            ),
            "author": "hsvcs project",
            "version": "0.1.0",
            "license": "MIT",
            "generationTool": "hsvcs.native.generator",
            "variableNamingConvention": "structured",
            "numberOfEventIndicators": "0",
        },
    )
    common = {
        "modelIdentifier": model_identifier,
        "needsExecutionTool": "false",
        "canBeInstantiatedOnlyOncePerProcess": "false",
        "canNotUseMemoryManagementFunctions": "true",
        "canGetAndSetFMUstate": "true",
        "canSerializeFMUstate": "true",
        "providesDirectionalDerivative": "true",
    }
    me = SubElement(root, "ModelExchange", {**common, "completedIntegratorStepNotNeeded": "true"})
    cs = SubElement(
        root,
        "CoSimulation",
        {
            **common,
            "canHandleVariableCommunicationStepSize": "true",
            "canInterpolateInputs": "false",
            "maxOutputDerivativeOrder": "0",
            "canRunAsynchronuously": "false",
        },
    )
    for el in (me, cs):
        sf = SubElement(el, "SourceFiles")
        for f in sources:
            SubElement(sf, "File", name=f)
    de = S.DEFAULT_EXPERIMENT
    attrs = {
        "startTime": de.start_time,
        "stopTime": de.stop_time,
        "stepSize": de.step_size,
        "tolerance": getattr(de, "tolerance", None),
    }
    SubElement(
        root, "DefaultExperiment", {k: repr(float(v)) for k, v in attrs.items() if v is not None}
    )
    mv = SubElement(root, "ModelVariables")
    for i, s in enumerate(lay.specs):
        sv = SubElement(
            mv,
            "ScalarVariable",
            name=s.name,
            valueReference=str(i),
            causality=s.causality,
            variability=s.variability,
        )
        el = SubElement(sv, s.kind)
        if s.start is not None and s.causality != "output":
            el.set(
                "start",
                repr(float(s.start))
                if s.kind == "Real"
                else (str(int(s.start)) if s.kind == "Integer" else str(s.start)),
            )
    for k in range(lay.nx):
        sv = SubElement(
            mv,
            "ScalarVariable",
            name=f"x[{k + 1}]",
            valueReference=str(lay.vr_x1 + k),
            causality="local",
            variability="continuous",
            initial="exact",
            description=(
                "modal state [q; q_dot] of ReducedModel.state_space: q_k "
                "(m.kg0.5) for k <= n, then dq/dt; entries past 2 n unused"
            ),
        )
        SubElement(sv, "Real", start="0.0")
    first_x = len(lay.specs) + 1  # 1-based index of x[1]
    for k in range(lay.nx):
        sv = SubElement(
            mv,
            "ScalarVariable",
            name=f"der(x[{k + 1}])",
            valueReference=str(lay.vr_dx1 + k),
            causality="local",
            variability="continuous",
        )
        SubElement(sv, "Real", derivative=str(first_x + k))
    S.enrich_model_description(root, lay.specs)
    # LogCategories after TypeDefinitions
    td, ms, mvars = (root.find(t) for t in ("TypeDefinitions", "ModelStructure", "ModelVariables"))
    if td is None or ms is None or mvars is None:
        raise ValueError(
            "enrich_model_description left no TypeDefinitions, ModelStructure or ModelVariables"
        )
    pos = list(root).index(td) + 1
    lc = Element("LogCategories")
    for name, text in (
        ("logStatusWarning", "warnings (validity of piston theory, buckling)"),
        ("logStatusError", "errors (invalid inputs and parameters)"),
    ):
        SubElement(lc, "Category", name=name, description=text)
    root.insert(pos, lc)
    # ModelStructure: add the states as knowns (Model Exchange) and the derivatives
    index = {sv.get("name", ""): i for i, sv in enumerate(mvars, start=1)}
    nmax = lay.nmax
    xs = [f"x[{k + 1}]" for k in range(lay.nx)]
    q_part = xs[:nmax] if uniform else xs

    def state_deps(name: str) -> list[str]:
        if name == "tip_displacement":
            return q_part
        if name in ("lift", "pivot_moment"):
            return xs
        if name.startswith("q_modal["):
            k = int(name[8:-1])
            if k > nmax:  # no configuration has mode k: q_modal[k] = 0
                return []
            return [f"x[{k}]"] if uniform else xs
        return []

    for group in ("Outputs", "InitialUnknowns"):
        for u in ms.findall(f"{group}/Unknown"):
            name = next(n for n, i in index.items() if i == int(u.get("index", "0")))
            extra = state_deps(name)
            if extra:
                old = u.get("dependencies", "").split()
                u.set(
                    "dependencies",
                    " ".join(str(j) for j in sorted({*map(int, old), *(index[x] for x in extra)})),
                )
    inputs = [s.name for s in lay.specs if s.causality == "input"]
    der = Element("Derivatives")
    for k in range(lay.nx):
        u = SubElement(der, "Unknown", index=str(index[f"der(x[{k + 1}])"]))
        if uniform and k < nmax:
            u.set("dependencies", str(index[f"x[{nmax + k + 1}]"]))
        else:
            u.set("dependencies", _dep(index, xs + inputs))
    ms.insert(1, der)
    iu = ms.find("InitialUnknowns")
    if iu is None:
        raise ValueError("the ModelStructure has no InitialUnknowns")
    for k in range(lay.nx):
        SubElement(iu, "Unknown", index=str(index[f"der(x[{k + 1}])"]))
    text = minidom.parseString(tostring(root, encoding="unicode")).toprettyxml(indent="  ")
    return text.replace('<?xml version="1.0" ?>', '<?xml version="1.0" encoding="UTF-8"?>')


# ----------------------------------------------------------------- outputs


def generate(
    configs: Sequence[BakedConfig], n_exposed: int, default: str | None = None
) -> tuple[dict[str, str], str]:
    """All files of the FMU as {path inside the FMU: text}, and the GUID.

    ``default``: the configuration of ``config = ""`` (default:
    :data:`hsvcs.model.config.DEFAULT_CONFIG`, 'square', if baked, else the first)."""
    from ..model.config import DEFAULT_CONFIG

    names = [c.name for c in configs]
    if default is None:
        default = DEFAULT_CONFIG if DEFAULT_CONFIG in names else names[0]
    lay = layout(configs, n_exposed)
    lay = Layout(native_specs(lay.specs, configs, default), lay.n_exposed, lay.nmax)
    data = model_data_c(lay, configs)
    templates = {f: (TEMPLATES / f).read_text() for f in LAYER_FILES + MODEL_FILES}
    cfg_probe = model_config_h(lay, configs, "GUID", names.index(default))
    h = hashlib.sha256()
    for part in (data, cfg_probe, pade_header(), *templates.values()):
        h.update(part.encode())
    guid = "{" + str(uuid.UUID(h.hexdigest()[:32])) + "}"
    files = {f"sources/{f}": t for f, t in templates.items()}
    files["sources/model_data.c"] = data
    files["sources/model_config.h"] = model_config_h(lay, configs, guid, names.index(default))
    files["sources/linalg_pade.h"] = pade_header()
    files["sources/edgeflow_data.h"] = edgeflow_data_h(configs)
    files["modelDescription.xml"] = model_description(lay, configs, guid)
    return files, guid


#: the largest number of modes the pythonfmu FMU's runtime library steps (a model with
#: more runs on the Python stepper); its sizes (NMAX) are fixed at compile time
RUNTIME_NMAX = 64
#: the runtime library's compiled files: the native FMU's, with runtime_api.c in place of
#: hsvcs_model.c (which it includes)
RUNTIME_SOURCES = ("runtime_api.c", *(f for f in SOURCE_FILES if f != "hsvcs_model.c"))


def runtime_sources(configs: Sequence[BakedConfig], n_exposed: int) -> dict[str, str]:
    """The sources of the pythonfmu FMU's compiled runtime (``libhsvcs_runtime``, bound by
    :mod:`hsvcs.fmu.compiled`): the native FMU's sources (:func:`generate`) with
    ``runtime_api.c``, sized for up to :data:`RUNTIME_NMAX` modes and with the common
    variable table's inputs, ranges and messages; ``configs`` (one is enough) only fill
    ``HSV_CONFIGS``: the configuration is handed in at run time. {file name: text}."""
    native, _ = generate(configs, n_exposed)
    files = {k.removeprefix("sources/"): t for k, t in native.items() if k.startswith("sources/")}
    lay = layout(configs, n_exposed)
    lay = Layout(lay.specs, lay.n_exposed, max(RUNTIME_NMAX, lay.nmax))
    files["runtime_api.c"] = (TEMPLATES / "runtime_api.c").read_text()
    files["model_data.c"] = model_data_c(lay, configs)
    files["model_config.h"] = model_config_h(lay, configs, "{hsvcs-runtime}", 0)
    return files


def trivial_sources() -> tuple[dict[str, str], str]:
    """A trivial native FMU for benchmarks: 1 input u, 1 output y = u, no
    states, on the same generic layer (fmi2_layer.c)."""
    model = (TEMPLATES / "trivial_model.c").read_text()
    h = hashlib.sha256(model.encode() + (TEMPLATES / "fmi2_layer.c").read_bytes())
    guid = "{" + str(uuid.UUID(h.hexdigest()[:32])) + "}"
    config = (
        "/* model_config.h -- generated by hsvcs.native.generator (trivial FMU) */\n"
        "#ifndef HSVN_MODEL_CONFIG_H\n#define HSVN_MODEL_CONFIG_H\n"
        f"#define MODEL_GUID {_cstr(guid)}\n#define MODEL_NX 0\n#endif\n"
    )
    md = f"""<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Trivial" guid="{guid}"
  generationTool="hsvcs.native.generator" numberOfEventIndicators="0"
  description="1 input, 1 output y = u (benchmark reference)">
  <ModelExchange modelIdentifier="Trivial" needsExecutionTool="false"
    canGetAndSetFMUstate="true" canSerializeFMUstate="true"
    canNotUseMemoryManagementFunctions="true">
    <SourceFiles><File name="fmi2_layer.c"/><File name="trivial_model.c"/></SourceFiles>
  </ModelExchange>
  <CoSimulation modelIdentifier="Trivial" needsExecutionTool="false"
    canHandleVariableCommunicationStepSize="true" canGetAndSetFMUstate="true"
    canSerializeFMUstate="true" canNotUseMemoryManagementFunctions="true">
    <SourceFiles><File name="fmi2_layer.c"/><File name="trivial_model.c"/></SourceFiles>
  </CoSimulation>
  <DefaultExperiment startTime="0.0" stopTime="1.0" stepSize="0.001"/>
  <ModelVariables>
    <ScalarVariable name="u" valueReference="0" causality="input" variability="continuous">
      <Real start="0.0"/></ScalarVariable>
    <ScalarVariable name="y" valueReference="1" causality="output" variability="continuous">
      <Real/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs><Unknown index="2" dependencies="1"/></Outputs>
    <InitialUnknowns><Unknown index="2" dependencies="1"/></InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
"""
    files = {
        "sources/fmu_model.h": (TEMPLATES / "fmu_model.h").read_text(),
        "sources/fmi2_layer.c": (TEMPLATES / "fmi2_layer.c").read_text(),
        "sources/trivial_model.c": model,
        "sources/model_config.h": config,
        "modelDescription.xml": md,
    }
    return files, guid
