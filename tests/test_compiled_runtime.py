"""The pythonfmu FMU's compiled runtime (issue 21; hsvcs.fmu.compiled, native/c/runtime_api.c).

The compiled path (the native FMU's C stepper over the run-time configuration) and the
Python path (hsvcs.fmu.stepper, the reference) are two independent implementations of
the held-input step (a Taylor series of the action / exact expm on different
balancings): the issue's bound for their disagreement is 1e-9 of each output's peak, on
every shipped scenario the C code supports. The compiled path and the native FMU run the
same C function (advance() of hsvcs_model.c) on the same tables, so they agree to the
rounding of a differently compiled copy of it.
"""

from __future__ import annotations

import json
import math
import os
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from hsvcs.build import data_dir
from hsvcs.fmu import compiled
from hsvcs.fmu.slave import MessageLog, SlaveCore, Status, state_from_bytes, state_to_bytes
from hsvcs.model.system import INPUT_NAMES
from hsvcs.validation.scenarios import SCENARIOS, SIGNALS, Scenario

N_EXPOSED = 15
#: the shipped prescribed-heating scenarios of the classical theory (local piston theory:
#: tests/test_compiled_lpt.py)
PRESCRIBED = [
    s
    for s in SCENARIOS.values()
    if s.heating == "prescribed" and s.parameters.get("aero_theory", "classical") == "classical"
]
#: issue 21's agreement of the two paths, relative to each output's peak
PEAK_TOL = 1e-9


@pytest.fixture(autouse=True)
def _not_forced(monkeypatch):
    """These tests choose the path themselves (the suite may run with the Python path
    forced, HSVCS_FMU_RUNTIME=python)."""
    monkeypatch.delenv(compiled.FORCE_ENV, raising=False)


def core(runtime: Path | str | None, params: dict[str, Any] | None = None) -> SlaveCore:
    c = SlaveCore(MessageLog(), n_exposed=N_EXPOSED, runtime=runtime)
    for k, v in (params or {}).items():
        assert c.set_param(k, v) == Status.OK
    return c


def run(c: SlaveCore, scn: Scenario) -> np.ndarray:
    """The exposed outputs at every communication point of ``scn`` (rows), as a host records
    them: inputs u(t_k), doStep(t_k, h), then the outputs."""
    t, U = scn.input_table()
    idx = [c.input_index[n] for n in SIGNALS]
    c.set_inputs(idx, U[0].tolist())
    assert c.initialize() != Status.ERROR, c._log.take()  # type: ignore[attr-defined]
    rows = [list(c.outputs())]
    for k in range(len(t) - 1):
        c.set_inputs(idx, U[k].tolist())
        assert c.step(float(t[k]), scn.step) != Status.ERROR, c._log.take()  # type: ignore[attr-defined]
        rows.append(list(c.outputs()))
    return np.array(rows)


def scenario_params(scn: Scenario) -> dict[str, Any]:
    p = dict(scn.parameters)
    if scn.config_file:
        p["config"] = scn.config_file
    return p


@pytest.mark.parametrize("scn", PRESCRIBED, ids=[s.name for s in PRESCRIBED])
def test_the_compiled_path_equals_the_python_path_on_every_shipped_scenario(runtime, scn):
    fast, ref = core(runtime, scenario_params(scn)), core(None, scenario_params(scn))
    y_fast, y_ref = run(fast, scn), run(ref, scn)
    assert fast.loaded is not None and fast.loaded.compiled is not None
    assert ref.loaded is not None and ref.loaded.compiled is None
    peak = np.abs(y_ref).max(axis=0)
    live = peak > 0.0  # Q[k], q_modal[k] past n are 0 on both paths
    assert np.all(y_fast[:, ~live] == 0.0)
    err = (np.abs(y_fast - y_ref).max(axis=0) / np.where(live, peak, 1.0))[live]
    worst = c_name = None
    if err.max() > PEAK_TOL:
        k = int(np.argmax(err))
        worst, c_name = err[k], [n for n, ok in zip(fast.out_names, live, strict=True) if ok][k]
    assert err.max() <= PEAK_TOL, f"{scn.name}: {c_name} differs by {worst:.3g} of its peak"


def test_the_compiled_path_equals_the_native_fmu(runtime, tmp_path):
    """The same C step function (advance()) on the same tables, through fmpy."""
    from fmpy import simulate_fmu

    from hsvcs.native.build import build_native

    scn = SCENARIOS["fig15"] if "fig15" in SCENARIOS else PRESCRIBED[0]
    fmu = build_native(tmp_path / "n.fmu", ["square"], data_dir(), N_EXPOSED)
    t, U = scn.input_table()
    inputs = np.array(
        [tuple(row) for row in np.column_stack([t, U])],
        dtype=[("time", float)] + [(n, float) for n in SIGNALS],
    )
    names = ["tip_displacement", "lift", "pivot_moment", "q_modal[1]", "q_modal[2]"]
    res = simulate_fmu(
        str(fmu),
        start_time=scn.start,
        stop_time=scn.stop,
        step_size=scn.step,
        output_interval=scn.step,
        input=inputs,
        output=names,
        start_values={"config": "square"},
    )
    fast = core(runtime, scenario_params(scn))
    y = run(fast, scn)
    for name in names:
        col = y[:, fast.output_index[name]]
        peak = np.abs(col).max()
        # fmpy records from t_1 on with the inputs of t_k held: the host's sample k + 1
        nat = res[name][: len(col)]
        d = np.abs(nat[1:] - col[1 : len(nat)]).max() / peak
        # the bound (fmpy's own input sampling and the CMake build's -O3 rounding
        # differ from this path's: measured 2e-11 of the peak)
        assert d <= PEAK_TOL, f"{name}: {d:.3g} of its peak"


def test_without_the_library_the_python_path_steps_and_says_so_once(tmp_path):
    log = MessageLog()
    c = SlaveCore(log, n_exposed=N_EXPOSED, runtime=tmp_path / "missing" / compiled.LIBRARY)
    assert c.runtime is None
    assert c.initialize() == Status.OK
    assert c.loaded is not None and c.loaded.compiled is None
    said = [m for s, m in log.take() if "compiled runtime not used" in m]
    assert len(said) == 1 and "missing" in said[0]
    assert c.step(0.0, 1e-3) == Status.OK
    c.initialized = False  # reload (new parameters): not said again
    assert c.set_param("piston_order", 2) == Status.OK
    assert c.initialize() == Status.OK
    assert not [m for _, m in log.take() if "compiled runtime" in m]


def test_a_file_that_is_not_the_library_falls_back(tmp_path):
    bad = tmp_path / compiled.LIBRARY
    bad.write_bytes(b"not an ELF file")
    lib, why = compiled.load_runtime(bad)
    assert lib is None and "does not load" in why


def test_the_environment_variable_forces_the_python_path(runtime, monkeypatch):
    monkeypatch.setenv(compiled.FORCE_ENV, "python")
    c = core(runtime)
    assert c.runtime is None
    c.initialize()
    assert c.loaded is not None and c.loaded.compiled is None
    assert not c._log.take()  # type: ignore[attr-defined]  # asked for: not said


def test_both_theories_take_the_compiled_path(runtime):
    """Local piston theory too (tests/test_compiled_lpt.py), without a message."""
    for params in ({"aero_theory": "classical"}, {"aero_theory": "local"}):
        c = core(runtime, params)
        c.initialize()
        assert c.loaded is not None and c.loaded.compiled is not None
        assert not any("compiled runtime" in m for _, m in c._log.take())  # type: ignore[attr-defined]


def _drive(c: SlaveCore, steps: int, t0: float, h: float = 1e-3) -> tuple[float, list[list[float]]]:
    """Steps of a moving condition then a held one, and the outputs after each."""
    ys, t = [], t0
    idx = [c.input_index[n] for n in ("alpha", "mach", "delta_T")]
    for k in range(steps):
        moving = k < steps // 2
        c.set_inputs(idx, [0.01 * math.sin(40 * t), 12.0 + (t if moving else 0.0), 50.0 + 10 * t])
        assert c.step(t, h) != Status.ERROR
        ys.append(list(c.outputs()))
        t += h
    return t, ys


def test_the_state_round_trips_bit_for_bit_on_the_compiled_path(runtime):
    c = core(runtime)
    c.initialize()
    assert c.loaded is not None and c.loaded.compiled is not None
    t, _ = _drive(c, 40, 0.0)
    saved = state_to_bytes(c.get_state())
    _, first = _drive(c, 40, t)
    x_first = c.x.copy()
    c.set_state(state_from_bytes(saved))
    _, again = _drive(c, 40, t)
    assert again == first and np.array_equal(c.x, x_first)
    other = core(runtime)  # another instance continues the same way
    other.initialize()
    other.set_state(json.loads(saved))
    _, theirs = _drive(other, 40, t)
    assert theirs == first


def test_bad_inputs_give_the_python_paths_messages_and_keep_the_state(runtime):
    msgs = []
    for rt in (runtime, None):
        c = core(rt)
        c.initialize()
        _drive(c, 10, 0.0)
        x0, t0 = c.x.copy(), c.time
        out = []
        for name, v in (("mach", math.nan), ("q_inf", -1.0), ("a_inf", math.inf)):
            before = c.inp[c.input_index[name]]
            c.set_input(name, v)
            assert c.step(c.time, 1e-3) == Status.ERROR
            c.set_input(name, before)
        assert c.step(c.time, 0.0) == Status.ERROR
        assert np.array_equal(c.x, x0) and c.time == t0
        out = [m for s, m in c._log.take() if s == Status.ERROR]  # type: ignore[attr-defined]
        assert len(out) == 4
        msgs.append(out)
    assert msgs[0] == msgs[1]


def test_an_overflowing_state_is_rejected_with_the_python_paths_message(runtime):
    """A state near the bound X_MAX that the step carries past it (an unstable system)."""
    msgs = []
    for rt in (runtime, None):
        c = core(rt)
        c.initialize()
        c.x = np.full(c.x.shape, 0.9e154)
        x0 = c.x.copy()
        assert c.step(0.0, 0.05) == Status.ERROR
        assert np.array_equal(c.x, x0) and c.time == 0.0
        msgs.append([m for s, m in c._log.take() if s == Status.ERROR])  # type: ignore[attr-defined]
    assert msgs[0] == msgs[1] and "overflowing" in msgs[0][0]


def test_the_tables_have_the_layout_the_c_code_reads(runtime):
    lib, _ = compiled.load_runtime(runtime)
    assert lib is not None
    from hsvcs.model.system import load_model

    m = load_model(None)
    total = sum(a.size for _, a in compiled.config_arrays(m))
    assert total == lib.lib.hsvrt_tables_len(int(m.n))
    assert lib.nin == len(SIGNALS) and lib.nout == 3 + 2 * N_EXPOSED
    assert INPUT_NAMES == tuple(SIGNALS[: len(INPUT_NAMES)])


# -- ownership: what C reads must be its own (issue 21, second round) -----------------


def _moving_inputs(k: int) -> list[float]:
    t = 1e-3 * k
    return [0.01 * math.sin(30 * t), 0.3 * math.cos(30 * t), -9 * math.sin(30 * t), 0.0, 0.0]


def test_the_c_instance_keeps_no_pointer_into_the_models_arrays(runtime):
    """hsvrt_new copies the tables: a stepper whose model (and every array config_arrays
    packed from it) Python has freed, the freed memory then reused and filled with NaN,
    steps bit for bit as one whose model is alive."""
    import gc
    import weakref

    from hsvcs.fmu.slave import X_MAX
    from hsvcs.model.system import load_model

    lib, _ = compiled.load_runtime(runtime)
    assert lib is not None
    kept = load_model(None)
    ref = compiled.CompiledStepper(lib, kept, N_EXPOSED, X_MAX)
    gone = load_model(None)
    sizes = [a.size for _, a in compiled.config_arrays(gone)]
    watch = weakref.ref(gone)
    probe = compiled.CompiledStepper(lib, gone, N_EXPOSED, X_MAX)
    del gone
    gc.collect()
    assert watch() is None  # no Python reference to the model is left
    junk = [np.full(s, np.nan) for s in sizes * 8]  # the freed blocks, reused
    zs = []
    for st in (ref, probe):
        z = np.zeros(2 * int(kept.n) + len(INPUT_NAMES))
        st.bind(z)
        zs.append(z)
    for k in range(60):
        inp = [*_moving_inputs(k), 12.0 + 1e-3 * k, 30000.0 - k, 295.0, 80.0]
        assert ref.step(inp, 1e-3, False) == 0 and probe.step(inp, 1e-3, False) == 0
        assert list(ref.y) == list(probe.y)
    assert np.array_equal(zs[0], zs[1]) and np.isfinite(zs[0]).all() and len(junk) > 0


def test_the_bound_state_buffer_lives_as_long_as_its_stepper(runtime):
    """C writes into the buffer bind() was given: the stepper holds it, and the C instance
    is freed exactly once (by the finalizer; calling it again does nothing)."""
    import gc
    import weakref

    from hsvcs.fmu.slave import X_MAX
    from hsvcs.model.system import load_model

    lib, _ = compiled.load_runtime(runtime)
    assert lib is not None
    m = load_model(None)
    st = compiled.CompiledStepper(lib, m, N_EXPOSED, X_MAX)
    st.bind(np.zeros(2 * int(m.n) + len(INPUT_NAMES)))
    gc.collect()
    inp = [*_moving_inputs(3), 12.0, 30000.0, 295.0, 80.0]
    assert st.step(inp, 1e-3, False) == 0
    fin, buf = st._finalizer, weakref.ref(st._z)
    del st
    gc.collect()
    assert not fin.alive and buf() is None
    assert fin() is None  # no second hsvrt_free


#: steps the compiled path through fmpy: two instances, a state saved from one and
#: restored into both (serialized too), one freed while another steps, reset,
#: terminate/freeInstance, then the process exits (pythonfmu's teardown included)
_VALGRIND_DRIVER = """
import gc, math, sys
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
fmu = sys.argv[1]
md = read_model_description(fmu)
vr = {v.name: v.valueReference for v in md.modelVariables}
def inst(name):
    f = FMU2Slave(guid=md.guid, unzipDirectory=extract(fmu),
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
    f.instantiate(); f.setupExperiment(startTime=0.0)
    f.enterInitializationMode(); f.exitInitializationMode()
    return f
names = ("alpha", "alpha_dot", "alpha_ddot", "h_dot", "h_ddot", "mach", "q_inf", "a_inf",
         "delta_T")
vrs, out = [vr[n] for n in names], [vr["tip_displacement"], vr["Q[1]"], vr["lift"]]
def row(k, moving):
    t = k * 1e-3
    return [0.01 * math.sin(30 * t), 0.3 * math.cos(30 * t), -9 * math.sin(30 * t), 0.0, 0.0,
            10.0 + (t if moving else 0.0), 30000.0 + (1000 * t if moving else 0.0), 295.0,
            50.0 + 100 * t]
def step(f, k, moving):
    f.setReal(vrs, row(k, moving)); f.doStep(k * 1e-3, 1e-3); f.getReal(out)
a, b = inst("a"), inst("b")
for k in range(100):
    step(a, k, True); step(b, k, False)
    if k == 25:
        s = a.getFMUstate(); ser = a.serializeFMUstate(s)
    if k == 50:
        a.setFMUstate(s); a.freeFMUstate(s)
        s2 = b.deSerializeFMUstate(ser); b.setFMUstate(s2); b.freeFMUstate(s2)
c = inst("c")
for k in range(50):
    step(c, k, True)
    if k == 10:
        a.terminate(); a.freeInstance(); gc.collect()
    step(b, k, True)
b.reset(); b.setupExperiment(startTime=0.0); b.enterInitializationMode()
b.exitInitializationMode()
for k in range(20):
    step(b, k, True)
d = FMU2Slave(guid=md.guid, unzipDirectory=extract(fmu),  # local piston theory (C edge flow)
              modelIdentifier=md.coSimulation.modelIdentifier, instanceName="d")
d.instantiate(); d.setupExperiment(startTime=0.0); d.enterInitializationMode()
d.setString([vr["aero_theory"]], ["local"]); d.exitInitializationMode()
for k in range(40):
    step(d, k, True)
    if k == 20:  # a detached shock: refused (by the C step on the fast path), kept
        d.setReal([vr["mach"], vr["alpha"]], [3.0, 0.6])
        try:
            d.doStep(k * 1e-3, 1e-3)
        except Exception:
            pass
d.terminate(); d.freeInstance()
used = [m for n, m in sys.modules.items() if n.startswith("_hsvcs_fmu") and n.endswith("compiled")]
assert used and all(m._LOADED for m in used), "the FMU stepped on the Python path"
for f in (b, c):
    f.terminate(); f.freeInstance()
gc.collect()
print("ok")
"""


@pytest.mark.slow
def test_the_compiled_path_under_valgrind(fmu_path, tmp_path):
    """No invalid read, write or free on the compiled path through fmpy (two instances,
    state save / restore / serialize, one freed while another steps, reset, teardown at
    exit; about 40 s). The benchmark's one abort at exit ("corrupted double-linked list")
    was pythonfmu's own library in its reference FMUs (now wrapped with the shim)."""
    import subprocess
    import sys

    if shutil.which("valgrind") is None:
        pytest.skip("valgrind is not installed")
    from test_pythonfmu_robustness import VALGRIND_SUPPRESSIONS

    supp = tmp_path / "ldso.supp"
    supp.write_text(VALGRIND_SUPPRESSIONS)
    driver = tmp_path / "driver.py"
    driver.write_text(_VALGRIND_DRIVER)
    cmd = [
        "valgrind", "--error-exitcode=99", "--undef-value-errors=no",
        f"--suppressions={supp}", sys.executable, str(driver), str(fmu_path),
    ]  # fmt: skip
    env = {
        **{k: v for k, v in os.environ.items() if k != compiled.FORCE_ENV},
        "PYTHONMALLOC": "malloc",
        "OPENBLAS_NUM_THREADS": "1",
    }
    r = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=900, cwd=tmp_path)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-5000:]
    assert r.stdout.strip().endswith("ok") and "ERROR SUMMARY: 0 errors" in r.stderr


def test_the_warnings_checked_in_c_are_the_python_paths(runtime):
    """The compiled step reports which warnings hold (the native FMU's checks); the slave
    logs the episodes that start with the Python path's messages, at the same steps."""
    logs = []
    for rt in (runtime, None):
        c = core(rt)
        c.initialize()
        assert (c.loaded.compiled is not None) == (rt is not None)  # type: ignore[union-attr]
        idx = [c.input_index[n] for n in ("alpha", "mach", "delta_T")]
        t = 0.0
        for k in range(120):
            # M tau_w past 1, |M alpha| past 1, delta_T past buckling: each starts and clears
            mach = 1.5 + 0.55 * k if k < 60 else 34.0 - 0.55 * (k - 60)  # tau_w 0.0336
            alpha = 0.12 if 30 <= k < 50 else 0.01
            dT = 200.0 if 70 <= k < 80 else 20.0
            c.set_inputs(idx, [alpha, mach, dT])
            assert c.step(t, 1e-3) != Status.ERROR
            t += 1e-3
        logs.append(c._log.take())  # type: ignore[attr-defined]
    assert logs[0] == logs[1]
    assert len([m for s, m in logs[0] if s == Status.WARNING]) >= 4


# -- the aerodynamic heating mode on the compiled path ----------------------------------

AERO = [
    (SCENARIOS["aero_heating"], {}),
    (SCENARIOS["ascent"], {"heating": "aerodynamic"}),
    (SCENARIOS["fig15"], {"heating": "aerodynamic"}),
]


def run_heated(c: SlaveCore, scn: Scenario) -> np.ndarray:
    """:func:`run` with the wall temperatures' rise over T_0 and buckled appended."""
    t, U = scn.input_table()
    idx = [c.input_index[n] for n in SIGNALS]
    c.set_inputs(idx, U[0].tolist())
    assert c.initialize() != Status.ERROR, c._log.take()  # type: ignore[attr-defined]
    assert c.loaded is not None and c.loaded.heat is not None
    t0 = c.loaded.heat.coupling.thermal.initial_temperature

    def row() -> list[float]:
        tw = [v - t0 for v in c.thermal_outputs()[:3]]
        return [*c.outputs(), *tw, c.thermal_outputs()[3], float(c.buckled())]

    rows = [row()]
    for k in range(len(t) - 1):
        c.set_inputs(idx, U[k].tolist())
        assert c.step(float(t[k]), scn.step) != Status.ERROR, c._log.take()  # type: ignore[attr-defined]
        rows.append(row())
    return np.array(rows)


@pytest.mark.parametrize("scn,extra", AERO, ids=[s.name for s, _ in AERO])
def test_the_aerodynamic_mode_steps_in_c_and_equals_the_python_path(runtime, scn, extra):
    """Issue 21: the temperature rise and each structural output's peak to 1e-9, the
    field carried by the C instance (its Python copy stays at the start until asked)."""
    p = {**scenario_params(scn), **extra}
    fast, ref = core(runtime, p), core(None, p)
    y_fast, y_ref = run_heated(fast, scn), run_heated(ref, scn)
    assert fast.loaded is not None and fast.loaded.heat_in_c
    assert ref.loaded is not None and ref.loaded.compiled is None
    peak = np.abs(y_ref).max(axis=0)
    live = peak > 0.0
    assert np.all(y_fast[:, ~live] == 0.0)
    err = (np.abs(y_fast - y_ref).max(axis=0) / np.where(live, peak, 1.0))[live]
    assert err.max() <= PEAK_TOL, f"{scn.name}: {err.max():.3g} of a peak"
    assert y_ref[-1, -5] > 1.0  # the field did heat up (K)
    assert fast._log.take() == ref._log.take()  # type: ignore[attr-defined]


def test_the_aerodynamic_state_round_trips_bit_for_bit_on_the_compiled_path(runtime):
    p = {"heating": "aerodynamic", "thermal_step": 0.002}
    c = core(runtime, p)
    c.initialize()
    assert c.loaded is not None and c.loaded.heat_in_c
    t, _ = _drive(c, 40, 0.0)
    saved = state_to_bytes(c.get_state())
    _, first = _drive(c, 40, t)
    x_first, th_first = c.x.copy(), c.thermal_outputs()
    c.set_state(state_from_bytes(saved))
    _, again = _drive(c, 40, t)
    assert again == first and np.array_equal(c.x, x_first) and c.thermal_outputs() == th_first
    other = core(None, p)  # the Python path continues a compiled path's state the same way
    other.initialize()
    other.set_state(json.loads(saved))
    _, theirs = _drive(other, 40, t)
    worst = np.abs(np.array(theirs) - np.array(first)).max() / np.abs(np.array(first)).max()
    assert worst <= PEAK_TOL


def test_a_detached_shock_is_refused_with_the_python_paths_message(runtime):
    msgs = []
    for rt in (runtime, None):
        c = core(rt, {"heating": "aerodynamic"})
        c.initialize()
        _drive(c, 5, 0.0)
        x0, t0, state = c.x.copy(), c.time, c.get_state()
        c.set_inputs([c.input_index["mach"], c.input_index["alpha"]], [1.2, 0.3])
        assert c.step(c.time, 1e-3) == Status.ERROR
        assert (
            np.array_equal(c.x, x0)
            and c.time == t0
            and c.get_state()["heating"] == state["heating"]
        )
        msgs.append([m for s, m in c._log.take() if s == Status.ERROR])  # type: ignore[attr-defined]
    assert msgs[0] == msgs[1] and len(msgs[0]) == 1
