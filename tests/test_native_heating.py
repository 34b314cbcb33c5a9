"""The aerodynamic heating mode of the native FMU (issue 21, deliverable 1).

- The C edge flow (native/c/edgeflow.c) and heating (native/c/aeroheat.c), compiled
  from the generated sources into a small library, equal hsvcs.model.edgeflow and
  hsvcs.model.heating (two independent implementations of the same formulas) to
  1e-12 relative over a grid of flight conditions, including the detached shock.
- The native FMU with heating = 'aerodynamic' equals the pythonfmu FMU (the Python
  stepper and thermal model) along the SSP ascent and the Fig. 15 scenario: 1e-9 of the
  temperature rise and of each structural output's peak.
- A state saved mid-run continues bit for bit; a corrupted field is refused.
"""

from __future__ import annotations

import ctypes
import re
import shutil
import subprocess
import sys
from importlib import resources
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description

from fmu_instance import ERROR, OK, WARNING, Inst
from hsvcs.analysis import manoeuvre as man
from hsvcs.model import edgeflow as E
from hsvcs.model.atmosphere import standard_atmosphere
from hsvcs.model.config import shipped_configs
from hsvcs.model.coupling import ThermalCoupling
from hsvcs.model.limits import InputError
from hsvcs.model.system import load_model
from hsvcs.native import generator
from hsvcs.native.platforms import HOST_PLATFORM
from test_native_fmu import _refuses_double  # the serialized state layout, defined once

#: the C entry points the tests read the baked thermal model through (test code only)
_SHIM = """
#include "hsvcs_model.h"
const HsvThermal *t_thermal(int c) { return HSV_CONFIGS[c].thermal; }
int t_ncfg(void) { return NCFG; }
unsigned long t_cond_size(void) { return sizeof(HsvHeatCond); }
unsigned long t_work_size(void) { return sizeof(HsvHeatWork); }
"""


class Gas(ctypes.Structure):
    _fields_ = [
        ("mach", ctypes.c_double),
        ("pressure", ctypes.c_double),
        ("temperature", ctypes.c_double),
    ]


@pytest.fixture(scope="module")
def lib(tmp_path_factory) -> tuple[ctypes.CDLL, list[str]]:
    cc = shutil.which("gcc") or shutil.which("cc")
    if not cc:
        pytest.fail("these tests need a C compiler (gcc or cc) on PATH")
    d = tmp_path_factory.mktemp("heat_c")
    data = Path(str(resources.files("hsvcs") / "data"))
    names = list(shipped_configs())
    files, _ = generator.generate(generator.load_configs(names, data), int(load_model(None).n))
    for rel, text in files.items():
        if rel.startswith("sources/"):
            (d / Path(rel).name).write_text(text)
    (d / "shim.c").write_text(_SHIM)
    so = d / "libheat.so"
    srcs = [str(d / f) for f in ("edgeflow.c", "aeroheat.c", "model_data.c", "shim.c")]
    subprocess.run(
        [
            cc,
            "-std=c99",
            "-O2",
            "-ffp-contract=off",
            "-fPIC",
            "-shared",
            "-o",
            str(so),
            *srcs,
            "-lm",
        ],
        check=True,
        capture_output=True,
    )
    L = ctypes.CDLL(str(so))
    D, I, P = ctypes.c_double, ctypes.c_int, ctypes.c_void_p
    L.hsv_face_states.argtypes = [D, D, D, D, D, ctypes.POINTER(Gas * 4), P]
    L.hsv_max_deflection.argtypes = [D]
    L.hsv_max_deflection.restype = D
    L.hsv_detachment.argtypes = [D, D, D, ctypes.POINTER(D), ctypes.POINTER(D)]
    L.t_thermal.argtypes = [I]
    L.t_thermal.restype = P
    L.t_cond_size.restype = ctypes.c_ulong
    L.t_work_size.restype = ctypes.c_ulong
    L.hsv_heat_condition.argtypes = [P, D, D, D, D, P, P]
    L.hsv_heat_flux.argtypes = [P, P, P, P, P]
    L.hsv_heat_advance.argtypes = [P, P, P, D, P, P]
    L.hsv_heat_coefficients.argtypes = [P, P, P]
    L.hsv_heat_outputs.argtypes = [P, P, P]
    return L, names


def _grid() -> list[tuple[float, float, float, float]]:
    """(mach, q_inf [Pa], a_inf [m/s], alpha [rad]) over Mach 3-30, altitude 20-40 km,
    alpha 0-0.2 (and one negative)."""
    out = []
    for z in (20e3, 30e3, 40e3):
        _, rho, a, _ = standard_atmosphere(z)
        for mach in (3.0, 6.0, 12.0, 30.0):
            q = 0.5 * rho * (mach * a) ** 2
            for alpha in (0.0, 0.05, 0.2, -0.1):
                out.append((mach, q, a, alpha))
    return out


def _rel(a: float, b: float) -> float:
    return abs(a - b) / max(abs(b), 1e-300)


def test_edge_flow_equals_python(lib) -> None:
    L, _ = lib
    tau = 0.0336
    n_detached = n_vacuum = 0
    for mach, q, a, alpha in _grid():
        faces = (Gas * 4)()
        rc = L.hsv_face_states(mach, q, a, alpha, tau, ctypes.byref(faces), None)
        why = E.detachment(mach, alpha, tau)
        if why is not None:
            n_detached += 1
            assert rc == 2, (mach, alpha, rc)  # EDGE_DETACHED
            with pytest.raises(E.DetachedShockError):
                E.face_states(mach, q, a, alpha, tau)
            continue
        try:
            ref = E.face_states(mach, q, a, alpha, tau)
        except InputError:  # an expansion to vacuum (Mach 30 at alpha 0.2)
            assert rc == 3, (mach, alpha, rc)  # EDGE_VACUUM
            n_vacuum += 1
            continue
        assert rc == 0, (mach, alpha, rc)
        for f, r in zip(faces, ref, strict=True):
            for got, want in (
                (f.mach, r.mach),
                (f.pressure, r.pressure),
                (f.temperature, r.temperature),
            ):
                assert _rel(got, want) <= 1e-12, (mach, alpha, got, want)
        assert _rel(L.hsv_max_deflection(mach), E.max_deflection(mach)) <= 1e-12
    # detached shocks: a thick wedge (tau_w = 0.1) at large incidence
    for mach, alpha in ((3.0, 0.55), (1.5, 0.3), (6.0, -0.8)):
        t, dmax = ctypes.c_double(), ctypes.c_double()
        assert L.hsv_detachment(mach, alpha, 0.1, ctypes.byref(t), ctypes.byref(dmax)) == 1
        assert E.detachment(mach, alpha, 0.1) is not None
        assert _rel(dmax.value, E.max_deflection(mach)) <= 1e-12
        faces = (Gas * 4)()
        assert L.hsv_face_states(mach, 1e4, 300.0, alpha, 0.1, ctypes.byref(faces), None) == 2
    assert n_detached == 0  # tau_w = 0.0336 stays attached over the grid
    assert n_vacuum == 3  # Mach 30, alpha 0.2: the upper rear face at three altitudes


def _arr(v: np.ndarray) -> ctypes.c_void_p:
    return ctypes.c_void_p(v.ctypes.data)


def test_heating_equals_python(lib) -> None:
    """Flux (and its slope), a field advanced over 1 s in 4 ROS2 steps, its KT coefficients
    and wall temperatures, per shipped configuration and condition of the grid."""
    L, names = lib
    for ci, name in enumerate(names):
        cp = ThermalCoupling.of(load_model(name))
        th = cp.thermal
        pth = L.t_thermal(ci)
        cond = ctypes.create_string_buffer(L.t_cond_size())
        work = ctypes.create_string_buffer(L.t_work_size())
        field = th.initial_state() + np.linspace(0.0, 300.0, th.n_cells)
        for mach, q, a, alpha in _grid()[:: 1 if ci == 0 else 5]:
            rc = L.hsv_heat_condition(pth, mach, q, a, alpha, cond, None)
            try:
                ref = th.condition(mach, q, a, alpha)
            except E.DetachedShockError:
                assert rc == 2
                continue
            except InputError:
                assert rc == 3
                continue
            assert rc == 0
            qc, dqc = np.zeros(th.n_cells), np.zeros(th.n_cells)
            L.hsv_heat_flux(pth, cond, _arr(field), _arr(qc), _arr(dqc))
            qp, dqp = ref.convective(field, slope=True)
            scale = np.abs(qp).max()
            assert np.abs(qc - qp).max() <= 1e-12 * scale, (name, mach, alpha)
            assert np.abs(dqc - dqp).max() <= 1e-12 * np.abs(dqp).max(), (name, mach, alpha)
            out = np.zeros(th.n_cells)
            L.hsv_heat_advance(pth, cond, _arr(field), 1.0, _arr(out), work)
            want = th.advance_at(field, 1.0, ref)
            rise = np.abs(want - field).max()
            assert np.abs(out - want).max() <= 1e-12 * rise, (name, mach, alpha)
            c = np.zeros(cp.degree + 1)
            L.hsv_heat_coefficients(pth, _arr(out), _arr(c))
            cw = cp.coefficients(out)
            assert np.abs(c - cw).max() <= 1e-12 * np.abs(cw).max()
            o = np.zeros(4)
            L.hsv_heat_outputs(pth, _arr(out), _arr(o))
            ow = cp.outputs(out)
            want_o = [ow[k] for k in ("t_wall_max_k", "t_wall_mean_k", "t_leading_edge_k")]
            assert np.abs(o[:3] - want_o).max() <= 1e-12 * max(want_o)
            assert _rel(o[3], ow["t_ref_equivalent_k"]) <= 1e-12


# -- the FMUs --------------------------------------------------------------------------------

ROOT = Path(__file__).resolve().parents[1]
#: the outputs compared: the structural ones and the wall temperatures
STRUCTURAL = ("tip_displacement", "lift", "pivot_moment", "Q[1]", "Q[2]", "q_modal[1]")
THERMAL = ("T_wall_max", "T_wall_mean", "T_leading_edge", "delta_T_equivalent")
AERO = {"heating": "aerodynamic"}


def _unpack(fmu: Path, dest: Path) -> dict:
    md = read_model_description(str(fmu))
    return {
        "md": md,
        "dir": extract(str(fmu), str(dest)),
        "vr": {v.name: v for v in md.modelVariables},
    }


@pytest.fixture(scope="module")
def fmus(fmu_path, tmp_path_factory) -> dict[str, dict]:
    """The native FMU (build_fmu.py --native, fresh) and the session's pythonfmu FMU."""
    d = tmp_path_factory.mktemp("native_heat")
    r = subprocess.run(
        [sys.executable, str(ROOT / "build_fmu.py"), "--native", "--dest", str(d)]
        + ["--platform", HOST_PLATFORM],  # the host's binary only
        cwd=d,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stdout + r.stderr
    return {
        "native": _unpack(d / "HSVControlSurfaceNative.fmu", d / "x_native"),
        "py": _unpack(fmu_path, d / "x_py"),
    }


def _run(
    b: dict, scn: man.Manoeuvre, h: float, n: int, params: dict, extra: tuple[str, ...] = ()
) -> tuple[np.ndarray, list]:
    """Outputs STRUCTURAL + THERMAL + ``extra`` at t = 0, h, .., n h along ``scn``, and the
    messages."""
    t = np.arange(n + 1) * h
    sig = scn.inputs(t)
    inst = Inst(b, params=params, inputs={k: float(sig[k][0]) for k in man.SIGNALS})
    assert inst.init_status in (OK, WARNING), inst.messages
    names = [*STRUCTURAL, *THERMAL, *extra]
    rows = [inst.get(names)]
    for i in range(n):
        assert inst.step(h) in (OK, WARNING), inst.messages[-2:]
        inst.set(**{k: float(sig[k][i + 1]) for k in man.SIGNALS})
        rows.append(inst.get(names))
    msgs = inst.messages
    inst.free()
    return np.array(rows), msgs


@pytest.mark.parametrize("scenario", ["ascent", "thesis_fig15"])
def test_native_aerodynamic_mode_equals_the_pythonfmu_fmu(fmus, scenario) -> None:
    """20 s at h = 2 ms (the field updated every thermal_step = 0.1 s): each structural
    output to 1e-9 of its peak, each wall temperature to 1e-9 of the temperature rise
    (delta_T_equivalent: of its peak); the same warnings (delta_T is ignored)."""
    scn = getattr(man, scenario)()
    out = {k: _run(b, scn, 2e-3, 10_000, AERO) for k, b in fmus.items()}
    a, b = out["native"][0], out["py"][0]
    ns = len(STRUCTURAL)
    for j, name in enumerate(STRUCTURAL):
        peak = np.abs(b[:, j]).max()
        assert peak > 0.0, name
        assert np.abs(a[:, j] - b[:, j]).max() <= 1e-9 * peak, name
    rise = np.abs(b[:, ns] - b[0, ns]).max()
    assert rise > 100.0  # the leading edge heats by hundreds of K in 20 s
    for j, name in enumerate(THERMAL, start=ns):
        scale = np.abs(b[:, j]).max() if name == "delta_T_equivalent" else rise
        assert np.abs(a[:, j] - b[:, j]).max() <= 1e-9 * scale, name
    warnings = {k: [m for m in v[1] if m[0] >= WARNING] for k, v in out.items()}
    assert warnings["native"] == warnings["py"] and warnings["py"], warnings


def _inst(b: dict, **params) -> Inst:
    inst = Inst(b, params={**AERO, **params}, inputs={"delta_T": 0.0})
    assert inst.init_status == OK, inst.messages
    return inst


@pytest.mark.parametrize(
    ("inputs", "fragment"),
    [
        ({"mach": 3.0, "alpha": 0.6}, "front face detaches"),  # a detached shock
        ({"mach": 30.0, "alpha": 0.2}, "the expansion reaches vacuum"),  # the upper rear face
    ],
)
def test_refused_steps_say_the_same_in_both_fmus(fmus, inputs, fragment) -> None:
    msgs = {}
    for k, b in fmus.items():
        inst = _inst(b, thermal_step=0.001)
        assert inst.step() == OK
        before = inst.get([*STRUCTURAL, *THERMAL])
        inst.set(**inputs)
        inst.new_messages()
        assert inst.step() == ERROR
        msgs[k] = [m for s, m in inst.new_messages() if s == ERROR]
        inst.set(mach=12.0, alpha=0.0)  # the state was kept: the outputs as before
        assert inst.get([*STRUCTURAL, *THERMAL]) == before
        inst.free()
    assert msgs["native"] == msgs["py"] and fragment in msgs["native"][0], msgs


def test_detached_start_values_are_an_initialization_error(fmus) -> None:
    msgs = {}
    for k, b in fmus.items():
        inst = Inst(b, params=AERO, inputs={"mach": 3.0, "alpha": 0.6, "delta_T": 0.0})
        assert inst.init_status == ERROR
        msgs[k] = [m for s, m in inst.messages if s == ERROR]
        inst.free()
    assert msgs["native"] == msgs["py"] and "invalid start values" in msgs["native"][0]


def _ascent_inputs(i: int, h: float) -> dict[str, float]:
    """The ascent's inputs at step i, delta_T held at 0 (the aerodynamic mode ignores it)."""
    return {k: float(v) for k, v in man.ascent().inputs(i * h).items()} | {"delta_T": 0.0}


def test_a_state_saved_mid_run_continues_bit_for_bit(fmus) -> None:
    """Saved 0.35 s in (thermal_step 0.1 s: 0.05 s elapsed since the last update), restored
    into a fresh instance: the next 0.3 s (three updates) give the same outputs exactly."""
    h, b = 5e-3, fmus["native"]
    a = _inst(b, thermal_step=0.1)
    for i in range(70):
        a.set(**_ascent_inputs(i, h))
        assert a.step(h) == OK
    blob = a.fmu.serializeFMUstate(a.fmu.getFMUstate())
    c = _inst(b, thermal_step=0.1)
    c.fmu.setFMUstate(c.fmu.deSerializeFMUstate(blob))
    c.t = a.t
    rows = {}
    for inst, key in ((a, "a"), (c, "c")):
        out = []
        for i in range(70, 130):
            inst.set(**_ascent_inputs(i, h))
            assert inst.step(h) == OK
            out.append(inst.get([*STRUCTURAL, *THERMAL]))
        rows[key] = out
    assert rows["a"] == rows["c"]
    assert rows["a"][-1][len(STRUCTURAL)] > rows["a"][0][len(STRUCTURAL)]  # the field moved
    a.free()
    c.free()


def _sizes(b: dict) -> tuple[int, int]:
    """HEAT_NCELLS_MAX, HEAT_NKT_MAX of the FMU's generated edgeflow_data.h."""
    text = (Path(b["dir"]) / "sources" / "edgeflow_data.h").read_text()
    n = [
        int(re.search(rf"#define {k} (\d+)", text).group(1))
        for k in ("HEAT_NCELLS_MAX", "HEAT_NKT_MAX")
    ]
    return n[0], n[1]


def test_a_corrupted_field_in_a_saved_state_is_refused(fmus) -> None:
    """The field, elapsed and the coefficients end the model struct (hsvcs_model.c):
    a cell made NaN, a cell moved (its coefficients no longer match) and a negative
    elapsed, each resealed so that only model_check_state can refuse them."""
    b = fmus["native"]
    cells, nkt = _sizes(b)
    inst = _inst(b, thermal_step=0.01)
    for _ in range(30):
        assert inst.step(1e-3) == OK
    blob = inst.fmu.serializeFMUstate(inst.fmu.getFMUstate())
    end = len(blob)
    kc_at = end - 8 * nkt
    field_at = kc_at - 8 * cells
    elapsed_at = field_at - 8
    t_le = np.frombuffer(blob[field_at : field_at + 8])[0]
    assert t_le == inst.get(["T_leading_edge"])[0]  # the layout: the leading-edge cell
    cases = {
        "temperature field cell 3 = nan K is not finite": (field_at + 24, np.nan),
        "is not the Legendre coefficient": (field_at + 8, t_le + 1.0),
        "field 'elapsed' = -1.0 s is not in [0": (elapsed_at, -1.0),
    }
    before = inst.get([*STRUCTURAL, *THERMAL])
    for fragment, (at, value) in cases.items():
        errs = _refuses_double(inst, blob, at, value)
        assert errs and fragment in errs[0], (fragment, errs)
        assert inst.get([*STRUCTURAL, *THERMAL]) == before  # the state is kept
    inst.free()
