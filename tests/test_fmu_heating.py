"""The FMU's heating modes (hsvcs.fmu.heating through hsvcs.fmu.slave.SlaveCore and the built
FMU) against independent references:

- prescribed: the wall temperatures T_0 + delta_T tau(eta) of the profile in closed form;
- aerodynamic: the field against the CLI's integration of the same trajectory
  (hsvcs.analysis.heating_history.heating_history: other time steps, conditions at the row
  midpoints),
  the structural step against one scipy expm of ReducedModel.state_space with the
  field's KT, buckling against the prescribed profile's buckling temperature;
- the FMU state (field included) continues bit for bit; bad inputs keep the state.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import scipy.linalg

import hsvcs.model.system as system
from hsvcs.analysis.heating_history import heating_history
from hsvcs.analysis.manoeuvre import SIGNALS, ascent, thesis_fig15
from hsvcs.fmu.slave import MessageLog, SlaveCore, Status
from hsvcs.fmu.variables import THERMAL_OUTPUT_NAMES
from hsvcs.model.coupling import ThermalCoupling
from hsvcs.model.system import load_model
from tolerance import rounding

T0 = 293.15  # K, default initial_wall_temperature of the [thermal] section (docs/model.md §13)


def core_for(log: MessageLog, **params) -> SlaveCore:
    core = SlaveCore(log, n_exposed=15)
    for k, v in params.items():
        core.set_param(k, v)
    return core


def run(core: SlaveCore, man, t: np.ndarray, h: float, every: int = 1) -> dict[str, np.ndarray]:
    """Step ``core`` along the manoeuvre's inputs at t = k h (held over each step); the
    wall temperatures and tip displacement at every ``every``-th step end."""
    s = man.inputs(t)
    out: dict[str, list[float]] = {k: [] for k in (*THERMAL_OUTPUT_NAMES, "tip", "time")}
    for i in range(t.size):
        for k in SIGNALS:
            core.set_input(k, float(s[k][i]))
        assert core.step(float(t[i]), h) != Status.ERROR
        if (i + 1) % every == 0:
            for k, v in zip(THERMAL_OUTPUT_NAMES, core.thermal_outputs(), strict=True):
                out[k].append(v)
            out["tip"].append(core.outputs()[0])
            out["time"].append(core.time)
    return {k: np.array(v) for k, v in out.items()}


# -- prescribed ----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("profile", "tau_max", "tau_mean", "tau_le"),
    [("edge", 1.35, 1.35 / 3.0, 1.35), ("uniform", 1.35, 1.35, 1.35)],
)
@pytest.mark.parametrize("delta_T", [0.0, 120.0, -40.0])
def test_prescribed_wall_temperatures_are_the_profile(profile, tau_max, tau_mean, tau_le, delta_T):
    """tau = 1.35 (2 eta - 1)^2: max 1.35 at both edges, mean 1.35/3, min 0 at mid-chord
    (a cooling delta_T < 0 leaves mid-chord the warmest); uniform: 1.35 everywhere."""
    log = MessageLog()
    core = core_for(log, temperature_profile=profile)
    assert core.initialize() == Status.OK
    core.set_input("delta_T", delta_T)
    got = core.thermal_outputs()
    tau_min = 0.0 if profile == "edge" else 1.35
    top = tau_max if delta_T >= 0 else tau_min
    want = (T0 + delta_T * top, T0 + delta_T * tau_mean, T0 + delta_T * tau_le, delta_T)
    # the mean: a sum of 400 x 8 positive Gauss terms (n eps of tau_mean, hsvcs.fmu.heating);
    # then T0 + tau delta_T rounds twice
    tol = rounding(400 * 8) * tau_mean * abs(delta_T) + rounding(4) * (T0 + 1.35 * abs(delta_T))
    assert np.allclose(got, want, rtol=0, atol=tol), (got, want)
    assert core.step(0.0, 1e-3) == Status.OK


# -- aerodynamic: the field ------------------------------------------------------------------


def test_field_matches_the_cli_history_along_the_ascent():
    """The FMU's field (1 ms steps, updates every 10 ms at the inputs of the step that
    completes it) against hsvcs.analysis.heating_history.heating_history (one ROS2 step per
    50 ms row at the interpolated mid-row condition): two discretizations of the same problem
    agree
    to 0.5% of the temperature rise (the issue's tolerance) on all four outputs."""
    man = ascent()
    h, T = 1e-3, 10.0
    t = h * np.arange(round(T / h))
    log = MessageLog()
    core = core_for(log, heating="aerodynamic")
    assert core.initialize() == Status.OK
    fmu = run(core, man, t, h, every=50)
    rows = np.linspace(0.0, T, 201)
    s = man.inputs(rows)
    alt = man._ramp(rows, man.altitude_start, man.altitude_end)
    coupling = ThermalCoupling.of(load_model("square"))
    hist = heating_history(coupling, rows, s["mach"], alt, s["alpha"], flutter=False)
    keys = ("t_wall_max_k", "t_wall_mean_k", "t_leading_edge_k", "t_ref_equivalent_k")
    # the FMU's time is a sum of t.size steps: rounding(t.size) of T
    assert np.allclose(fmu["time"], rows[1:], rtol=0, atol=rounding(t.size) * T)
    rise = hist.outputs["t_wall_max_k"][-1] - T0
    assert rise > 200.0  # the ascent heats the leading edge by hundreds of kelvin
    for name, key in zip(THERMAL_OUTPUT_NAMES, keys, strict=True):
        err = np.abs(fmu[name] - hist.outputs[key][1:]).max()
        assert err < 5e-3 * rise, (name, err, rise)
    # the leading edge is the hottest point, and the field rises at every row
    assert np.array_equal(fmu["T_wall_max"], fmu["T_leading_edge"])
    assert np.all(np.diff(fmu["T_wall_mean"]) > 0)


def test_structure_steps_with_the_field_stiffness():
    """A step in the aerodynamic mode is the exact held-input step of
    ReducedModel.state_space with KT of the field of the last update (t_ref = 1 K on
    ThermalCoupling.model_at): one scipy expm of the unbalanced augmented system."""
    log = MessageLog()
    core = core_for(log, heating="aerodynamic", thermal_step=0.005)
    assert core.initialize() == Status.OK
    heat = core.loaded.heat
    coupling = heat.coupling
    man = dataclasses.replace(thesis_fig15(), t_ref_end=0.0)  # delta_T = 0: no warning
    h = 1e-3
    t = h * np.arange(200)
    s = man.inputs(t)
    n = core.loaded.n
    x = np.zeros(2 * n)
    for i in range(t.size):
        row = {k: float(s[k][i]) for k in SIGNALS}
        field = heat.field.copy()  # the field the structure sees over this step
        for k, v in row.items():
            core.set_input(k, v)
        assert core.step(float(t[i]), h) == Status.OK
        A, B, _, _ = coupling.model_at(field).state_space(
            row["mach"], row["q_inf"], row["a_inf"], 1.0
        )
        u = np.array([row[k] for k in system.INPUT_NAMES])
        M = np.zeros((2 * n + u.size,) * 2)
        M[: 2 * n, : 2 * n], M[: 2 * n, 2 * n :] = A * h, B * h
        x = (scipy.linalg.expm(M) @ np.concatenate([x, u]))[: 2 * n]
        assert np.allclose(core.x, x, rtol=0, atol=1e-9 * max(np.abs(x).max(), 1e-12)), i
    assert heat.field.max() > T0 + 10.0  # the field was updated 40 times


def test_field_buckling_matches_the_profile_buckling_temperature():
    """A computed field equal to the prescribed profile at T_ref buckles the plate from
    the prescribed buckling temperature on (ReducedModel.buckling_t_ref, an eigenvalue
    problem of K and KT1), up to the field's cell resolution; stability_margin too."""
    log = MessageLog()
    core = core_for(log, heating="aerodynamic")
    assert core.initialize() == Status.OK
    heat, model = core.loaded.heat, core.loaded.model
    tb = model.buckling_t_ref
    tau = model.config.heating.tau_of_eta(heat.coupling.thermal.centres_eta)
    for factor, buckled in ((0.999, False), (1.001, True)):
        heat.commit(T0 + factor * tb * tau, 0.0)
        assert core.buckled() is buckled
        eq = core.thermal_outputs()[3]
        assert eq == pytest.approx(factor * tb, rel=1e-4)
    # the margin of the field = profile at 100 K is the prescribed mode's at 100 K
    heat.commit(T0 + 100.0 * tau, 0.0)
    other = core_for(MessageLog())
    assert other.initialize() == Status.OK
    other.set_input("delta_T", 100.0)
    assert core.stability_margin() == pytest.approx(other.stability_margin(), rel=1e-4)


def test_delta_T_is_ignored_with_a_warning():
    man = thesis_fig15()
    h = 1e-3
    t = h * np.arange(100)
    a, b = MessageLog(), MessageLog()
    ca, cb = core_for(a, heating="aerodynamic"), core_for(b, heating="aerodynamic")
    assert ca.initialize() == Status.OK and cb.initialize() == Status.OK
    ra = run(ca, man, t, h)
    cold = dataclasses.replace(man, t_ref_end=0.0)
    rb = run(cb, cold, t, h)
    assert np.array_equal(ra["tip"], rb["tip"]) and np.array_equal(
        ra["T_wall_max"], rb["T_wall_max"]
    )
    warnings = [m for s, m in a.take() if s == Status.WARNING]
    assert len(warnings) == 1 and "input 'delta_T'" in warnings[0] and "ignored" in warnings[0]
    assert not [m for s, m in b.take() if s == Status.WARNING]


# -- aerodynamic: errors and state -----------------------------------------------------------


def test_detached_shock_rejects_the_step_and_keeps_the_state():
    log = MessageLog()
    core = core_for(log, heating="aerodynamic")
    assert core.initialize() == Status.OK
    for i in range(20):
        assert core.step(i * 1e-3, 1e-3) == Status.OK
    before = core.get_state()
    core.set_input("mach", 2.0)
    core.set_input("alpha", 0.5)  # 0.5 rad + the wedge's 1.9 deg > 23 deg at Mach 2
    assert core.step(core.time, 1e-3) == Status.ERROR
    (status, msg), *_ = log.take()
    assert status == Status.ERROR
    assert "'mach' = 2.0" in msg and "'alpha' = 0.5" in msg and "detaches" in msg
    after = core.get_state()
    for k in ("time", "x", "heating", "held"):
        assert after[k] == before[k], k
    core.set_input("alpha", 0.0)  # an attached condition steps again
    assert core.step(core.time, 1e-3) == Status.OK


@pytest.mark.parametrize(
    ("params", "fragment"),
    [
        ({"heating": "computed"}, "parameter 'heating' = 'computed' is not allowed"),
        ({"thermal_step": 0.0}, "parameter 'thermal_step' = 0.0 is outside the allowed range"),
        ({"thermal_step": 5.0}, "parameter 'thermal_step' = 5.0 is outside the allowed range"),
    ],
)
def test_bad_heating_parameters(params, fragment):
    log = MessageLog()
    core = core_for(log, **params)
    assert core.initialize() == Status.ERROR
    assert fragment in log.take()[0][1]


def test_state_with_the_field_continues_bit_for_bit():
    man = ascent()
    h = 1e-3
    t = h * np.arange(120)
    log = MessageLog()
    a = core_for(log, heating="aerodynamic", thermal_step=0.007)
    assert a.initialize() == Status.OK
    run(a, man, t[:55], h)  # mid-interval: 55 ms = 7 updates + 6 ms elapsed
    saved = a.get_state()
    assert saved["heating"]["elapsed"] == pytest.approx(6e-3)
    ra = run(a, man, t[55:], h)
    b = SlaveCore(log, n_exposed=15)
    b.set_state(saved)
    rb = run(b, man, t[55:], h)
    for k in ra:
        assert np.array_equal(ra[k], rb[k]), k
    # and in the same instance after a rollback
    a.set_state(saved)
    rc = run(a, man, t[55:], h)
    assert np.array_equal(ra["T_wall_mean"], rc["T_wall_mean"])
