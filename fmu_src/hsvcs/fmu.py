"""FMI 2.0 co-simulation helpers for the HSVControlSurface FMU.

This is the only module of ``hsvcs`` that may import pythonfmu. It holds

- the variable table (:func:`variable_specs`, single source of truth for
  names, units, ranges, start values and output dependencies; ``n`` of
  Q[k]/q_modal[k] comes from resources/hsvcs_fmu.json written by build_fmu.py),
- :func:`enrich_model_description`, which turns pythonfmu's bare
  modelDescription into one at the level of the Modelica Association
  Reference FMUs (UnitDefinitions, TypeDefinitions, min/max, ModelStructure
  with dependencies and InitialUnknowns),
- :class:`SlaveCore`, the whole slave behaviour (parameters, input checks,
  stepping, lazy outputs, FMU state) independent of pythonfmu's class so the
  slave in ``fmu_src/HSVControlSurface.py`` stays a thin adapter,
- FMU-state (de)serialization.

The model is :func:`hsvcs.system.load_model` / :class:`hsvcs.system.ReducedModel`.

Status mapping of pythonfmu 0.7.0 (read from its C++ wrapper and checked by
tests): ``do_step`` returning False gives ``fmi2Discard``; True gives
``fmi2OK``; *any* Python exception escaping a callback gives ``fmi2Fatal`` and
leaves the instance corrupted (pythonfmu releases its Python objects but keeps
using them; the host segfaults later). ``fmi2Warning``/``fmi2Error`` cannot be
returned from Python, so nothing here lets an exception escape: invalid inputs
are logged with status ``fmi2Error`` and the step returns ``fmi2Discard`` with
the state unchanged; warnings are logged and the step returns ``fmi2OK``.
pythonfmu forwards log messages only when the FMU was instantiated with
``loggingOn = fmi2True``.
"""

from __future__ import annotations

import json
import math
import traceback
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence
from xml.etree.ElementTree import Element, SubElement

import numpy as np

from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Status

from . import config as _cfg
from .aero import MACH_ALPHA_MAX, MACH_MIN, MACH_THICKNESS_MAX, validity_issues
from .config import ConfigError, Discretization
from .response import AffineStepIntegrator
from .system import INPUT_NAMES, ReducedModel, load_model
from .system import output_names as model_output_names

# ---------------------------------------------------------------------------
# Constants
# ---------------------------------------------------------------------------

#: modes exposed as Q[k], q_modal[k] when no build info is present: the number of
#: modes of the default configuration (build_fmu.py writes the built model's n)
N_EXPOSED: int = Discretization().n_modes or Discretization().terms ** 2

PARAMETER_NAMES: tuple[str, ...] = ("config", "taper", "sweep", "plate_thickness", "pivot",
                                    "n_modes", "piston_order", "temperature_profile")

# ISO 2533 standard atmosphere at 85,000 ft = 25908 m, from ambiance 1.3.1
# (ambiance.Atmosphere(25908.0)); hard-coded because the FMU runs with numpy
# and scipy only. tests/test_fmu_infra.py checks them against ambiance.
P_85KFT = 2219.246438652357                # Pa
A_85KFT = 298.9950086736704                # m/s
GAMMA = 1.4
MACH_START = 12.0
Q_START = 0.5 * GAMMA * P_85KFT * MACH_START**2   # Pa, = 223700.04 Pa

#: the FMU's DefaultExperiment (HSVControlSurface.default_experiment)
DEFAULT_EXPERIMENT = DefaultExperiment(start_time=0.0, stop_time=20.0, step_size=1e-3)

STATE_FORMAT = "hsvcs.fmu.state"
STATE_VERSION = 1

# ---------------------------------------------------------------------------
# Units and types (FMI 2.0 §2.2.2/2.2.3)
# ---------------------------------------------------------------------------

#: unit name -> SI base-unit exponents; None: no BaseUnit element. The modal
#: quantities of mass-normalized modes carry kg^(1/2), which the integer
#: exponents of an FMI 2.0 BaseUnit cannot express; FMI 2.0 allows a Unit
#: without BaseUnit (the name is then the whole definition).
UNITS: dict[str, dict[str, int] | None] = {
    "1": {},
    "m": {"m": 1},
    "N": {"kg": 1, "m": 1, "s": -2},
    "N.m": {"kg": 1, "m": 2, "s": -2},
    "Pa": {"kg": 1, "m": -1, "s": -2},
    "K": {"K": 1},
    "rad": {"rad": 1},
    "rad/s": {"rad": 1, "s": -1},
    "rad/s2": {"rad": 1, "s": -2},
    "m/s": {"m": 1, "s": -1},
    "m/s2": {"m": 1, "s": -2},
    "1/s": {"s": -1},
    "m.kg0.5": None,         # q_modal[k]: m kg^(1/2)
    "N/kg0.5": None,         # Q[k]: N / kg^(1/2) = m kg^(1/2) / s^2
}

#: unit name -> display units (name, factor, offset): display = factor * value + offset
DISPLAY_UNITS: dict[str, list[tuple[str, float, float]]] = {
    "rad": [("deg", 180.0 / math.pi, 0.0)],
    "rad/s": [("deg/s", 180.0 / math.pi, 0.0)],
    "rad/s2": [("deg/s2", 180.0 / math.pi, 0.0)],
    # absolute conversions; delta_T is relativeQuantity="true", so tools drop
    # the offset and 1 K of delta_T displays as 1.8 degF
    "K": [("degF", 1.8, -459.67), ("degC", 1.0, -273.15)],
    "m": [("mm", 1000.0, 0.0)],
    "Pa": [("kPa", 1e-3, 0.0)],
}


@dataclass(frozen=True)
class SimpleType:
    """FMI 2.0 SimpleType of type Real."""
    quantity: str
    unit: str
    display_unit: str | None = None
    relative_quantity: bool = False


TYPES: dict[str, SimpleType] = {
    "Angle": SimpleType("Angle", "rad", "deg"),
    "AngularVelocity": SimpleType("AngularVelocity", "rad/s", "deg/s"),
    "AngularAcceleration": SimpleType("AngularAcceleration", "rad/s2", "deg/s2"),
    "Velocity": SimpleType("Velocity", "m/s"),
    "Acceleration": SimpleType("Acceleration", "m/s2"),
    "MachNumber": SimpleType("MachNumber", "1"),
    "Pressure": SimpleType("Pressure", "Pa"),
    "TemperatureDifference": SimpleType("ThermodynamicTemperature", "K", "degF", True),
    "Length": SimpleType("Length", "m"),
    "Force": SimpleType("Force", "N"),
    "Torque": SimpleType("Torque", "N.m"),
    # mass-normalized cold modes (phi_k^T M phi_l = delta_kl, M in kg): the mode
    # shapes carry kg^(-1/2), so q_modal is in m kg^(1/2) and the generalized
    # force Q_k = phi_k^T (QI + QA) in N / kg^(1/2)
    "ModalCoordinate": SimpleType("ModalCoordinate", "m.kg0.5"),
    "GeneralizedForce": SimpleType("GeneralizedForce", "N/kg0.5"),
    "GrowthRate": SimpleType("GrowthRate", "1/s"),
    "Ratio": SimpleType("Ratio", "1"),
}

# ---------------------------------------------------------------------------
# Variable table
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class VarSpec:
    """One FMU variable. ``depends_on``: inputs an output depends on directly
    (``()`` = none, written as ``dependencies=""``); ``initial_depends_on``:
    the same for ModelStructure/InitialUnknowns (inputs and parameters)."""
    name: str
    kind: str                      # "Real" | "Integer" | "Boolean" | "String"
    causality: str                 # "input" | "output" | "parameter"
    description: str
    start: Any = None
    type: str | None = None        # key of TYPES (Real only)
    min: float | None = None
    max: float | None = None
    min_exclusive: bool = False    # the bound value itself is rejected (a_inf > 0)
    max_exclusive: bool = False    # likewise for max (|sweep| < 60 deg)
    depends_on: tuple[str, ...] = ()
    initial_depends_on: tuple[str, ...] = ()

    @property
    def variability(self) -> str:
        if self.causality == "parameter":
            return "fixed"
        return "continuous" if self.kind == "Real" else "discrete"

    @property
    def unit(self) -> str | None:
        return TYPES[self.type].unit if self.type else None

    def range_text(self) -> str:
        lo = "-inf" if self.min is None else f"{self.min:g}"
        hi = "inf" if self.max is None else f"{self.max:g}"
        unit = f" {self.unit}" if self.unit and self.unit != "1" else ""
        return (f"{'(' if self.min is None or self.min_exclusive else '['}{lo}, "
                f"{hi}{')' if self.max is None or self.max_exclusive else ']'}{unit}")


_HALF_PI = 0.5 * math.pi
# structural dependencies (SPEC §5, §8): the pressure field depends on alpha,
# alpha_dot, h_dot (not on the accelerations) through 4q/(MU) and U = M a_inf;
# the generalized forces QI + QA also on the accelerations; delta_T enters only
# the stiffness, i.e. the state equation.
_LOAD_DEPS = ("alpha", "alpha_dot", "h_dot", "mach", "q_inf", "a_inf")
_Q_DEPS = ("alpha", "alpha_dot", "alpha_ddot", "h_dot", "h_ddot", "mach", "q_inf", "a_inf")
_MARGIN_DEPS = ("mach", "q_inf", "a_inf", "delta_T")


def variable_specs(n: int = N_EXPOSED) -> list[VarSpec]:
    """The FMU variables in value-reference order (vr = position, from 0)."""
    P = PARAMETER_NAMES
    v: list[VarSpec] = [
        VarSpec("alpha", "Real", "input", "Rigid pitch angle of the surface, nose up positive",
                0.0, "Angle", -_HALF_PI, _HALF_PI),
        VarSpec("alpha_dot", "Real", "input", "Rigid pitch rate d(alpha)/dt", 0.0, "AngularVelocity"),
        VarSpec("alpha_ddot", "Real", "input", "Rigid pitch acceleration d2(alpha)/dt2", 0.0,
                "AngularAcceleration"),
        VarSpec("h_dot", "Real", "input", "Rigid plunge velocity, down positive", 0.0, "Velocity"),
        VarSpec("h_ddot", "Real", "input", "Rigid plunge acceleration, down positive", 0.0, "Acceleration"),
        VarSpec("mach", "Real", "input",
                f"Free-stream Mach number (error below 1; warning below {MACH_MIN:g}, where piston "
                f"theory is not valid, and where mach * thickness_ratio > {MACH_THICKNESS_MAX:g} or "
                f"|mach * alpha| > {MACH_ALPHA_MAX:g}, where it loses accuracy)",
                MACH_START, "MachNumber", 1.0, None),
        VarSpec("q_inf", "Real", "input",
                "Free-stream dynamic pressure rho U^2/2 (start: Mach 12 at 85,000 ft)",
                Q_START, "Pressure", 0.0, None),
        VarSpec("delta_T", "Real", "input",
                "Reference temperature rise T_ref of the heating profile (quasi-static); "
                "at or above the buckling temperature the output buckled is true",
                0.0, "TemperatureDifference"),
        VarSpec("a_inf", "Real", "input",
                "Free-stream speed of sound (start: standard atmosphere at 85,000 ft), must be > 0",
                A_85KFT, "Velocity", 0.0, None, min_exclusive=True),
        VarSpec("tip_displacement", "Real", "output",
                "Elastic deflection w at the tip mid-chord point, up positive", type="Length",
                depends_on=(), initial_depends_on=()),
    ]
    v += [VarSpec(f"Q[{k}]", "Real", "output",
                  f"Generalized force on mass-normalized cold mode {k} (modes in ascending cold "
                  f"frequency): the right-hand side of q_{k}'' + ... = Q_{k}, i.e. phi_{k}^T (QI + QA) "
                  f"with phi_{k}^T M phi_{k} = 1; Q[{k}] / phi_{k}(P) [N] is the force on the mode "
                  f"scaled to 1 m at a point P (README, FMU); 0 if n_modes < {k}",
                  type="GeneralizedForce",
                  depends_on=_Q_DEPS, initial_depends_on=_Q_DEPS + P) for k in range(1, n + 1)]
    v += [
        VarSpec("lift", "Real", "output",
                "Lift: integral of the net upward piston-theory pressure (rigid and elastic motion)",
                type="Force", depends_on=_LOAD_DEPS, initial_depends_on=_LOAD_DEPS + P),
        VarSpec("pivot_moment", "Real", "output",
                "Moment of the pressure field about the pivot line y = y_p, nose up positive",
                type="Torque", depends_on=_LOAD_DEPS, initial_depends_on=_LOAD_DEPS + P),
    ]
    v += [VarSpec(f"q_modal[{k}]", "Real", "output",
                  f"Coordinate of mass-normalized cold mode {k}: w(x, y) = sum_k phi_k(x, y) q_k; "
                  f"phi_{k}(P) q_modal[{k}] [m] is the deflection of mode {k} at a point P; "
                  f"0 if n_modes < {k}", type="ModalCoordinate",
                  depends_on=(), initial_depends_on=()) for k in range(1, n + 1)]
    v += [
        VarSpec("stability_margin", "Real", "output",
                "Minus the largest real part of the eigenvalues of the frozen system at the current "
                "inputs; negative: fluttering or diverging", type="GrowthRate",
                depends_on=_MARGIN_DEPS, initial_depends_on=_MARGIN_DEPS + P),
        VarSpec("buckled", "Boolean", "output",
                "True when delta_T is at or above the thermal buckling temperature (the linear "
                "model is not meaningful there)", depends_on=("delta_T",),
                initial_depends_on=("delta_T",) + P),
        VarSpec("config", "String", "parameter",
                "Model configuration TOML: empty = square plate shipped in the FMU; the name of a "
                "shipped config (resources/_hsvcs_fmu/data/<name>.toml) or a file path", ""),
        VarSpec("taper", "Real", "parameter",
                "Override (used only if set): taper ratio c_tip/c_r; start = shipped default",
                1.0, "Ratio", _cfg.TAPER_MIN, _cfg.TAPER_MAX, min_exclusive=True),
        VarSpec("sweep", "Real", "parameter",
                "Override (used only if set): sweep angle of the reference chord line, tip aft positive",
                0.0, "Angle", -_cfg.SWEEP_MAX, _cfg.SWEEP_MAX, min_exclusive=True,
                max_exclusive=True),
        VarSpec("plate_thickness", "Real", "parameter",
                "Override (used only if set): plate thickness h_p (below half the smallest "
                "in-plane dimension)", 0.07, "Length", _cfg.PLATE_THICKNESS_MIN, None,
                min_exclusive=True),
        VarSpec("pivot", "Real", "parameter",
                "Override (used only if set): chordwise position y_p of the pivot line from the "
                "root leading edge", 1.575, "Length"),
        VarSpec("n_modes", "Integer", "parameter",
                f"Override (used only if set): number of retained modes (0 = full Ritz basis); "
                f"at most terms^2 of the configuration (25 for the shipped ones); Q[k], q_modal[k] exposed for k <= {n}, "
                f"all modes enter the other outputs", n, min=0, max=_cfg.N_MODES_MAX),
        VarSpec("piston_order", "Integer", "parameter",
                "Override (used only if set): piston-theory order 1, 2 or 3", 2,
                min=_cfg.PISTON_ORDERS[0], max=_cfg.PISTON_ORDERS[1]),
        VarSpec("temperature_profile", "String", "parameter",
                "Override (used only if set): chordwise temperature profile, 'edge' or 'uniform'", "edge"),
    ]
    return v


VARIABLES: list[VarSpec] = variable_specs()
SPEC_BY_NAME: dict[str, VarSpec] = {s.name: s for s in VARIABLES}


# ---------------------------------------------------------------------------
# modelDescription.xml
# ---------------------------------------------------------------------------

def _fmt(x: float) -> str:
    """Shortest round-trip representation of a float for XML."""
    return repr(float(x))


def enrich_model_description(root: Element, specs: Sequence[VarSpec] = VARIABLES) -> Element:
    """Complete pythonfmu's modelDescription ``root`` in place and return it.

    Adds UnitDefinitions, TypeDefinitions, units/min/max/declaredType on the
    variables, the capability flags and a complete ModelStructure.
    """
    spec = {s.name: s for s in specs}
    cs = root.find("CoSimulation")
    for k, val in (("canHandleVariableCommunicationStepSize", "true"),
                   ("canInterpolateInputs", "false"),
                   ("canBeInstantiatedOnlyOncePerProcess", "false"),
                   ("canGetAndSetFMUstate", "true"),
                   ("canSerializeFMUstate", "true")):
        cs.set(k, val)

    # element order of fmiModelDescription (FMI 2.0 XSD): CoSimulation,
    # UnitDefinitions, TypeDefinitions, LogCategories, DefaultExperiment, ...
    for old in root.findall("UnitDefinitions") + root.findall("TypeDefinitions"):
        root.remove(old)
    pos = list(root).index(cs) + 1
    used_units = {TYPES[s.type].unit for s in specs if s.type}
    units = Element("UnitDefinitions")
    for name, exps in UNITS.items():
        if name not in used_units:
            continue
        u = SubElement(units, "Unit", name=name)
        if exps is not None:
            SubElement(u, "BaseUnit", {k: str(e) for k, e in exps.items()})
        for dname, factor, offset in DISPLAY_UNITS.get(name, []):
            attrs = {"name": dname, "factor": _fmt(factor)}
            if offset:
                attrs["offset"] = _fmt(offset)
            SubElement(u, "DisplayUnit", attrs)
    types = Element("TypeDefinitions")
    for tname in sorted({s.type for s in specs if s.type}):
        t = TYPES[tname]
        st = SubElement(types, "SimpleType", name=tname)
        attrs = {"quantity": t.quantity, "unit": t.unit}
        if t.display_unit:
            attrs["displayUnit"] = t.display_unit
        if t.relative_quantity:
            attrs["relativeQuantity"] = "true"
        SubElement(st, "Real", attrs)
    root.insert(pos, units)
    root.insert(pos + 1, types)

    mv = root.find("ModelVariables")
    index: dict[str, int] = {}
    for i, sv in enumerate(mv.findall("ScalarVariable"), start=1):
        name = sv.get("name")
        index[name] = i
        s = spec.get(name)
        if s is None:
            continue
        sv.set("description", s.description)
        sv.set("causality", s.causality)
        sv.set("variability", s.variability)
        if s.causality == "parameter":
            sv.set("initial", "exact")
        elem = sv.find(s.kind)
        if s.kind == "Real":
            if s.type:
                t = TYPES[s.type]
                elem.set("declaredType", s.type)
                elem.set("unit", t.unit)
                if t.display_unit:
                    elem.set("displayUnit", t.display_unit)
                if t.relative_quantity:
                    elem.set("relativeQuantity", "true")
            if s.min is not None:
                elem.set("min", _fmt(s.min))
            if s.max is not None:
                elem.set("max", _fmt(s.max))
            if elem.get("start") is not None and s.start is not None:
                elem.set("start", _fmt(s.start))     # pythonfmu writes only 16 digits
        elif s.kind == "Integer":
            if s.min is not None:
                elem.set("min", str(int(s.min)))
            if s.max is not None:
                elem.set("max", str(int(s.max)))

    for old in root.findall("ModelStructure"):
        root.remove(old)
    ms = SubElement(root, "ModelStructure")
    outs = [s for s in specs if s.causality == "output"]

    def deps(names: Sequence[str]) -> str:
        return " ".join(str(j) for j in sorted(index[n] for n in names))

    o = SubElement(ms, "Outputs")
    for s in outs:
        SubElement(o, "Unknown", index=str(index[s.name]), dependencies=deps(s.depends_on))
    iu = SubElement(ms, "InitialUnknowns")
    for s in sorted(outs, key=lambda s: index[s.name]):
        SubElement(iu, "Unknown", index=str(index[s.name]), dependencies=deps(s.initial_depends_on))
    return root


# ---------------------------------------------------------------------------
# FMU state serialization
# ---------------------------------------------------------------------------

def state_to_bytes(state: Mapping[str, Any]) -> bytes:
    """Serialize an FMU state dict (JSON; floats round-trip exactly)."""
    return json.dumps(state, allow_nan=True, separators=(",", ":")).encode("utf-8")


def state_from_bytes(data: bytes) -> dict[str, Any]:
    """Inverse of :func:`state_to_bytes`; raises ValueError on foreign data."""
    state = json.loads(bytes(data).decode("utf-8"))
    if not isinstance(state, dict) or state.get("format") != STATE_FORMAT:
        raise ValueError("not a serialized HSVControlSurface FMU state")
    if state.get("version") != STATE_VERSION:
        raise ValueError(f"unsupported FMU state version {state.get('version')!r}")
    return state


# ---------------------------------------------------------------------------
# Parameters and configuration
# ---------------------------------------------------------------------------

#: FMU parameter name -> keyword of load_model (hsvcs.system calls the profile "profile")
OVERRIDE_KEYS: dict[str, str] = {"temperature_profile": "profile"}


def read_build_info(resources: str | None) -> dict[str, Any]:
    """Build-time settings written by build_fmu.py to resources/hsvcs_fmu.json."""
    info: dict[str, Any] = {"n_exposed": N_EXPOSED}
    if resources:
        try:
            info.update(json.loads((Path(resources) / "hsvcs_fmu.json").read_text()))
        except (OSError, ValueError):
            pass
    return info


def resolve_config(value: str, resources: str | None) -> Path | None:
    """Path of the configuration named by the ``config`` parameter, None for the default."""
    v = (value or "").strip()
    if not v:
        return None
    p = Path(v).expanduser()
    cands = [p]
    if not p.is_absolute():
        for base in _data_dirs(resources):
            cands += [base / v, base / f"{v}.toml"]
    for c in cands:
        if c.is_file():
            return c
    raise ConfigError(f"parameter 'config' = {value!r}: no such file "
                      f"(looked for {', '.join(str(c) for c in cands)})")


def _data_dirs(resources: str | None) -> list[Path]:
    dirs = []
    if resources:
        dirs.append(Path(resources) / "_hsvcs_fmu" / "data")
    here = Path(__file__).resolve().parent / "data"
    if here not in dirs:
        dirs.append(here)
    return dirs


def check_parameters(params: Mapping[str, Any], overridden: set[str],
                     specs: Mapping[str, VarSpec] = SPEC_BY_NAME) -> dict[str, Any]:
    """Validate the overridden parameters; return the load_model keyword overrides (SI)."""
    out: dict[str, Any] = {}
    for name in PARAMETER_NAMES:
        if name == "config" or name not in overridden:
            continue
        s = specs[name]
        val = params[name]
        if s.kind == "Real":
            val = float(val)
            bad = not math.isfinite(val) or _outside(s, val)
        elif s.kind == "Integer":
            val = int(val)
            bad = _outside(s, val)
        else:
            val = str(val).strip()
            bad = not val
        if bad:
            raise ConfigError(f"parameter '{name}' = {params[name]!r} is outside the allowed range "
                              f"{s.range_text() if s.kind != 'String' else '(non-empty string)'}")
        out[OVERRIDE_KEYS.get(name, name)] = val
    return out


def _outside(s: VarSpec, val: float) -> bool:
    if s.min is not None and (val < s.min or (s.min_exclusive and val <= s.min)):
        return True
    return s.max is not None and (val > s.max or (s.max_exclusive and val >= s.max))


def exposed_output_names(n: int = N_EXPOSED) -> list[str]:
    """Layout of the exposed Real outputs (without stability_margin): the model's
    outputs (:func:`hsvcs.system.output_names`) followed by q_modal[1..n]."""
    return [*model_output_names(n), *(f"q_modal[{k}]" for k in range(1, n + 1))]


# ---------------------------------------------------------------------------
# The slave behaviour
# ---------------------------------------------------------------------------

LogFn = Callable[[str, Fmi2Status], None]
#: warnings issued (True) in the current episode: "mach_low" and "buckled" re-arm when
#: the condition clears, the accuracy warnings of piston theory are issued once per instance
_NOT_WARNED: dict[str, bool] = {"mach_low": False, "buckled": False,
                                "mach_thickness": False, "mach_alpha": False}
_BIG = 1.7976931348623157e308


class SlaveCore:
    """State and behaviour of one FMU instance (pythonfmu-independent).

    Inputs are latched by :meth:`set_input`; :meth:`step` checks them, rebuilds
    the system matrices only when (mach, q_inf, a_inf) changed, and advances
    x = [q; q_dot] exactly with the rigid inputs held over the step (zero-order
    hold: an input set at a communication point holds until the next). The
    state matrix is affine in delta_T, A = A0 + delta_T A1 (SPEC §4: the
    thermal stiffness is linear in T_ref; B, C, D do not depend on it), so a
    change of delta_T alone costs no model call, and a heating ramp uses the
    interpolated exact discretization of
    :class:`hsvcs.response.AffineStepIntegrator`. Outputs are evaluated lazily
    from the current state and the current inputs (direct feedthrough).
    :meth:`step` and the getters never raise.
    """

    def __init__(self, resources: str | None, log: LogFn, n_exposed: int = N_EXPOSED) -> None:
        self.resources = resources
        self._log = log
        self.n_exposed = N = int(n_exposed)
        self.specs = variable_specs(N)
        self.spec_by_name = {s.name: s for s in self.specs}
        self.input_names = [s.name for s in self.specs if s.causality == "input"]
        self.input_index = {n: i for i, n in enumerate(self.input_names)}
        assert tuple(self.input_names[:5]) == INPUT_NAMES
        self._i_alpha, self._i_mach, self._i_q, self._i_T, self._i_a = (
            self.input_index[k] for k in ("alpha", "mach", "q_inf", "delta_T", "a_inf"))
        self.inp: list[float] = [float(self.spec_by_name[n].start) for n in self.input_names]
        lo, hi = [], []
        for n in self.input_names:
            s = self.spec_by_name[n]
            a = -_BIG if s.min is None else (math.nextafter(s.min, math.inf) if s.min_exclusive else s.min)
            b = _BIG if s.max is None else (math.nextafter(s.max, -math.inf) if s.max_exclusive else s.max)
            lo.append(a)
            hi.append(b)
        self._bounded = [(k, lo[k], hi[k]) for k in range(len(lo)) if lo[k] > -_BIG or hi[k] < _BIG]
        self._checked = False        # inputs unchanged since they were checked and prepared
        self.params: dict[str, Any] = {s.name: s.start for s in self.specs if s.causality == "parameter"}
        self.overridden: set[str] = set()
        self.out_names = exposed_output_names(N)
        self.output_index = {n: i for i, n in enumerate(self.out_names)}
        self.model: ReducedModel | None = None
        self.n = 0
        self._tau_w = 0.0                           # airfoil thickness ratio of the model
        self.time = 0.0
        self.init_error: str | None = None
        self._params_dirty = True
        self._A1: np.ndarray | None = None          # dA/d(delta_T) of the model
        self._z = np.zeros(len(INPUT_NAMES))       # [x; u]
        self._T_prev = float("nan")                 # delta_T of the last step
        self._base_key: tuple[float, ...] | None = None
        self._fam: AffineStepIntegrator | None = None
        self._restored: tuple | None = None  # (system key, interpolating) of a restored state
        self._CDe: np.ndarray | None = None
        self._margin_key: Any = None
        self._margin = float("nan")
        self._y: list[float] = [0.0] * len(self.out_names)
        self._ybuf = np.zeros(len(self.out_names))
        self._y_valid = False
        self._warned: dict[str, bool] = dict(_NOT_WARNED)
        self._output_error_logged = False

    # -- logging ----------------------------------------------------------
    def log(self, msg: str, status: Fmi2Status = Fmi2Status.ok) -> None:
        # the FMI logger's message is a printf format string (FMI 2.0 §2.1.5)
        self._log(msg.replace("%", "%%"), status)

    # -- variable access ----------------------------------------------------
    @property
    def inputs(self) -> dict[str, float]:
        return dict(zip(self.input_names, self.inp))

    def set_input(self, name: str, value: float) -> None:
        self.inp[self.input_index[name]] = float(value)
        self._y_valid = self._checked = False

    def inputs_changed(self) -> None:
        """Call after writing ``inp`` directly (fast path of the slave's set_real)."""
        self._y_valid = self._checked = False

    def outputs(self) -> list[float]:
        """All exposed outputs (see exposed_output_names), evaluated lazily."""
        if not self._y_valid:
            self._evaluate_outputs()
        return self._y

    def set_param(self, name: str, value: Any) -> None:
        self.params[name] = value
        self.overridden.add(name)
        self._params_dirty = True
        self._y_valid = self._checked = False

    def output(self, i: int) -> float:
        """Exposed output i (see exposed_output_names), evaluated lazily."""
        if not self._y_valid:
            self._evaluate_outputs()
        return self._y[i]

    def stability_margin(self) -> float:
        """-max Re(eig(A)) [1/s] at the current inputs (lazy, cached)."""
        if self._prepare_quiet():
            key = (self._base_key, self.inp[self._i_T])
            if key != self._margin_key:
                try:
                    A = self._fam.A(self.inp[self._i_T])
                    self._margin = float(-np.linalg.eigvals(A).real.max())
                except Exception as e:  # pragma: no cover - eig failure
                    self._report_output_error(e)
                self._margin_key = key
        return self._margin

    @property
    def buckling_delta_t(self) -> float | None:
        """Thermal buckling T_ref [K] of the model (None: cannot buckle, or no model)."""
        return None if self.model is None else self.model.buckling_delta_t

    def buckled(self) -> bool:
        tb = self.buckling_delta_t
        return tb is not None and self.inp[self._i_T] >= tb

    # -- initialization -----------------------------------------------------
    def _ensure_model(self) -> bool:
        """(Re)load the model if the parameters changed; True if a model is ready."""
        if not self._params_dirty:
            return self.model is not None
        self._params_dirty = False
        self.model, self.n, self.init_error, self._A1 = None, 0, None, None
        self._checked = False
        self._base_key = self._fam = self._CDe = self._margin_key = None
        try:
            overrides = check_parameters(self.params, self.overridden, self.spec_by_name)
            path = resolve_config(str(self.params["config"]), self.resources)
            try:
                model = load_model(path, **overrides)
                n = int(model.n)
            except Exception as e:          # ConfigError too: the message names the parameters
                where = f"parameter 'config' = {self.params['config']!r}"
                if overrides:
                    where += " with overrides " + ", ".join(f"{k}={v!r}" for k, v in overrides.items())
                raise ConfigError(f"cannot load the model from {where}: {type(e).__name__}: {e}") from e
        except Exception as e:
            self.init_error = str(e)
            self.log(f"{e}. The instance cannot step (every doStep returns fmi2Discard); "
                     f"fix the parameters and call fmi2Reset.", Fmi2Status.error)
            return False
        self.model, self.n = model, n
        self._tau_w = float(model.config.airfoil.thickness_ratio)
        self._A1 = model.thermal_state_matrix()
        self._z = np.zeros(2 * n + len(INPUT_NAMES))
        self._xbuf = np.zeros(2 * n)
        if n > self.n_exposed:
            self.log(f"the model has {n} modes > {self.n_exposed}: Q[k] and q_modal[k] are exposed "
                     f"for k <= {self.n_exposed} only; all {n} modes enter the other outputs.",
                     Fmi2Status.warning)
        return True

    def initialize(self, start_time: float | None = None) -> None:
        """Apply the parameters (fixed) at the end of initialization mode."""
        if start_time is not None:
            self.time = float(start_time)
        self._ensure_model()
        self._T_prev = self.inp[self._i_T]
        self._y_valid = False

    # -- input checks -------------------------------------------------------
    def _inputs_ok(self) -> bool:
        inp = self.inp
        # NaN or +-inf make the sum non-finite (a finite sum can overflow: then check each)
        if not math.isfinite(sum(inp)) and not all(map(math.isfinite, inp)):
            return False
        for k, lo, hi in self._bounded:
            if not lo <= inp[k] <= hi:
                return False
        return True

    def check_inputs(self) -> list[str]:
        """Error messages for the current inputs (empty if all valid)."""
        errs = []
        for name, val in zip(self.input_names, self.inp):
            s = self.spec_by_name[name]
            if not math.isfinite(val):
                errs.append(f"input '{name}' = {val!r} is not a finite number")
            elif _outside(s, val):
                why = " (piston theory needs supersonic flow)" if name == "mach" else ""
                errs.append(f"input '{name}' = {val!r} is outside the allowed range {s.range_text()}{why}")
        return errs

    def _warnings(self, issues: Mapping[str, str]) -> None:
        """Log the warnings of the current inputs; ``issues``: of :func:`hsvcs.aero.validity_issues`."""
        w = self._warned
        inp = self.inp
        mach = inp[self._i_mach]
        low = "mach_low" in issues
        if low and not w["mach_low"]:
            self.log(f"input 'mach' = {mach!r} is below {MACH_MIN:g}: piston theory is not valid "
                     f"there (valid for mach >= 2..3); results are unreliable.", Fmi2Status.warning)
        w["mach_low"] = low
        for kind, what in (("mach_thickness", f"input 'mach' = {mach!r} (airfoil thickness_ratio "
                                              f"= {self._tau_w!r})"),
                           ("mach_alpha", f"inputs 'mach' = {mach!r}, 'alpha' = {inp[self._i_alpha]!r} rad")):
            if kind in issues and not w[kind]:
                w[kind] = True
                self.log(f"{what}: {issues[kind]}; results are less accurate (reported once per "
                         f"instance).", Fmi2Status.warning)
        b = self.buckled()
        if b and not w["buckled"]:
            self.log(f"input 'delta_T' = {inp[self._i_T]!r} K is at or beyond the thermal "
                     f"buckling temperature {self.buckling_delta_t:.6g} K: buckled = true. The "
                     f"linear model is not meaningful past buckling (the outputs are the response of "
                     f"the unstable linearization).", Fmi2Status.warning)
        w["buckled"] = b

    # -- system -------------------------------------------------------------
    def _prepare(self) -> None:
        """Build the system for the current flight inputs if they changed (raises on failure)."""
        i = self.inp
        key = (i[self._i_mach], i[self._i_q], i[self._i_a])
        # A condition that moves (a trajectory) is stepped exactly, one expm per
        # step; one that has held since the last build earns the interpolating
        # stepper (its grid costs ~20 expm once, then a heating ramp is cheap).
        if key == self._base_key:
            if self._fam.interpolate:
                return
            interpolate = True
        else:
            interpolate = self._restored == (key, True)
        self._restored = None
        A0, B, C, D = self.model.state_space(*key, 0.0)       # A(delta_T) = A0 + delta_T A1
        if not all(np.isfinite(M).all() for M in (A0, B, C, D)):
            raise ValueError("state_space returned non-finite matrices")
        n, N, ni = self.n, self.n_exposed, len(INPUT_NAMES)
        k = min(n, N)
        CD = np.hstack([C, D])
        CDe = np.zeros((len(self.out_names), 2 * n + ni))
        CDe[0] = CD[0]                                  # tip
        CDe[1:1 + k] = CD[1:1 + k]                      # Q[1..k]
        CDe[1 + N:3 + N] = CD[n + 1:n + 3]              # lift, pivot moment
        CDe[3 + N + np.arange(k), np.arange(k)] = 1.0   # q_modal[1..k]
        tb = self.buckling_delta_t
        checks = (0.0,) if not tb else (0.0, 0.9 * tb)
        self._fam = AffineStepIntegrator(A0, self._A1, B, p_checks=checks,
                                         interpolate=interpolate)
        self._CDe = np.ascontiguousarray(CDe)
        self._base_key = key

    def _prepare_quiet(self) -> bool:
        """_prepare for the getters: False (outputs held) on invalid inputs or failure."""
        try:
            if not self._ensure_model() or not self._inputs_ok():
                return False
            self._prepare()
            return True
        except Exception as e:
            self._report_output_error(e)
            return False

    def _evaluate_outputs(self) -> None:
        self._y_valid = True
        if not self._checked:
            if not self._prepare_quiet():
                return                                   # keep the last valid outputs
            self._z[2 * self.n:] = self.inp[:5]
            self._checked = True
        # z = [x; u] is finite (inputs checked, x finite), CDe finite: so is y
        self._y = np.dot(self._CDe, self._z, out=self._ybuf).tolist()

    def _report_output_error(self, e: BaseException) -> None:
        if not self._output_error_logged:
            self._output_error_logged = True
            self.log(f"cannot evaluate the outputs: {type(e).__name__}: {e}; the last valid "
                     f"outputs are held", Fmi2Status.error)

    # -- stepping -----------------------------------------------------------
    def step(self, t: float, h: float) -> bool:
        """One communication step [t, t+h] [s]; False = discard (state unchanged)."""
        try:
            return self._step(t, h)
        except Exception as e:
            self.log(f"doStep(t={t!r}, h={h!r}) failed: {type(e).__name__}: {e}; step discarded, "
                     f"state kept at t={self.time!r}.\n{traceback.format_exc(limit=4)}", Fmi2Status.error)
            return False

    def _discard(self, t: float, h: float, why: str) -> bool:
        self.log(f"{why}; doStep(t={t!r}, h={h!r}) returns fmi2Discard, state kept at "
                 f"t={self.time!r}.", Fmi2Status.error)
        return False

    def _step(self, t: float, h: float) -> bool:
        if not 0.0 < h < math.inf:
            return self._discard(t, h, f"communication step size h = {h!r} s is not allowed "
                                       f"(must be finite and > 0)")
        if (self._params_dirty or self.model is None) and not self._ensure_model():
            return self._discard(t, h, f"the model is not initialized ({self.init_error})")
        inp = self.inp
        n2 = 2 * self.n
        z = self._z
        if not self._checked:
            if not self._inputs_ok():
                return self._discard(t, h, "; ".join(self.check_inputs()))
            mach, tb, w = inp[self._i_mach], self.model.buckling_delta_t, self._warned
            # the validity thresholds of hsvcs.aero, tested inline first (this runs every step)
            if (mach < MACH_MIN or mach * self._tau_w > MACH_THICKNESS_MAX
                    or abs(mach * inp[self._i_alpha]) > MACH_ALPHA_MAX
                    or (tb is not None and inp[self._i_T] >= tb) or w["mach_low"] or w["buckled"]):
                self._warnings(validity_issues(mach, self._tau_w, inp[self._i_alpha]))
            self._prepare()
            z[n2:] = inp[:5]
            self._checked = True
        T = inp[self._i_T]
        x_new = self._xbuf
        self._fam.step(z, h, T, self._T_prev, out=x_new)
        # overflow guard (x.x overflows long before x does; NaN fails the test too)
        if not x_new.dot(x_new) < math.inf:
            return self._discard(t, h, "the modal state is overflowing (|x| > 1e154: the response "
                                       "of an unstable system has grown without bound)")
        z[:n2] = x_new
        self._T_prev = T
        self.time = t + h
        self._y_valid = False
        return True

    # -- FMU state ----------------------------------------------------------
    def get_state(self) -> dict[str, Any]:
        """Full FMU state: modal state, inputs, parameters, time, warnings (JSON-able copy)."""
        return {
            "format": STATE_FORMAT, "version": STATE_VERSION,
            "time": self.time,
            "x": self._z[:2 * self.n].tolist(),
            "T_prev": self._T_prev,
            "inputs": self.inputs,
            "params": dict(self.params),
            "overridden": sorted(self.overridden),
            "initialized": self.model is not None,
            "system_key": list(self._base_key) if self._base_key is not None else None,
            "interpolating": bool(self._fam is not None and self._fam.interpolate),
            "warned": dict(self._warned),
        }

    def set_state(self, s: Mapping[str, Any]) -> None:
        """Restore a state from :meth:`get_state` (possibly of another instance)."""
        if s.get("format") != STATE_FORMAT:
            raise ValueError("not an HSVControlSurface FMU state" +
                             (f" ({s['error']})" if "error" in s else ""))
        params, over = dict(s["params"]), set(s["overridden"])
        if params != self.params or over != self.overridden or self.model is None:
            self.params, self.overridden, self._params_dirty = params, over, True
        for k, v in s["inputs"].items():
            self.inp[self.input_index[k]] = float(v)
        if s["initialized"]:
            if not self._ensure_model():
                raise ValueError(f"cannot restore the FMU state: {self.init_error}")
            x = np.array(s["x"], dtype=float)
            if x.shape != (2 * self.n,):
                raise ValueError(f"FMU state has {x.size} modal states, model has {2 * self.n}")
            self._z[:2 * self.n] = x
        self._T_prev = float(s["T_prev"])
        self.time = float(s["time"])
        self._warned = {**_NOT_WARNED, **s["warned"]}
        # rebuild the stepper exactly as the saved instance had it
        key = s.get("system_key")
        self._base_key = None
        self._restored = (tuple(key), bool(s.get("interpolating"))) if key else None
        self._y_valid = self._checked = False
