"""Local piston theory on the pythonfmu FMU's compiled runtime (issue 19 in C, issue 21's path).

With ``aero_theory = 'local'`` the compiled runtime (native/c/runtime_api.c over
hsvcs_model.c: the C edge flow of native/c/edgeflow.c at the input alpha weighting the
configuration's tables, ``hsvrt_set_local``) steps the pythonfmu FMU. Checked against the
Python reference path (hsvcs.model.edgeflow, hsvcs.model.aero.local_weights and the
affine stepper of hsvcs.fmu.stepper: independent implementations of the edge flow and of
the step):

- the SSP ascent with local piston theory (scenario lpt_ascent: mach, q_inf, a_inf and
  alpha move every step) and the Fig. 15 manoeuvre (mach, q_inf, a_inf held, alpha moving),
  in both heating modes: every output within the derived bound below, and the same log;
- alpha enters A (the edge flow follows the mean incidence), so a condition whose alpha
  moves is a moving condition: Fig. 15 takes one exact step matrix per step on the
  reference path (not a T grid of them at every new alpha), on the compiled path the
  slave asks for no held step; with alpha held too it is a held condition again;
- a detached shock mid-run is fmi2Error with the message of
  :func:`hsvcs.model.edgeflow.detachment` on both paths, and the state is kept; the C call
  itself refuses it (``EDGE``) with that message and writes nothing;
- local piston theory's own warning (a near-sonic face) is the same on both paths;
- a state saved on the compiled path continues bit for bit, and on the Python path;
- ``HSVCS_FMU_RUNTIME=python`` still forces the Python path.

The bound of the two paths' disagreement, relative to each output's peak, is derived from
what each path certifies per step, summed over the N steps (errors carried forward by a
response that does not grow faster than its peak): at most ``2 GRID_TOL`` from the two T-grid
interpolations of a held condition (if any; each within GRID_TOL = 1e-12 of the exact step matrix,
hsvcs.fmu.stepper), ``2 EDGE_TOL`` from the two edge flows (equal to 1e-12 relative,
tests/test_native_heating.py), and 64 roundings of each path's expm / Taylor step
(tolerance.rounding). Issue 19's own criterion (1e-9 of the peak) is checked too; the measured
disagreement is 3e-13 (lpt_ascent) and 2e-10 (Fig. 15, which flutters at its end).
"""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest

from hsvcs.fmu import compiled
from hsvcs.fmu.slave import SlaveCore, Status, state_from_bytes, state_to_bytes
from hsvcs.model import edgeflow as E
from hsvcs.validation.scenarios import SCENARIOS, SIGNALS, Scenario
from test_compiled_runtime import (  # the same runtime build and helpers
    PEAK_TOL,
    _not_forced,  # noqa: F401 (autouse fixture)
    core,
    run,
    run_heated,
    scenario_params,
)
from tolerance import rounding

LOCAL = {"aero_theory": "local"}
HEATING = {"prescribed": {}, "aerodynamic": {"heating": "aerodynamic"}}
#: per-step budgets of the bound (module docstring): the T grid's and the edge flow's
#: tolerance, and 64 roundings of the expm / Taylor step, each for each path
GRID_TOL = 1e-12
EDGE_TOL = 1e-12
PER_STEP = 2 * GRID_TOL + 2 * EDGE_TOL + 2 * rounding(64)

CASES = [
    (SCENARIOS["lpt_ascent"], "prescribed"),
    (SCENARIOS["lpt_ascent"], "aerodynamic"),
    (SCENARIOS["fig15"], "prescribed"),
    (SCENARIOS["fig15"], "aerodynamic"),
]


def _bound(scn: Scenario) -> float:
    """The derived bound of the module docstring for the N steps of ``scn``."""
    steps = round((scn.stop - scn.start) / scn.step)
    return steps * PER_STEP


def _params(scn: Scenario, heating: str) -> dict:
    return {**scenario_params(scn), **LOCAL, **HEATING[heating]}


@pytest.mark.parametrize(
    "scn,heating", CASES, ids=[f"{s.name}-{h}" for s, h in CASES]
)  # fmt: skip
def test_local_on_the_compiled_path_equals_the_python_path(runtime, scn, heating):
    p = _params(scn, heating)
    fast, ref = core(runtime, p), core(None, p)
    runner = run if heating == "prescribed" else run_heated
    y_fast, y_ref = runner(fast, scn), runner(ref, scn)
    assert fast.loaded is not None and fast.loaded.compiled is not None
    assert fast.loaded.compiled.local and fast.loaded.local
    assert ref.loaded is not None and ref.loaded.compiled is None
    assert fast.loaded.heat_in_c == (heating == "aerodynamic")
    peak = np.abs(y_ref).max(axis=0)
    live = peak > 0.0  # Q[k], q_modal[k] past n are 0 on both paths
    assert np.all(y_fast[:, ~live] == 0.0)
    err = (np.abs(y_fast - y_ref).max(axis=0) / np.where(live, peak, 1.0))[live]
    bound = _bound(scn)
    assert err.max() <= bound, f"{scn.name}: {err.max():.3g} of a peak > {bound:.3g}"
    assert err.max() <= PEAK_TOL, f"{scn.name}: {err.max():.3g} of a peak (issue 19: 1e-9)"
    assert fast._log.take() == ref._log.take()  # type: ignore[attr-defined]


def test_local_takes_the_compiled_path_without_a_note(runtime):
    c = core(runtime, LOCAL)
    assert c.initialize() == Status.OK
    assert c.loaded is not None and c.loaded.compiled is not None
    assert not any("compiled runtime" in m for _, m in c._log.take())  # type: ignore[attr-defined]


def test_forcing_the_python_path_still_works_for_local(runtime, monkeypatch):
    scn = SCENARIOS["lpt_ascent"]
    p = _params(scn, "prescribed")
    monkeypatch.setenv(compiled.FORCE_ENV, "python")
    forced = core(runtime, p)
    y_forced = run(forced, scn)
    assert forced.runtime is None and forced.loaded is not None and forced.loaded.compiled is None
    assert not [m for _, m in forced._log.take() if "compiled" in m]  # type: ignore[attr-defined]  # asked for: not said
    monkeypatch.delenv(compiled.FORCE_ENV)
    y_ref = run(core(None, p), scn)
    assert np.array_equal(y_forced, y_ref)  # the same (Python) code path: exact


def _steps(c: SlaveCore, n: int, t: float, h: float = 1e-3) -> float:
    """n steps of a moving condition (mach, alpha) from t; returns the new time."""
    idx = [c.input_index[k] for k in ("alpha", "mach")]
    for _ in range(n):
        c.set_inputs(idx, [0.01 * math.sin(40 * t), 12.0 + t])
        assert c.step(t, h) != Status.ERROR, c._log.take()  # type: ignore[attr-defined]
        t += h
    return t


@pytest.mark.parametrize("heating", list(HEATING))
def test_a_detached_shock_mid_run_is_the_same_error_and_keeps_the_state(runtime, heating):
    """Mach 3 at alpha 0.6 rad detaches the lower front shock: fmi2Error with the message
    of edgeflow.detachment on both paths; x, the time, the outputs and the field are kept,
    and the next valid step succeeds."""
    tau = None
    msgs = []
    for rt in (runtime, None):
        c = core(rt, {**LOCAL, **HEATING[heating]})
        assert c.initialize() != Status.ERROR
        assert (c.loaded.compiled is not None) == (rt is not None)  # type: ignore[union-attr]
        tau = c.loaded.model.config.airfoil.thickness_ratio  # type: ignore[union-attr]
        t = _steps(c, 20, 0.0)
        x0, t0, y0, state = c.x.copy(), c.time, list(c.outputs()), c.get_state()
        th0 = c.thermal_outputs()
        c._log.take()  # type: ignore[attr-defined]
        c.set_inputs([c.input_index["mach"], c.input_index["alpha"]], [3.0, 0.6])
        assert c.step(t, 1e-3) == Status.ERROR
        msgs.append([m for s, m in c._log.take() if s == Status.ERROR])  # type: ignore[attr-defined]
        assert np.array_equal(c.x, x0) and c.time == t0
        kept = {k: v for k, v in c.get_state().items() if k != "inputs"}  # (the host's)
        assert kept == {k: v for k, v in state.items() if k != "inputs"}
        assert c.thermal_outputs() == th0
        c.set_inputs([c.input_index["mach"], c.input_index["alpha"]], [12.0 + t, 0.01])
        assert c.step(t, 1e-3) != Status.ERROR
        assert list(c.outputs()) != y0
    why = E.detachment(3.0, 0.6, tau)
    assert why is not None and "the shock on the lower front face detaches" in why
    assert msgs[0] == msgs[1] and len(msgs[0]) == 1, msgs
    assert msgs[0][0].startswith(why), msgs


def test_the_c_call_refuses_a_detached_shock_with_the_python_message(runtime):
    """Behind the slave's own check: hsvrt_step and hsvrt_outputs return EDGE, hsvrt_why
    is edgeflow.detachment's message, and neither the state nor the outputs are written."""
    c = core(runtime, LOCAL)
    c.initialize()
    _steps(c, 10, 0.0)
    cs = c.loaded.compiled  # type: ignore[union-attr]
    assert cs is not None
    inp = list(c.inp)
    inp[c.input_index["mach"]], inp[c.input_index["alpha"]] = 3.0, -0.6
    z0, y0 = c._z.copy(), list(cs.y)
    assert cs.step(inp, 1e-3, False) == compiled.EDGE
    tau = c.loaded.model.config.airfoil.thickness_ratio  # type: ignore[union-attr]
    assert cs.why() == E.detachment(3.0, -0.6, tau)
    assert "upper front face" in cs.why()
    assert np.array_equal(c._z, z0) and list(cs.y) == y0
    assert not cs.outputs(inp) and list(cs.y) == y0


def test_the_near_sonic_warning_is_the_same_on_both_paths(runtime):
    """Local piston theory's own limit (an edge Mach below 2: Mach 2.5 at alpha 0.3
    compresses the lower front face to about 1.7), once per episode, at the same steps; the
    classical M tau and M alpha warnings are not given."""
    assert min(f.mach for f in E.face_states(2.5, 1.0, 1.0, 0.3, 0.0336)) < 2.0
    logs = []
    for rt in (runtime, None):
        c = core(rt, LOCAL)
        c.initialize()
        idx = [c.input_index[k] for k in ("alpha", "mach")]
        t = 0.0
        for k in range(60):
            near = 10 <= k < 20 or 40 <= k < 45
            c.set_inputs(idx, [0.3 if near else 0.01, 2.5 if near else 12.0])
            assert c.step(t, 1e-3) != Status.ERROR
            t += 1e-3
        logs.append(c._log.take())  # type: ignore[attr-defined]
    assert logs[0] == logs[1]
    warned = [m for s, m in logs[0] if s == Status.WARNING]
    assert len(warned) == 2 and all("near-sonic" in m for m in warned), warned


def test_a_local_state_round_trips_bit_for_bit_on_the_compiled_path(runtime):
    c = core(runtime, LOCAL)
    c.initialize()
    t = _steps(c, 40, 0.0)
    saved = state_to_bytes(c.get_state())
    t1 = _steps(c, 40, t)
    first, x_first = list(c.outputs()), c.x.copy()
    c.set_state(state_from_bytes(saved))
    assert _steps(c, 40, t) == t1
    assert list(c.outputs()) == first and np.array_equal(c.x, x_first)  # same path: exact
    other = core(None, LOCAL)  # the Python path continues the compiled path's state
    other.initialize()
    other.set_state(json.loads(saved))
    _steps(other, 40, t)
    worst = np.abs(other.x - x_first).max() / np.abs(x_first).max()
    assert worst <= 40 * PER_STEP


def test_the_c_edge_flow_verdict_is_the_python_one(runtime):
    """The monitor's edge-flow check on the compiled path (hsvrt_edge_ok) against the
    Python edge flow (ValidityMonitor's own) on a grid of Mach 1.2-40 and alpha -0.6..0.6
    rad: attached, detached shocks (either face) and expansions to vacuum (Mach 30 at
    0.2 rad: the upper rear face) alike."""
    c = core(runtime, LOCAL)
    c.initialize()
    L = c.loaded
    assert L is not None and L.compiled is not None and L.monitor.edge_check is not None
    tau = L.model.config.airfoil.thickness_ratio
    inp = list(c.inp)
    im, ia = c.input_index["mach"], c.input_index["alpha"]
    kinds = set()
    for mach in (1.2, 1.5, 2.0, 3.0, 5.0, 8.0, 12.0, 20.0, 30.0, 40.0):
        for alpha in np.linspace(-0.6, 0.6, 25):
            inp[im], inp[ia] = mach, float(alpha)
            why = L.monitor._local_flow(mach, float(alpha))[0]  # the Python verdict
            ok = L.compiled.edge_ok(inp)
            assert ok == (why is None), (mach, alpha, why)
            if not ok:
                assert L.compiled.why() == why, (mach, alpha)  # the same message too
            assert L.monitor.edge_check(inp) == why  # what the monitor sees (None: valid)
            kinds.add("ok" if why is None else ("vacuum" if "vacuum" in why else "detached"))
    assert kinds == {"ok", "detached", "vacuum"}
    assert E.detachment(1.2, 0.0, tau) is None  # the grid's low corner is attached at 0


def test_an_expansion_to_vacuum_mid_run_is_the_same_error(runtime):
    msgs = []
    for rt in (runtime, None):
        c = core(rt, LOCAL)
        c.initialize()
        t = _steps(c, 10, 0.0)
        x0 = c.x.copy()
        c._log.take()  # type: ignore[attr-defined]
        c.set_inputs([c.input_index["mach"], c.input_index["alpha"]], [30.0, 0.2])
        assert c.step(t, 1e-3) == Status.ERROR
        assert np.array_equal(c.x, x0)
        msgs.append([m for s, m in c._log.take() if s == Status.ERROR])  # type: ignore[attr-defined]
    assert msgs[0] == msgs[1] and len(msgs[0]) == 1 and "vacuum" in msgs[0][0], msgs


def _fig15_held_flags(c: SlaveCore, scn: Scenario, U: np.ndarray) -> list[bool]:
    """Step ``c`` through the input rows ``U`` of ``scn``; the ``held`` flag of each step."""
    flags: list[bool] = []
    L = c.loaded
    assert L is not None
    target = L.compiled if L.compiled is not None else L.stepper
    orig = target.step

    def step(*a, **kw):
        flags.append(bool(a[4] if L.compiled is None else a[2]))
        return orig(*a, **kw)

    target.step = step  # type: ignore[method-assign]
    idx = [c.input_index[n] for n in SIGNALS]
    for k in range(len(U) - 1):
        c.set_inputs(idx, U[k].tolist())
        assert c.step(k * scn.step, scn.step) != Status.ERROR, c._log.take()  # type: ignore[attr-defined]
    del target.step
    return flags


@pytest.mark.parametrize("path", ["python", "compiled"])
def test_a_held_mach_q_a_with_a_moving_alpha_is_a_moving_condition(runtime, path):
    """Fig. 15 (mach, q_inf, a_inf constant, alpha moving every step): under local theory
    every step after the first is a moving condition's (the reference path: one exact
    step matrix per step, instead of a T grid's six nodes at every new alpha); under
    classical theory, where alpha does not enter A, and under local theory with alpha held
    too, the held condition's path as before (the T grid: far fewer step matrices)."""
    scn = SCENARIOS["fig15"]
    _, U = scn.input_table()
    ia = SIGNALS.index("alpha")
    assert np.all(np.diff(U[:-1, ia]) != 0.0)  # alpha moves every step
    assert np.all(np.ptp(U[:, [SIGNALS.index(k) for k in ("mach", "q_inf", "a_inf")]], axis=0) == 0)
    frozen = U.copy()
    frozen[:, ia] = U[0, ia]
    rt = runtime if path == "compiled" else None
    steps = len(U) - 1
    runs = {}
    for name, p, rows in (
        ("local", LOCAL, U),
        ("classical", {}, U),
        ("local, alpha held", LOCAL, frozen),
    ):
        c = core(rt, {**scenario_params(scn), **p})
        c.set_inputs([c.input_index[n] for n in SIGNALS], rows[0].tolist())
        assert c.initialize() != Status.ERROR
        flags = _fig15_held_flags(c, scn, rows)
        assert c.loaded is not None and (c.loaded.compiled is None) == (rt is None)
        runs[name] = (flags, c.loaded.stepper.n_expm)
    assert len(runs["local"][0]) == steps
    assert not any(runs["local"][0])  # never held
    for name in ("classical", "local, alpha held"):
        assert runs[name][0] == [False] + [True] * (steps - 1), name  # held after the first
    if rt is None:  # the reference path's count of exact step matrices
        assert runs["local"][1] == steps  # one per step: alpha is new at every step
        assert runs["classical"][1] < steps // 4
        assert runs["local, alpha held"][1] < steps // 4


@pytest.mark.parametrize("theory", ["classical", "local"])
def test_a_version_5_state_still_loads(runtime, theory):
    """A state of version 5 (held = [mach, q_inf, a_inf], no alpha): classical, the held
    condition gets alpha 0 and continues bit for bit as the version-6 state (along a held
    condition); local, the alpha of that step is unknown, so nothing is held (the next
    step is a moving condition's, as it is anyway while alpha moves: the same bits)."""
    p = {} if theory == "classical" else LOCAL
    c = core(runtime, p)
    c.initialize()
    t = _steps(c, 30, 0.0)
    s6 = c.get_state()
    assert s6["version"] == 6 and len(s6["held"]) == 4
    assert s6["held"][3] == (0.0 if theory == "classical" else c.inp[c.input_index["alpha"]])
    s5 = {**json.loads(json.dumps(s6)), "version": 5, "held": s6["held"][:3]}
    runs = []
    for s in (s6, s5):
        d = core(runtime, p)
        d.initialize()
        d.set_state(s)
        if s is s5:
            assert d.held == (None if theory == "local" else (*s5["held"], 0.0))
        if theory == "classical":  # a held condition: the T grid's path continues
            for k in range(20):
                assert d.step(t + k * 1e-3, 1e-3) != Status.ERROR
        else:
            _steps(d, 20, t)
        runs.append((d.x.copy(), list(d.outputs())))
    assert np.array_equal(runs[0][0], runs[1][0]) and runs[0][1] == runs[1][1]
    for bad, fragment in (
        ({**s5, "held": s6["held"]}, "is not (mach, q_inf, a_inf)"),
        ({**s6, "held": s6["held"][:3]}, "is not (mach, q_inf, a_inf, alpha)"),
        ({**s6, "held": [*s6["held"][:3], 10.0]}, "held 'alpha'"),
        ({**s6, "version": 4}, "of this version (6, or 5)"),
    ):
        with pytest.raises(ValueError, match=re.escape(fragment)):
            c.set_state(bad)
