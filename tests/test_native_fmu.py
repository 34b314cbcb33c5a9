"""The native (C99) twin FMU HSVControlSurfaceNative (hsvcs.native, issue 9).

Built once per session by ``build_fmu.py --native`` into a temporary folder.
References are independent of the C code: the pythonfmu FMU (same variable
table, Python stepper), ``ReducedModel.state_space`` and ``scipy.linalg.expm``.
If cmake or a C compiler is missing the tests fail, saying what to install.
"""

from __future__ import annotations

import ctypes
import json
import math
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import scipy.linalg
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu

from fmu_instance import ERROR, OK, WARNING, Inst
from hsvcs.analysis import manoeuvre as man
from hsvcs.fmu.variables import MODEL_OVERRIDES
from hsvcs.model.system import load_model
from tolerance import eigenvalue, rounding, summed

ROOT = Path(__file__).resolve().parents[1]
MODELS = ROOT / "models"  # links to the shipped configurations

CONFIGS = sorted(p.stem for p in MODELS.glob("*.toml"))
H = 1e-3
WINDOW = 2.0  # s, per scenario and configuration
SIGNALS = man.SIGNALS  # the nine inputs, FMU order


def _toolchain_or_fail() -> None:
    from hsvcs.native.build import ToolchainError, check_toolchain

    try:
        check_toolchain()
    except ToolchainError as e:
        pytest.fail(str(e))


@pytest.fixture(scope="session")
def native_fmu(tmp_path_factory) -> Path:
    """HSVControlSurfaceNative.fmu with all shipped configurations (build_fmu.py --native)."""
    _toolchain_or_fail()
    d = tmp_path_factory.mktemp("native")
    r = subprocess.run(
        [sys.executable, str(ROOT / "build_fmu.py"), "--native", "--dest", str(d)],
        cwd=d,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stdout + r.stderr
    return d / "HSVControlSurfaceNative.fmu"


def _unpack(fmu: Path, tmp_path_factory, name: str) -> dict[str, Any]:
    md = read_model_description(str(fmu))
    d = extract(str(fmu), str(tmp_path_factory.mktemp(name)))
    return {"fmu": fmu, "md": md, "dir": d, "vr": {v.name: v for v in md.modelVariables}}


@pytest.fixture(scope="session")
def native(native_fmu, tmp_path_factory) -> dict[str, Any]:
    return _unpack(native_fmu, tmp_path_factory, "native_x")


@pytest.fixture(scope="session")
def pyfmu(fmu_path, tmp_path_factory) -> dict[str, Any]:
    return _unpack(fmu_path, tmp_path_factory, "pyfmu_x")


@pytest.fixture(scope="session")
def models() -> dict[str, Any]:
    return {c: load_model(MODELS / f"{c}.toml") for c in CONFIGS}


def real_outputs(b: dict[str, Any]) -> list[str]:
    return [
        v.name
        for v in b["md"].modelVariables
        if v.causality == "output" and v.type == "Real" and v.name != "stability_margin"
    ]


def scenario(m: man.Manoeuvre, window: float = WINDOW) -> np.ndarray:
    """Inputs held over step k: the manoeuvre at t_k = k h, shape (steps, 9)."""
    t = np.arange(int(round(window / H))) * H
    s = m.inputs(t)
    return np.stack([np.asarray(s[k], dtype=float) * np.ones_like(t) for k in SIGNALS], axis=1)


def run_cs(
    b: dict[str, Any], config: str | dict[str, Any], U: np.ndarray, outputs: list[str]
) -> np.ndarray:
    """The outputs after each step of U's inputs; ``config``: the config parameter, or all the
    parameters to set."""
    params = config if isinstance(config, dict) else {"config": config}
    inst = Inst(b, params=params, inputs=dict(zip(SIGNALS, U[0], strict=False)))
    vin = [b["vr"][k].valueReference for k in SIGNALS]
    vout = [b["vr"][k].valueReference for k in outputs]
    Y = np.empty((len(U), len(outputs)))
    for k, u in enumerate(U):
        inst.fmu.setReal(vin, list(u))
        assert inst.step() in (OK, WARNING), inst.messages
        Y[k] = inst.fmu.getReal(vout)
    inst.free()
    return Y


def rel_peak_error(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Per column: max |a - b| / max |b|."""
    peak = np.abs(b).max(axis=0)
    return np.abs(a - b).max(axis=0) / np.where(peak > 0, peak, 1.0)


# ------------------------------------------------------------ the package


def test_validates_and_identifies(native):
    assert validate_fmu(str(native["fmu"])) == []
    md = native["md"]
    assert md.modelName == "HSVControlSurface"
    assert (
        md.coSimulation.modelIdentifier
        == md.modelExchange.modelIdentifier
        == "HSVControlSurfaceNative"
    )
    assert (
        md.coSimulation.needsExecutionTool is False and md.modelExchange.needsExecutionTool is False
    )
    assert md.coSimulation.providesDirectionalDerivative and md.coSimulation.canSerializeFMUstate
    files = md.buildConfigurations[0].sourceFileSets[0].sourceFiles
    with zipfile.ZipFile(native["fmu"]) as z:
        names = set(z.namelist())
    assert {f"sources/{f}" for f in files} <= names
    assert "binaries/linux64/HSVControlSurfaceNative.so" in names


#: parameters the native FMU describes as built (its configurations, fixed values): the
#: model's, but aero_theory, which it applies at run time under the common description
NATIVE_DESCRIBED = tuple(MODEL_OVERRIDES)  # aero_theory too: its start is the baked default's


def test_same_interface_as_the_pythonfmu_fmu(native, pyfmu):
    a, b = native["md"], pyfmu["md"]
    common = [v for v in a.modelVariables if v.name in pyfmu["vr"]]
    assert [v.name for v in common] == [v.name for v in b.modelVariables]
    for v in common:
        w = pyfmu["vr"][v.name]
        for attr in (
            "valueReference",
            "type",
            "causality",
            "variability",
            "initial",
            "description",
            "unit",
            "min",
            "max",
            "start",
            "declaredType",
        ):
            x, y = getattr(v, attr), getattr(w, attr)
            if attr == "declaredType":
                x, y = getattr(x, "name", None), getattr(y, "name", None)
            if attr == "description" and v.name == "config":
                assert "baked into this native FMU: 'square'" in x and "resources" not in x, x
                continue
            if attr == "description" and v.name in NATIVE_DESCRIBED:
                # the native FMU describes its baked configurations (issue 20)
                assert x.startswith(y.replace("; start = shipped default", "")), (v.name, x)
                continue
            assert x == y, (v.name, attr, x, y)
    extra = [v.name for v in a.modelVariables if v.name not in pyfmu["vr"]]
    assert all(n.startswith(("x[", "der(x[")) for n in extra)
    for attr in ("startTime", "stopTime", "stepSize"):
        assert getattr(a.defaultExperiment, attr) == getattr(b.defaultExperiment, attr)
    # output dependencies on the inputs are the same (the native FMU adds its states)
    inputs = {i for i, v in enumerate(a.modelVariables) if v.causality == "input"}
    dep = lambda md: {
        u.variable.name: {md.modelVariables.index(d) for d in (u.dependencies or [])}
        for u in md.outputs
    }
    da, db = dep(a), dep(b)
    assert da.keys() == db.keys()
    for k in da:
        assert da[k] & inputs == db[k], k


# ------------------------------------------------ equal to the pythonfmu FMU


@pytest.mark.parametrize("config", CONFIGS)
def test_equal_to_pythonfmu_fmu(native, pyfmu, config):
    outs = real_outputs(pyfmu)
    for m in (man.thesis_fig15(), man.ascent()):
        U = scenario(m)
        err = rel_peak_error(run_cs(native, config, U, outs), run_cs(pyfmu, config, U, outs))
        worst = int(np.argmax(err))
        assert err.max() < 1e-9, (config, outs[worst], err.max())


def test_default_parameters_are_the_default_config_in_both_fmus(native, pyfmu):
    """A host that sets no parameter: both FMUs run the one default file (issue 19:
    hsvcs.model.config.DEFAULT_CONFIG, the shipped square.toml, classical theory; a file
    without theory would be local): equal to each other to 1e-9 of peak, and each bit for bit
    its own run with config = 'square' set."""
    from hsvcs.model.config import DEFAULT_CONFIG

    outs = real_outputs(pyfmu)
    U = scenario(man.thesis_fig15(), window=0.2)

    def run(b: dict[str, Any], params: dict[str, Any]) -> np.ndarray:
        return run_cs(b, params, U, outs)

    default = {k: run(b, {}) for k, b in (("native", native), ("py", pyfmu))}
    assert rel_peak_error(default["native"], default["py"]).max() < 1e-9
    for k, b in (("native", native), ("py", pyfmu)):
        assert np.array_equal(default[k], run(b, {"config": DEFAULT_CONFIG})), k
        assert np.array_equal(default[k], run(b, {"aero_theory": "classical"})), k


def _held_ramp(window: float, h: float) -> np.ndarray:
    """Fig. 15's manoeuvre at its held flight condition with a steep heating ramp
    (0 to 150 K over the window: many T grid cells), inputs held over step k."""
    t = np.arange(int(round(window / h))) * h
    s = man.thesis_fig15().inputs(t)
    U = np.stack([np.asarray(s[k], dtype=float) * np.ones_like(t) for k in SIGNALS], axis=1)
    U[:, 8] = 150.0 * t / window
    return U


@pytest.mark.parametrize("h", [1e-4, 1e-3, 3e-3, 1e-2])
@pytest.mark.parametrize("case", ["moving", "held"])
def test_cs_step_is_the_exact_held_input_solution(native, models, case, h):
    """Against an independent reference: scipy's expm of the augmented system per
    step, along the ascent (moving condition: Taylor action, or expm at large h)
    and a heating ramp at a held condition (T-grid interpolation)."""
    config = "taper_075_sweep_5"
    mdl = models[config]
    window = 0.3 if h >= 1e-3 else 0.05
    if case == "moving":
        t = np.arange(int(round(window / h))) * h
        s = man.ascent().inputs(t)
        U = np.stack([np.asarray(s[k], dtype=float) * np.ones_like(t) for k in SIGNALS], axis=1)
    else:
        U = _held_ramp(window, h)
    outs = ["tip_displacement", "lift", "pivot_moment"]
    inst = Inst(native, params={"config": config}, inputs=dict(zip(SIGNALS, U[0], strict=False)))
    vin = [native["vr"][k].valueReference for k in SIGNALS]
    vout = [native["vr"][k].valueReference for k in outs]
    Y = []
    for u in U:
        inst.fmu.setReal(vin, list(u))
        assert inst.step(h) in (OK, WARNING), inst.messages
        Y.append(inst.fmu.getReal(vout))
    n = mdl.n
    x = np.zeros(2 * n)
    ref = []
    for u in U:
        A, B, C, D = mdl.state_space(*u[5:9])  # mach, q_inf, a_inf, delta_T
        M = np.zeros((2 * n + 5, 2 * n + 5))
        M[: 2 * n, : 2 * n], M[: 2 * n, 2 * n :] = A * h, B * h
        E = scipy.linalg.expm(M)
        x = E[: 2 * n, : 2 * n] @ x + E[: 2 * n, 2 * n :] @ u[:5]
        y = C @ x + D @ u[:5]
        ref.append([y[0], y[n + 1], y[n + 2]])
    err = rel_peak_error(np.array(Y), np.array(ref)).max()
    assert err < 1e-12, err  # observed: at most 2e-14


def test_stability_margin_and_buckled(native, models):
    mdl = models["square"]
    for dT in (0.0, 150.0, 190.0):
        inst = Inst(native, params={"config": "square"}, inputs={"delta_T": dT, "mach": 9.0})
        A = mdl.state_space(9.0, inst.get(["q_inf"])[0], inst.get(["a_inf"])[0], dT)[0]
        ref = -np.linalg.eigvals(A).real.max()
        # the C eigensolver and LAPACK's, each within Bauer-Fike's bound of the exact value
        bound = 2 * eigenvalue(A)
        assert inst.get(["stability_margin"])[0] == pytest.approx(ref, rel=0, abs=bound)
        assert inst.get_bool("buckled") == (dT >= mdl.buckling_t_ref)


# ------------------------------------------------ wall temperatures (heating)

WALL = ["T_wall_max", "T_wall_mean", "T_leading_edge", "delta_T_equivalent"]
T_0 = 293.15  # K, [thermal] initial_wall_temperature (default)


def _wall_tol(dT: float) -> float:
    """Bound of |T_wall - closed form|: the profile's mean is a sum of 400 x 8 positive
    Gauss terms (n eps of 0.45, hsvcs.fmu.heating), then T_0 + tau dT rounds twice."""
    return rounding(400 * 8) * 0.45 * abs(dT) + rounding(4) * (T_0 + 1.35 * abs(dT))


def _wall_closed_form(dT: float) -> list[float]:
    """The shipped 'edge' profile tau = 1.35 (2 eta - 1)^2: largest 1.35 (the edges),
    smallest 0 (mid-chord), mean 1.35 / 3 = 0.45, leading edge 1.35."""
    return [T_0 + dT * (1.35 if dT >= 0 else 0.0), T_0 + 0.45 * dT, T_0 + 1.35 * dT, dT]


@pytest.mark.parametrize("config", CONFIGS)
def test_wall_temperatures_are_the_closed_forms_of_the_edge_profile(native, pyfmu, models, config):
    cfg = models[config].config
    assert (cfg.heating.profile, cfg.heating.amplitude) == ("edge", 1.35)
    assert cfg.thermal.initial_wall_temperature == T_0
    nat = Inst(native, params={"config": config})
    py = Inst(pyfmu, params={"config": config})
    # the explicit defaults are accepted and change nothing (thermal_step: no effect)
    nat2 = Inst(native, params={"config": config, "heating": "prescribed", "thermal_step": 0.5})
    assert nat.init_status == py.init_status == nat2.init_status == OK
    for dT in (0.0, 100.0, -40.0, 183.7, -1e-3):
        for i in (nat, py, nat2):
            i.set(delta_T=dT)
        got = nat.get(WALL)
        assert got == pytest.approx(_wall_closed_form(dT), rel=0, abs=_wall_tol(dT)), (dT, got)
        assert nat2.get(WALL) == got
        # the pythonfmu FMU: T_0 + tau dT with the same baked numbers, in C and in Python
        # (an FMA contraction, e.g. on arm64, changes it by one rounding)
        assert got == pytest.approx(py.get(WALL), rel=rounding(2), abs=0.0)
        assert nat.step() == nat2.step() == OK  # (states do not enter them)
        assert nat.get(WALL) == got


def test_wall_temperatures_hold_their_last_valid_values_on_bad_inputs(native):
    nat = Inst(native, inputs={"delta_T": 50.0})
    good = nat.get(WALL)
    nat.set(delta_T=float("nan"))
    assert nat.get(WALL) == good
    assert nat.step() == ERROR
    nat.set(delta_T=-20.0)
    assert nat.get(WALL) == pytest.approx(_wall_closed_form(-20.0), rel=0, abs=_wall_tol(-20.0))


@pytest.mark.parametrize("dT", [40.0, -40.0, 0.0])
def test_wall_temperature_directional_derivatives(native, dT):
    """d/d delta_T is the profile number (T_wall_max: 1.35 at delta_T >= 0, the
    side its value uses, 0 below); nothing else enters them."""
    inst = Inst(native, inputs={"delta_T": dT, "mach": 9.0}, me=True)
    inst.fmu.enterContinuousTimeMode()
    vr = native["vr"]
    vu = [vr[k].valueReference for k in WALL]
    d_dT = inst.fmu.getDirectionalDerivative(vu, [vr["delta_T"].valueReference], [2.0])
    # 2 tau: the profile numbers (the mean: n eps, as _wall_tol) times the seed
    assert d_dT == pytest.approx(
        [2 * (1.35 if dT >= 0 else 0.0), 0.9, 2.7, 2.0], rel=rounding(400 * 8 + 2)
    )
    others = [n for n in SIGNALS if n != "delta_T"] + ["x[1]", "x[2]"]
    for k in others:
        assert (
            list(inst.fmu.getDirectionalDerivative(vu, [vr[k].valueReference], [1.0])) == [0.0] * 4
        ), k


# ---------------------------------------------------- Model Exchange


def test_model_exchange_cvode_matches_co_simulation(native):
    start = {"config": "taper_075", "alpha": 0.02, "delta_T": 50.0, "alpha_dot": 0.01}
    outs = ["tip_displacement", "lift"]
    cs = simulate_fmu(
        str(native["fmu"]),
        fmi_type="CoSimulation",
        stop_time=0.5,
        output_interval=H,
        start_values=start,
        output=outs,
    )
    me = simulate_fmu(
        str(native["fmu"]),
        fmi_type="ModelExchange",
        solver="CVode",
        stop_time=0.5,
        output_interval=H,
        relative_tolerance=1e-11,
        start_values=start,
        output=outs,
    )
    for o in outs:
        ref = np.interp(cs["time"], me["time"], me[o])
        assert np.abs(cs[o] - ref).max() < 1e-6 * np.abs(cs[o]).max(), o


def test_directional_derivatives_are_the_exact_jacobian(native, models):
    config, cond = (
        "taper_075_sweep_5",
        {"mach": 9.5, "q_inf": 1.1e5, "a_inf": 301.0, "delta_T": 40.0},
    )
    mdl = models[config]
    n = mdl.n
    rng = np.random.default_rng(9)
    u = rng.normal(size=5) * [0.01, 0.1, 1.0, 0.5, 2.0]
    inst = Inst(
        native,
        params={"config": config},
        inputs={**cond, **dict(zip(SIGNALS[:5], u, strict=False))},
        me=True,
    )
    inst.fmu.enterContinuousTimeMode()
    x = rng.normal(size=2 * n) * 1e-3
    inst.fmu.setContinuousStates((ctypes.c_double * (2 * n))(*x), 2 * n)
    vr = native["vr"]
    unknowns = (
        [f"der(x[{k}])" for k in range(1, 2 * n + 1)]
        + ["tip_displacement"]
        + [f"Q[{k}]" for k in range(1, n + 1)]
        + ["lift", "pivot_moment"]
        + [f"q_modal[{k}]" for k in range(1, n + 1)]
    )
    knowns = [f"x[{k}]" for k in range(1, 2 * n + 1)] + list(SIGNALS)
    vu = [vr[k].valueReference for k in unknowns]
    J = np.array(
        [inst.fmu.getDirectionalDerivative(vu, [vr[k].valueReference], [1.0]) for k in knowns]
    ).T

    def f(mach, q, a, T):
        A, B, C, D = mdl.state_space(mach, q, a, T)
        y = C @ x + D @ u
        return np.concatenate([A @ x + B @ u, y[: n + 3], x[:n]])

    A, B, C, D = mdl.state_space(cond["mach"], cond["q_inf"], cond["a_inf"], cond["delta_T"])
    Jx = np.vstack([A, C, np.eye(2 * n)[:n]])
    Ju = np.vstack([B, D, np.zeros((n, 5))])
    scale = lambda M: np.maximum(np.abs(M).max(axis=1, keepdims=True), 1e-300)
    assert (np.abs(J[:, : 2 * n] - Jx) / scale(Jx)).max() < 1e-12
    assert (np.abs(J[:, 2 * n : 2 * n + 5] - Ju) / scale(Ju)).max() < 1e-12
    # flight condition: against central differences of state_space
    for j, name in enumerate(SIGNALS[5:]):
        args = [cond["mach"], cond["q_inf"], cond["a_inf"], cond["delta_T"]]
        i = {"mach": 0, "q_inf": 1, "a_inf": 2, "delta_T": 3}[name]
        d = 1e-5 * max(abs(args[i]), 1.0)
        hi, lo = list(args), list(args)
        hi[i] += d
        lo[i] -= d
        fd = (f(*hi) - f(*lo)) / (2 * d)
        col = J[:, 2 * n + 5 + j]
        assert np.abs(col - fd).max() <= 1e-6 * max(np.abs(fd).max(), 1e-30), name


# ------------------------------------------------ messages and errors

BAD_INPUTS = [
    {"mach": 0.5},
    {"q_inf": -1.0},
    {"a_inf": 0.0},
    {"alpha": 2.0},
    {"alpha_dot": float("nan")},
    {"h_ddot": float("inf"), "mach": 0.9},
    # Python's repr of awkward floats
    {"mach": 0.1 + 0.2},
    {"q_inf": -1e-300},
    {"a_inf": -1.2345678901234567e20},
    {"alpha": 1e16},
    {"alpha": -1234567890123456.0},
    {"q_inf": -0.0001},
    {"q_inf": -1e-05},
]


@pytest.mark.parametrize(
    "bad", BAD_INPUTS, ids=lambda d: ",".join(f"{k}={v!r}" for k, v in d.items())
)
def test_invalid_input_error_same_text_state_kept(native, pyfmu, bad):
    py = Inst(pyfmu)
    nat = Inst(native, logging_on=False)  # errors reach the logger anyway
    for i in (py, nat):
        assert i.step() == OK
        i.messages.clear()
    before = nat.get(real_outputs(native))
    for i in (py, nat):
        i.set(**bad)
    assert nat.step() == ERROR
    assert py.step() == ERROR
    msg_n = [m for s, m in nat.messages if s == ERROR]
    msg_p = [m for s, m in py.messages if s == ERROR]
    assert len(msg_n) == 1 and msg_n == msg_p
    for name, _value in bad.items():
        assert f"'{name}'" in msg_n[0]
    states = [v.name for v in native["md"].modelVariables if v.name.startswith("x[")]
    x_before = nat.get(states)
    assert nat.step() == ERROR  # still invalid: still refused
    assert nat.get(states) == x_before  # the state is kept ...
    nat.set(alpha=0.0, alpha_dot=0.0, h_ddot=0.0, mach=12.0, q_inf=2e5, a_inf=299.0)
    assert nat.step() == OK  # ... and stepping resumes from it
    assert nat.t == pytest.approx(2 * H)
    assert np.all(np.isfinite(before))


WARN_CASES = {
    "mach_low": {"mach": 1.5},
    "mach_alpha": {"mach": 12.0, "alpha": 0.1},
    "mach_thick": {"mach": 31.0},
    "buckled": {"delta_T": 200.0},
    "two_at_once": {"mach": 1.5, "delta_T": 190.0},
}
NORMAL = {"mach": 12.0, "alpha": 0.0, "delta_T": 0.0}


@pytest.mark.parametrize("inputs", WARN_CASES.values(), ids=WARN_CASES.keys())
def test_warnings_same_text_once_per_episode_with_fmi2warning(native, pyfmu, inputs):
    """Each warning when its condition starts to hold and again only after it has
    cleared; the step that logged one returns fmi2Warning, in both FMUs alike."""
    py, nat = Inst(pyfmu), Inst(native, logging_on=False)
    runs = {}
    for i in (py, nat):
        statuses = []
        for values in (inputs, inputs, inputs, NORMAL, NORMAL, inputs, inputs):
            i.set(**values)
            statuses.append(i.step())
        runs[i is nat] = (statuses, [(s, m) for s, m in i.messages if s >= WARNING])
    (st_p, msg_p), (st_n, msg_n) = runs[False], runs[True]
    assert st_n == [WARNING, OK, OK, OK, OK, WARNING, OK], (st_n, msg_n)
    assert st_n == st_p and msg_n == msg_p
    k = len(msg_n) // 2
    assert k >= 1 and msg_n[:k] == msg_n[k:] and all(s == WARNING for s, _ in msg_n)
    assert all(m.endswith(" (reported once until the condition clears).") for _, m in msg_n)


@pytest.mark.parametrize("inputs", WARN_CASES.values(), ids=WARN_CASES.keys())
def test_warnings_of_start_values_at_initialization(native, pyfmu, inputs):
    py, nat = Inst(pyfmu, inputs=inputs), Inst(native, inputs=inputs, logging_on=False)
    assert nat.init_status == py.init_status == WARNING
    assert nat.messages == py.messages and nat.messages
    assert nat.step() == py.step() == OK  # the episode goes on: not again
    assert len(nat.messages) == len(py.messages)


@pytest.mark.parametrize(
    "inputs",
    [{"mach": 0.5}, {"mach": 0.5, "q_inf": -1.0, "alpha_dot": math.inf}, {"a_inf": float("nan")}],
)
def test_invalid_start_values_are_an_initialization_error(native, pyfmu, inputs):
    py, nat = Inst(pyfmu, inputs=inputs), Inst(native, inputs=inputs, logging_on=False)
    assert nat.init_status == py.init_status == ERROR
    errs = [m for s, m in nat.messages if s == ERROR]
    assert errs == [m for s, m in py.messages if s == ERROR] and len(errs) == 1
    assert errs[0].startswith("invalid start values: input '")
    assert nat.step() == ERROR  # still invalid
    nat.set(mach=12.0, q_inf=2e5, a_inf=299.0, alpha_dot=0.0)
    assert nat.step() == OK


@pytest.mark.parametrize(
    "params",
    [
        {"taper": 1.5},
        {"sweep": float("nan")},
        {"plate_thickness": -0.01},
        {"pivot": math.inf},
        {"piston_order": 4},
        {"n_modes": 500},
        {"n_modes": -1},
        {"temperature_profile": "hot"},
        {"temperature_profile": "it's"},
        {"taper": 0.0, "piston_order": 0},
        {"heating": "hot"},
        {"heating": " it's "},
        {"heating": ""},
        {"thermal_step": 0.0},
        {"thermal_step": 1.5},
        {"thermal_step": float("nan")},
        {"heating": "hot", "thermal_step": 2.0},
        {"thermal_step": 2.0, "piston_order": 0},
        {"thermal_step": -1.0, "temperature_profile": "hot"},
        {"aero_theory": "newtonian"},
        {"aero_theory": "newtonian", "heating": "hot"},
    ],
    ids=lambda d: ",".join(f"{k}={v!r}" for k, v in d.items()),
)
def test_parameter_errors_same_text_as_the_pythonfmu_fmu(native, pyfmu, params):
    py = Inst(pyfmu, params=params)
    nat = Inst(native, params=params, logging_on=False)
    assert nat.init_status == py.init_status == ERROR
    errs = [m for s, m in nat.messages if s == ERROR]
    assert errs == [m for s, m in py.messages if s == ERROR] and len(errs) == 1, (errs, py.messages)
    assert errs[0].endswith(". Call fmi2Reset and set valid parameters (docs/fmu.md).")
    assert nat.step() == ERROR


def test_native_accepts_local_piston_theory(native, pyfmu):
    """aero_theory = 'local' runs in the native FMU too (issue 19: tests/test_native_lpt.py
    compares it with the pythonfmu FMU); 'classical' is accepted and changes nothing."""
    nat = Inst(native, params={"aero_theory": "local"}, logging_on=False)
    assert nat.init_status == OK, nat.messages
    assert Inst(pyfmu, params={"aero_theory": "local"}).init_status == OK
    a = Inst(native, params={"aero_theory": "classical"}, logging_on=False)
    b = Inst(native, "i2", logging_on=False)
    assert a.init_status == b.init_status == OK
    assert a.step() == b.step() == OK
    names = ["tip_displacement", "lift", "stability_margin"]
    assert a.get(names) == b.get(names)


def test_messages_are_generated_from_the_python_runtime(monkeypatch):
    """A change of wording in the pythonfmu runtime changes the native formats."""
    from hsvcs.fmu import monitor as fmu_monitor
    from hsvcs.fmu import slave as fmu
    from hsvcs.model import limits
    from hsvcs.native import spec

    before = spec.messages()
    with pytest.raises(ValueError) as e:
        fmu.check_parameters({"heating": "X"}, {"heating"})
    assert before["heating"] == spec.Message(str(e.value).replace("'X'", "%s"), (("heating", "q"),))
    monkeypatch.setitem(fmu.STRING_VALUES, "heating", ("prescribed", "aerodynamic", "sun"))
    assert spec.messages()["heating"].fmt.endswith("allowed 'prescribed' or 'aerodynamic' or 'sun'")
    monkeypatch.undo()
    assert before["warn_mach_alpha"].args == (
        ("mach", "r"),
        ("alpha", "r"),
        ("fabs((mach) * (alpha))", "g"),
    )
    monkeypatch.setitem(
        fmu_monitor.WARNING_TEXTS, "mach_low", "M = {mach!r} < {mach_min:g}: 100% wrong"
    )
    monkeypatch.setattr(
        limits.Range, "message", lambda self, what, v: f"{what} bad: {v!r} not in {self.text()}"
    )
    after = spec.messages()
    assert (
        after["warn_mach_low"].fmt
        == "M = %s < 2: 100%% wrong (reported once until the condition clears)."
    )
    assert spec.input_messages()[5][0].fmt == "input 'mach' bad: %s not in [1, inf)"
    assert {k: v for k, v in after.items() if k != "warn_mach_low"} == {
        k: v for k, v in before.items() if k != "warn_mach_low"
    }


@pytest.mark.parametrize(
    "params, fragment",
    [
        (
            {"config": "taper_075", "taper": 0.5},
            "parameter 'taper' = 0.5 differs from the value 0.75",
        ),
        ({"n_modes": 20}, "parameter 'n_modes' = 20 differs from the value 15"),
        ({"temperature_profile": "uniform"}, "parameter 'temperature_profile' = 'uniform' differs"),
        ({"taper": 1.5}, "parameter 'taper' = 1.5 is outside the allowed range (0, 1]"),
        ({"piston_order": 4}, "parameter 'piston_order' = 4 is outside the allowed range [1, 3]"),
        ({"config": "no_such"}, "parameter 'config' = 'no_such' is not one of the configurations"),
    ],
)
def test_fixed_and_bad_parameters_are_errors(native, params, fragment):
    nat = Inst(native, params=params, logging_on=False)
    assert nat.init_status == ERROR
    errs = [m for s, m in nat.messages if s == ERROR]
    assert errs and fragment in errs[0], errs
    if "differs" in fragment or "no_such" in fragment:
        assert "--config" in errs[0]
    assert nat.step() == ERROR


@pytest.mark.parametrize("value", ["aerodynamic", " aerodynamic\n"])
@pytest.mark.parametrize("config", ["square", "taper_075"])
def test_aerodynamic_heating_initializes_and_resets(native, value, config, models):
    """Both heating modes run natively (issue 21; tests/test_native_heating.py): the value
    is stripped as check_parameters strips it; the field starts at T_0."""
    nat = Inst(native, params={"config": config, "heating": value}, logging_on=False)
    assert nat.init_status == OK, nat.messages
    t0 = models[config].config.thermal.initial_wall_temperature
    t_max, t_mean, t_eq = nat.get(["T_wall_max", "T_wall_mean", "delta_T_equivalent"])
    assert (t_max, t_eq) == (t0, 0.0)  # the largest cell; no rise
    assert abs(t_mean - t0) <= summed(np.full(400, t0)) / 400  # the mean of 400 cells
    assert nat.step() == OK
    # fmi2Reset, then 'prescribed'
    nat.fmu.reset()
    nat.fmu.setupExperiment(startTime=0.0)
    nat.fmu.enterInitializationMode()
    nat.set(config=config, heating=" prescribed ")
    assert nat.fmu.exitInitializationMode() == OK
    assert nat.step() == OK
    assert nat.fmu.getString([native["vr"]["heating"].valueReference]) == [b" prescribed "]


def test_baked_values_and_piston_order_are_accepted(native, models):
    cfg = models["taper_075"].config
    nat = Inst(
        native,
        params={
            "config": "taper_075",
            "taper": cfg.planform.taper,
            "n_modes": 15,
            "piston_order": 3,
        },
    )
    assert nat.init_status == OK and nat.step() == OK


# ------------------------------------------------ FMU state, instances


def test_fmu_state_serialization_and_many_instances(native):
    U = scenario(man.ascent(), 0.3)
    outs = ["tip_displacement", "lift", "q_modal[3]"]
    a = Inst(native, params={"config": "taper_085"}, name="a")
    b = Inst(native, params={"config": "square"}, name="b")
    vin = [native["vr"][k].valueReference for k in SIGNALS]
    vout = [native["vr"][k].valueReference for k in outs]
    ya = []
    for k, u in enumerate(U):
        for i in (a, b):  # interleaved instances
            i.fmu.setReal(vin, list(u))
            assert i.step() == OK
        ya.append(a.fmu.getReal(vout))
        if k == 99:
            blob = a.fmu.serializeFMUstate(a.fmu.getFMUstate())
    ref = run_cs(native, "taper_085", U, outs)
    assert np.array_equal(np.array(ya), ref)  # the other instance does not interfere
    c = Inst(native, params={"config": "taper_085"}, name="c")
    c.fmu.setFMUstate(c.fmu.deSerializeFMUstate(blob))
    c.t = 100 * H
    yc = []
    for u in U[100:]:
        c.fmu.setReal(vin, list(u))
        assert c.step() == OK
        yc.append(c.fmu.getReal(vout))
    assert np.array_equal(np.array(yc), ref[100:])  # deterministic: state + held inputs + h
    with pytest.raises(FMICallException):
        c.fmu.deSerializeFMUstate(b"not a state")


def test_restored_state_continues_bit_for_bit_moving_then_held(native):
    """The FMU state holds the condition of the last step (which selects the
    stepper): restored into a fresh instance, a run continues bit for bit along
    a moving condition (Taylor action) and then a held one (T-grid interpolation)."""
    config = "taper_075_sweep_5"
    moving = scenario(man.ascent(), 0.1)
    held = np.repeat(moving[-1:], 200, axis=0)
    held[:, 8] = moving[-1, 8] + np.arange(200) * 0.05  # heating ramp at a held condition
    held[150:, 8] = held[149, 8]  # then a constant condition
    U = np.concatenate([moving, held])
    outs = real_outputs(native)
    vin = [native["vr"][k].valueReference for k in SIGNALS]
    vout = [native["vr"][k].valueReference for k in outs]
    a = Inst(native, params={"config": config}, name="a")
    Y, blobs = [], {}
    for k, u in enumerate(U):
        if k in (50, 100, 130, 160):  # moving, switch, held ramp, constant
            blobs[k] = a.fmu.serializeFMUstate(a.fmu.getFMUstate())
        a.fmu.setReal(vin, list(u))
        assert a.step() == OK
        Y.append(a.fmu.getReal(vout))
    Y = np.array(Y)
    assert np.array_equal(Y, run_cs(native, config, U, outs))  # deterministic
    for k0, blob in blobs.items():
        c = Inst(native, params={"config": config}, name=f"c{k0}")
        c.fmu.setFMUstate(c.fmu.deSerializeFMUstate(blob))
        c.t = k0 * H
        yc = []
        for u in U[k0:]:
            c.fmu.setReal(vin, list(u))
            assert c.step() == OK
            yc.append(c.fmu.getReal(vout))
        assert np.array_equal(np.array(yc), Y[k0:]), k0
        c.free()
    # the held condition is part of the state: without it the first held step
    # would take the moving path, which agrees only to round-off
    d = Inst(native, params={"config": config}, name="d")
    d.fmu.setFMUstate(d.fmu.deSerializeFMUstate(blobs[130]))
    xs = [f"x[{k}]" for k in range(1, 2 * 15 + 1)]
    x = d.get(xs)
    e = Inst(
        native, params={"config": config}, name="e", inputs=dict(zip(SIGNALS, U[130], strict=False))
    )
    e.set(**dict(zip(xs, x, strict=False)))
    for i in (d, e):
        i.fmu.setReal(vin, list(U[130]))
        assert i.step() == OK
    yd, ye = np.array(d.get(outs)), np.array(e.get(outs))
    assert np.array_equal(yd, Y[130]) and not np.array_equal(ye, Y[130])
    assert np.abs(yd - ye).max() <= 1e-11 * np.abs(Y).max()


# ------------------------------------------------ rebuilt from its sources


def test_rebuild_from_sources_with_fmpy_gives_identical_outputs(native, tmp_path):
    from fmpy.build import build_platform_binary

    from hsvcs.native.build import CMAKE_OPTIONS

    _toolchain_or_fail()
    d = tmp_path / "fmu"
    shutil.copytree(native["dir"], d)
    shutil.rmtree(d / "binaries")
    build_platform_binary(d, cmake_options=dict(CMAKE_OPTIONS))
    assert (d / "binaries" / "linux64" / "HSVControlSurfaceNative.so").is_file()
    rebuilt = {**native, "dir": str(d)}
    U = scenario(man.ascent(), 0.2)
    outs = real_outputs(native)
    assert np.array_equal(
        run_cs(rebuilt, "validation_r050_sweep_10", U, outs),
        run_cs(native, "validation_r050_sweep_10", U, outs),
    )


# ------------------------------------------------ hosts without Python


@pytest.fixture(scope="session")
def driver(tmp_path_factory) -> Path:
    """tests/native_driver.c compiled with the system C compiler."""
    from hsvcs.fmu.shim import compile_c

    _toolchain_or_fail()
    exe = tmp_path_factory.mktemp("driver") / "native_driver"
    return compile_c(
        [ROOT / "tests" / "native_driver.c"],
        exe,
        flags=("-D_POSIX_C_SOURCE=200809L", "-Wall"),
        libs=("-ldl", "-lm"),
    )


def driver_args(
    native: dict[str, Any], nsteps: int, mode: str, config: str | None = None
) -> list[str]:
    vr = native["vr"]
    lib = Path(native["dir"]) / "binaries" / "linux64" / "HSVControlSurfaceNative.so"
    args = [str(lib), native["md"].guid, str(nsteps), mode] + [
        str(vr[k].valueReference)
        for k in ("tip_displacement", "lift", "pivot_moment", "q_modal[1]", "config")
    ]
    return args + ([config] if config else [])


def driver_inputs(t: np.ndarray) -> np.ndarray:
    """The moving scenario of native_driver.c, columns in SIGNALS order."""
    w = 2 * math.pi * 0.5
    z = np.zeros_like(t)
    return np.stack(
        [
            0.02 * np.sin(w * t),
            0.02 * w * np.cos(w * t),
            -0.02 * w * w * np.sin(w * t),
            z,
            z,
            8.0 + 0.2 * t,
            5e4 * (1.0 - 0.01 * t),
            295.0 - 0.1 * t,
            5.0 * t,
        ],
        axis=1,
    )


def test_c_driver_in_a_clean_environment_matches_fmpy(native, driver):
    r = subprocess.run(
        ["env", "-i", str(driver), *driver_args(native, 300, "print", "taper_075")],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 0, r.stderr
    Y = np.array([[float(v) for v in line.split()] for line in r.stdout.splitlines()])
    t = np.arange(300) * H
    ref = run_cs(
        native,
        "taper_075",
        driver_inputs(t),
        ["tip_displacement", "lift", "pivot_moment", "q_modal[1]"],
    )
    # time: the FMU's sum of 300 steps against (k + 1) H; outputs: the C driver's inputs
    # (glibc sin/cos) and numpy's differ by an ulp, carried by a stable linear step map at
    # most once per step
    assert np.allclose(Y[:, 0], t + H, rtol=rounding(t.size), atol=0)
    assert rel_peak_error(Y[:, 1:], ref).max() < rounding(2 * t.size)


COSIM_SCRIPT = """
import sys
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimObserver import CosimObserver
from libcosimpy.CosimSlave import CosimLocalSlave
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
log_output_level(CosimLogLevel.ERROR)
fmu, h, n = sys.argv[1], float(sys.argv[2]), int(sys.argv[3])
ex = CosimExecution.from_step_size(step_size=int(round(h * 1e9)))
i = ex.add_local_slave(local_slave=CosimLocalSlave(fmu_path=fmu, instance_name="surface"))
refs = {v.name.decode(): v.reference for v in ex.slave_variables(i)}
ex.string_initial_value(i, refs["config"], "square")
ex.real_initial_value(i, refs["alpha"], 0.02)
ex.real_initial_value(i, refs["delta_T"], 50.0)
obs = CosimObserver.create_last_value()
ex.add_observer(observer=obs)
for _ in range(n):
    assert ex.step()
    vrs = [refs["tip_displacement"], refs["lift"]]
    print("ROW", *obs.last_real_values(slave_index=i, variable_references=vrs))
"""


def test_libcosim_runs_the_native_fmu(native, tmp_path):
    pytest.importorskip("libcosimpy")
    script = tmp_path / "cosim.py"
    script.write_text(COSIM_SCRIPT)
    r = subprocess.run(
        [sys.executable, str(script), str(native["fmu"]), str(H), "200"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 0, r.stderr[-3000:]
    got = np.array(
        [
            [float(v) for v in line.split()[1:]]
            for line in r.stdout.splitlines()
            if line.startswith("ROW ")
        ]
    )
    U = np.tile([0.02, 0, 0, 0, 0, 12.0, 0, 0, 50.0], (200, 1))
    start = {v.name: v.start for v in native["md"].modelVariables if v.name in ("q_inf", "a_inf")}
    U[:, 6], U[:, 7] = float(start["q_inf"]), float(start["a_inf"])
    ref = run_cs(native, "square", U, ["tip_displacement", "lift"])
    # libcosim's step is h in whole nanoseconds (h rounded to and back from an integer):
    # an ulp of h, carried at most once per step of the 200
    assert rel_peak_error(got, ref).max() < rounding(2 * 200)


def test_ssp_ascent_in_libcosim_with_the_native_surface(native, tmp_path, ascent_cosim):
    """The SSP ascent (examples/ssp) with HSVControlSurfaceNative in place of the
    pythonfmu surface, run by libcosim: equal to the pythonfmu surface's run."""
    pytest.importorskip("libcosimpy")
    b = ascent_cosim(tmp_path / "ascent", stop=0.3, step=H)
    a = ascent_cosim(tmp_path / "native", stop=0.3, step=H, surface=native["fmu"])
    for s in SIGNALS:  # the same coupling in both runs
        assert np.array_equal(a[f"surface.{s}"], b[f"surface.{s}"]), s
    for o in ("tip_displacement", "lift", "pivot_moment", "stability_margin"):
        k = f"surface.{o}"
        assert np.abs(a[k] - b[k]).max() <= 1e-9 * np.abs(b[k]).max(), o


# ------------------------------------------------ baking a new design


def test_bake_a_new_design_with_config(tmp_path):
    _toolchain_or_fail()
    design = tmp_path / "my_design.toml"
    design.write_text(
        (MODELS / "taper_085.toml").read_text().replace("taper = 0.85", "taper = 0.9")
    )
    assert "taper = 0.9" in design.read_text()
    r = subprocess.run(
        [
            sys.executable,
            str(ROOT / "build_fmu.py"),
            "--native",
            "--dest",
            str(tmp_path),
            "--config",
            "square",
            "--config",
            str(design),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stdout + r.stderr
    fmu = tmp_path / "HSVControlSurfaceNative.fmu"
    b = {"md": read_model_description(str(fmu)), "dir": extract(str(fmu), str(tmp_path / "x"))}
    b["vr"] = {v.name: v for v in b["md"].modelVariables}
    mdl = load_model(design)
    U = scenario(man.ascent(), 0.05)
    Y = run_cs(b, "my_design", U, ["lift"])
    n, x, ref = mdl.n, np.zeros(2 * mdl.n), []
    for u in U:
        A, B, C, D = mdl.state_space(*u[5:9])
        M = np.zeros((2 * n + 5, 2 * n + 5))
        M[: 2 * n, : 2 * n], M[: 2 * n, 2 * n :] = A * H, B * H
        E = scipy.linalg.expm(M)
        x = E[: 2 * n, : 2 * n] @ x + E[: 2 * n, 2 * n :] @ u[:5]
        ref.append((C @ x + D @ u[:5])[n + 1])
    assert rel_peak_error(Y[:, 0], np.array(ref)) < 1e-9
    nat = Inst(b, params={"config": "my_design", "taper": 0.9})
    assert nat.init_status == OK
    nat = Inst(b, params={"config": "taper_085"}, logging_on=False)
    assert nat.init_status == ERROR and "square, my_design" in nat.messages[0][1]
    r = subprocess.run(
        [
            sys.executable,
            str(ROOT / "build_fmu.py"),
            "--native",
            "--dest",
            str(tmp_path),
            "--config",
            "no_such_design",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode != 0 and "no_such_design" in r.stderr and "taper_075" in r.stderr


def test_missing_toolchain_fails_with_what_to_install(monkeypatch):
    from hsvcs.native import build

    monkeypatch.setattr(build.shutil, "which", lambda name: None)
    with pytest.raises(build.ToolchainError, match="install.*gcc cmake"):
        build.check_toolchain()


# ------------------------------------------ robustness (issue 17; docs/native_fmu.md)

HEADER = 104  # StateHeader: magic 8, GUID 64, time 8, phase 4, type 4, size 8, checksum 8
CHECKSUM_AT = 96


def _fnv1a64(data: bytes) -> int:
    """FNV-1a, 64 bit (the published offset basis and prime), written out here."""
    h = 0xCBF29CE484222325
    for byte in data:
        h = ((h ^ byte) * 0x100000001B3) & 0xFFFFFFFFFFFFFFFF
    return h


def _reseal(blob: bytearray) -> bytes:
    """The state with its checksum recomputed: every byte but the checksum field."""
    h = _fnv1a64(bytes(blob[:CHECKSUM_AT]) + bytes(blob[CHECKSUM_AT + 8 :]))
    blob[CHECKSUM_AT : CHECKSUM_AT + 8] = h.to_bytes(8, sys.byteorder)
    return bytes(blob)


def _status(fn, *args) -> int:
    try:
        return fn(*args)
    except FMICallException as e:
        return e.status


def _refuses_double(inst: Inst, blob: bytes, at: int, value: float) -> list[str]:
    """Restore ``blob`` with the double at byte ``at`` replaced by ``value`` (checksum
    resealed): it must be refused; the error messages it logged."""
    bad = bytearray(blob)
    bad[at : at + 8] = np.float64(value).tobytes()
    inst.new_messages()
    with pytest.raises(FMICallException):
        inst.fmu.deSerializeFMUstate(_reseal(bad))
    return [m for st, m in inst.new_messages() if st == ERROR]


def _snapshot(inst: Inst) -> list[float]:
    names = [*real_outputs(inst.b), *(f"x[{k}]" for k in range(1, 5))]
    return inst.get(names)


def _mutations(blob: bytes) -> dict[str, tuple[bytes, str]]:
    """Corrupted copies of a serialized state and a fragment of the message each gives."""
    body_flip = bytearray(blob)
    body_flip[HEADER + 700] ^= 0x10
    unterminated = bytearray(blob)  # config[256] follows the 9 doubles of the inputs
    unterminated[HEADER + 72 : HEADER + 72 + 256] = b"x" * 256
    bad_magic = bytearray(blob)
    bad_magic[0] ^= 0xFF
    return {
        "body bit flip": (bytes(body_flip), "checksum does not match"),
        "unterminated string, resealed": (
            _reseal(unterminated),
            "field 'config' is not a terminated",
        ),
        "truncated": (blob[:-1], f"{len(blob) - 1} bytes are not a state"),
        "extended": (blob + b"\0", f"{len(blob) + 1} bytes are not a state"),
        "bad magic, resealed": (_reseal(bad_magic), "not a state of this FMU"),
    }


def test_a_serialized_state_carries_the_fnv1a_checksum_of_its_bytes(native):
    inst = Inst(native, params={"config": "square"})
    assert inst.step() == OK
    blob = inst.fmu.serializeFMUstate(inst.fmu.getFMUstate())
    assert len(blob) == HEADER + int.from_bytes(blob[88:96], sys.byteorder)  # size field
    assert blob[:8] == b"hsvnst04"
    assert _reseal(bytearray(blob)) == blob  # our FNV-1a of its bytes is the stored one


@pytest.mark.parametrize("kind", list(_mutations(b"\0" * 4000)))
def test_a_corrupted_state_is_an_error_and_the_instance_keeps_its_state(native, kind):
    ref = Inst(native, params={"config": "taper_085"}, name="ref")
    inst = Inst(native, params={"config": "taper_085"}, inputs={"alpha": 0.01})
    ref.set(alpha=0.01)
    for _ in range(5):
        assert inst.step() == OK and ref.step() == OK
    blob = inst.fmu.serializeFMUstate(inst.fmu.getFMUstate())
    bad, fragment = _mutations(blob)[kind]
    assert inst.step() == OK and ref.step() == OK  # move on: a restore would be visible
    before = _snapshot(inst)
    inst.new_messages()
    with pytest.raises(FMICallException):
        inst.fmu.deSerializeFMUstate(bad)
    msgs = inst.new_messages()
    assert any(s == ERROR and fragment in m and "previous state is kept" in m for s, m in msgs), (
        msgs
    )
    assert _snapshot(inst) == before
    assert inst.step() == OK and ref.step() == OK  # and it continues as if nothing happened
    assert _snapshot(inst) == _snapshot(ref)


def test_a_state_of_the_other_interface_type_is_refused(native):
    cs = Inst(native, params={"config": "square"})
    me = Inst(native, params={"config": "square"}, me=True, name="me")
    blob = cs.fmu.serializeFMUstate(cs.fmu.getFMUstate())
    with pytest.raises(FMICallException):
        me.fmu.deSerializeFMUstate(blob)
    assert any("written by a Co-Simulation instance" in m for _, m in me.messages), me.messages


def _held_at(blob: bytes, inst: Inst) -> int:
    """The offset of Model.held (mach, q_inf, a_inf, alpha) in a saved state: the last
    place of the three condition inputs' bytes, past the inputs (9 doubles)."""
    cond = np.array(inst.get(["mach", "q_inf", "a_inf"])).tobytes()
    at = blob.rfind(cond)
    assert at > HEADER + 72, "the held condition is not in the state"
    return at


@pytest.mark.parametrize("theory", ["classical", "local"])
def test_the_held_condition_carries_alpha_under_local_theory(native, theory):
    """Model.held[3]: the step's alpha under local piston theory (alpha enters A: a new
    alpha is a moving condition), 0 under classical; checked like the rest of the held
    condition when a state is set (finite, within the input's range)."""
    inst = Inst(native, params={"config": "square", "aero_theory": theory}, inputs={"alpha": 0.01})
    assert inst.step() == OK
    blob = inst.fmu.serializeFMUstate(inst.fmu.getFMUstate())
    at = _held_at(blob, inst) + 24
    alpha = np.frombuffer(blob[at : at + 8])[0]
    assert alpha == (0.01 if theory == "local" else 0.0)
    before = _snapshot(inst)
    for bad_alpha in (math.nan, 10.0):
        errs = _refuses_double(inst, blob, at, bad_alpha)
        assert errs and "held condition alpha" in errs[0], errs
        assert _snapshot(inst) == before
    inst.free()


def test_a_state_of_the_previous_layout_is_refused_naming_its_format(native):
    """A state of format hsvnst03 (before Model.held had alpha: 8 bytes shorter) is refused
    with a message naming both formats; the instance keeps its state."""
    inst = Inst(native, params={"config": "square"})
    assert inst.step() == OK
    blob = bytearray(inst.fmu.serializeFMUstate(inst.fmu.getFMUstate()))
    at = _held_at(bytes(blob), inst) + 24
    old = blob[:at] + blob[at + 8 :]  # held[3] removed
    old[:8] = b"hsvnst03"
    old[88:96] = (int.from_bytes(blob[88:96], sys.byteorder) - 8).to_bytes(8, sys.byteorder)
    before = _snapshot(inst)
    inst.new_messages()
    with pytest.raises(FMICallException):
        inst.fmu.deSerializeFMUstate(_reseal(old))
    errs = [m for st, m in inst.new_messages() if st == ERROR]
    assert errs and "format hsvnst03" in errs[0] and "hsvnst04" in errs[0], errs
    assert "previous state is kept" in errs[0]
    assert _snapshot(inst) == before
    inst.free()


def _equilibrium(models, config: str, u: np.ndarray) -> np.ndarray:
    """x of the static equilibrium A x + B u = 0 at the condition of the inputs u."""
    A, B, _, _ = models[config].state_space(*u[5:9])
    return np.linalg.solve(A, -B @ u[:5])


@pytest.mark.parametrize("held", [False, True])
@pytest.mark.parametrize("h", [4e6, 1e9])
def test_a_very_long_step_reaches_the_static_equilibrium(native, models, held, h):
    """h >= 4e6 s overflowed the substep count (int) of issue 17: zero substeps, fmi2OK
    and a state that did not move. Exactly, a stable system settles at x = -A^-1 B u
    (Phi = exp(A h) underflows to 0 for h far beyond the slowest decay time)."""
    config = "square"
    inst = Inst(native, params={"config": config}, inputs={"alpha": 0.01})
    if held:
        assert inst.step() == OK
    u = np.array(inst.get(list(SIGNALS)))
    assert inst.step(h) == OK, inst.messages
    n = models[config].n
    x = np.array(inst.get([f"x[{k}]" for k in range(1, 2 * n + 1)]))
    ref = _equilibrium(models, config, u)
    A = models[config].state_space(*u[5:9])[0]
    # the static problem A x = -B u has relative condition number cond(A) (about 2e7
    # here): the reference solve and the FMU's limit exp(A h) -> 0 of Gamma =
    # A^-1 (exp(A h) - I) B, two backward-stable evaluations, agree to a small multiple
    # of cond(A) eps. The bug of issue 17 (state unchanged, x = 0) is off by 100 %.
    tol = 10.0 * np.linalg.cond(A) * np.finfo(float).eps
    assert np.abs(x - ref).max() <= tol * np.abs(ref).max(), (np.abs(x - ref).max(), tol)
    assert inst.t == h + (1e-3 if held else 0.0)


@pytest.mark.parametrize(
    ("inputs", "h", "held", "fragment"),
    [
        ({}, 1e303, False, "h = 1e+303 s at mach = 12.0"),
        ({}, 1e303, True, "h = 1e+303 s at mach = 12.0"),
        ({}, 1e308, False, "h = 1e+308 s"),
        ({}, 1e17, True, "more than 64 squarings"),
        ({"q_inf": 1e100}, 1e-3, False, "q_inf = 1e+100 Pa"),
        ({"delta_T": 1e154}, 1e-3, False, "delta_T = 1e+154 K"),
        ({"delta_T": 1e308}, 1e-3, True, "delta_T = 1e+308 K: the system matrices A, B overflow"),
        (
            {"delta_T": -1e308},
            1e-3,
            False,
            "delta_T = -1e+308 K: the system matrices A, B overflow",
        ),
    ],
)
def test_a_step_that_cannot_be_taken_is_an_error_saying_why(native, inputs, h, held, fragment):
    inst = Inst(native, params={"config": "square"}, inputs={"alpha": 0.01})
    if held:
        assert inst.step() == OK
    t0 = inst.t
    before = _snapshot(inst)
    kept = dict(zip(inputs, inst.get(list(inputs)), strict=True))
    inst.set(**inputs)
    inst.new_messages()
    assert inst.step(h) == ERROR
    msgs = [m for s, m in inst.new_messages() if s == ERROR]
    assert any(fragment in m and "the state is kept" in m for m in msgs), msgs
    inst.set(**kept)
    assert _snapshot(inst) == before and inst.t == t0
    margin = inst.get(["stability_margin"])[0]  # bounded too (balancing with inf norms hung)
    assert math.isfinite(margin)


def test_stability_margin_of_an_overflowing_system_is_nan_with_a_warning(native):
    inst = Inst(native, params={"config": "square"}, inputs={"delta_T": 1e308})
    assert math.isnan(inst.get(["stability_margin"])[0])
    assert any(s == WARNING and "is not finite" in m for s, m in inst.messages), inst.messages


def _fn(inst: Inst, name: str, *argtypes):
    f = getattr(inst.fmu.dll, name)
    f.argtypes, f.restype = [ctypes.c_void_p, *argtypes], ctypes.c_int
    return lambda *a: f(inst.fmu.component, *a)


def test_calls_the_fmi_state_machine_forbids_are_errors(native):
    inst = Inst(native, init=False)
    assert _status(inst.fmu.exitInitializationMode) == ERROR  # without enter
    assert _status(inst.fmu.terminate) == ERROR  # before initialization
    assert inst.step() == ERROR  # before initialization
    inst.initialize({"config": "square"})
    assert _status(inst.fmu.setupExperiment) == ERROR  # only when instantiated
    assert _status(inst.fmu.enterInitializationMode) == ERROR
    assert inst.step() == OK
    inst.fmu.terminate()
    vr = [native["vr"]["alpha"].valueReference]
    assert _status(inst.fmu.setReal, vr, [0.1]) == ERROR  # an input after terminate
    assert inst.step() == ERROR  # a step after terminate
    msgs = [m for s, m in inst.messages if s == ERROR]
    assert sum("not allowed in terminated" in m for m in msgs) == 2, msgs
    assert inst.get(["alpha"]) == [0.0]  # reading stays allowed
    inst.fmu.reset()  # and reset leads back
    inst.initialize({"config": "square"})
    assert inst.step() == OK


def test_calls_of_the_other_interface_type_are_errors(native):
    cs = Inst(native, params={"config": "square"})
    me = Inst(native, params={"config": "square"}, me=True, name="me")
    x = (ctypes.c_double * 30)()
    assert _fn(cs, "fmi2EnterContinuousTimeMode")() == ERROR
    assert _fn(cs, "fmi2GetContinuousStates", ctypes.c_void_p, ctypes.c_size_t)(x, 30) == ERROR
    assert _fn(cs, "fmi2SetTime", ctypes.c_double)(0.5) == ERROR
    assert (
        _fn(me, "fmi2DoStep", ctypes.c_double, ctypes.c_double, ctypes.c_int)(0.0, 1e-3, 1) == ERROR
    )
    assert any("Model Exchange function" in m for _, m in cs.messages), cs.messages
    assert any("Co-Simulation function" in m for _, m in me.messages), me.messages
    assert _fn(cs, "fmi2DoStep", ctypes.c_double, ctypes.c_double, ctypes.c_int)(0.0, 1e-3, 1) == OK


def test_bad_instantiation_arguments_give_null_and_a_double_free_is_harmless(native):
    inst = Inst(native, params={"config": "square"})
    f = inst.fmu.fmi2Instantiate
    cb = ctypes.byref(inst._callbacks)
    guid, res = native["md"].guid.encode(), b"file:///tmp"
    assert f(b"x", 7, guid, res, cb, 0, 0) is None  # unknown fmuType
    assert f(None, 1, guid, res, cb, 0, 0) is None
    assert f(b"", 1, guid, res, cb, 0, 0) is None
    assert f(b"x", 1, b"{not the GUID}", res, cb, 0, 0) is None
    msgs = " ".join(m for _, m in inst.messages)
    assert "fmuType must be" in msgs and "instanceName must be a non-empty string" in msgs, msgs
    other = f(b"other", 1, guid, res, cb, 0, 0)
    assert other is not None
    free = inst.fmu.dll.fmi2FreeInstance
    free.argtypes, free.restype = [ctypes.c_void_p], None
    free(other)
    free(other)  # detected through the list of live instances: nothing is read or freed
    inst.free()


def test_more_exposed_modes_than_any_baked_configuration(tmp_path):
    """An FMU exposing Q[1..15] whose only configuration keeps 4 modes: Q[5..15] and
    q_modal[5..15] are 0 and the rest is the model's (before: the held-output buffer was
    sized by the largest baked n, and the outputs past it were written out of bounds)."""
    _toolchain_or_fail()
    from hsvcs.build import data_dir
    from hsvcs.native.build import build_native

    design = tmp_path / "four_modes.toml"
    design.write_text(
        (MODELS / "square.toml").read_text().replace("n_modes = 15 ", "n_modes = 4 ", 1)
    )
    assert "n_modes = 4" in design.read_text()
    fmu = build_native(tmp_path / "four.fmu", [design], data_dir(), 15)
    code = (
        "import json, sys\n"
        "from fmpy import simulate_fmu\n"
        "names = [f'Q[{k}]' for k in range(1, 16)] + [f'q_modal[{k}]' for k in range(1, 16)]\n"
        "r = simulate_fmu(sys.argv[1], stop_time=0.05, output_interval=1e-3, output=names,\n"
        "                 start_values={'config': 'four_modes', 'alpha': 0.02})\n"
        "print(json.dumps({n: float(abs(r[n]).max()) for n in names}))\n"
    )
    r = subprocess.run(
        [sys.executable, "-c", code, str(fmu)], capture_output=True, text=True, timeout=120
    )
    assert r.returncode == 0, r.stderr
    peak = json.loads(r.stdout.splitlines()[-1])
    for k in range(1, 16):
        for name in (f"Q[{k}]", f"q_modal[{k}]"):
            assert (peak[name] > 0) if k <= 4 else (peak[name] == 0.0), (name, peak[name])
