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
PRESCRIBED = [s for s in SCENARIOS.values() if s.heating == "prescribed"]
#: issue 21's agreement of the two paths, relative to each output's peak
PEAK_TOL = 1e-9


@pytest.fixture(autouse=True)
def _not_forced(monkeypatch):
    """These tests choose the path themselves (the suite may run with the Python path
    forced, HSVCS_FMU_RUNTIME=python)."""
    monkeypatch.delenv(compiled.FORCE_ENV, raising=False)


@pytest.fixture(scope="module")
def runtime(tmp_path_factory) -> Path:
    """libhsvcs_runtime.so, built as hsvcs build-fmu builds it into the FMU."""
    if not (shutil.which("gcc") or shutil.which("cc")):
        pytest.fail("no C compiler: the compiled runtime cannot be built (apt-get install gcc)")
    from hsvcs.native.build import build_runtime

    return build_runtime(tmp_path_factory.mktemp("rt") / compiled.LIBRARY, data_dir(), N_EXPOSED)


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


def test_what_the_c_runtime_lacks_runs_in_python(runtime):
    """By design, so without a message (docs/fmu.md, "Compiled runtime")."""
    for params, what in (
        ({"heating": "aerodynamic"}, "heating"),
        ({"aero_theory": "local"}, "local"),
    ):
        c = core(runtime, params)
        c.initialize()
        assert c.loaded is not None and c.loaded.compiled is None
        assert what in c.loaded.compiled_why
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
