"""The FMU's held-input stepper and coordinator (hsvcs.fmu.stepper, hsvcs.fmu.slave.SlaveCore),
without pythonfmu, against independent references:

- the affine state space against ReducedModel.state_space (assembled another way);
- the stepped response along a moving flight condition and along a heating ramp
  against the exact held-input solution, one scipy expm of the (unbalanced)
  augmented system per step;
- determinism: a restored state continues bit for bit in a fresh instance;
- mode signs: the modal outputs do not depend on the eigensolver's signs.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import scipy.linalg

import hsvcs.model.system as system
from hsvcs.analysis.manoeuvre import SIGNALS, ascent, thesis_fig15
from hsvcs.fmu.slave import A_85KFT, Q_START, MessageLog, SlaveCore, Status
from hsvcs.model.system import load_model
from tolerance import rounding


def core_for(config: str | None = None) -> tuple[SlaveCore, MessageLog]:
    log = MessageLog()
    core = SlaveCore(log, n_exposed=15)
    if config:
        core.set_param("config", config)  # a shipped configuration's name
    assert core.initialize() == Status.OK, log.messages
    return core, log


def set_inputs(core: SlaveCore, row: dict[str, float]) -> None:
    for k, v in row.items():
        core.set_input(k, float(v))


def signals(man, t: np.ndarray) -> list[dict[str, float]]:
    s = man.inputs(t)
    return [{k: float(s[k][i]) for k in SIGNALS} for i in range(t.size)]


@pytest.mark.parametrize("config", ["square", "taper_075_sweep_5"])
@pytest.mark.parametrize("order", [1, 2, 3])
def test_affine_state_space_is_the_state_space(config, order):
    model = load_model(config, piston_order=order)
    ss = model.affine
    for c in [(12.0, 2.2e5, 299.0, 50.0), (3.3, 1e4, 250.0, 0.0), (30.0, 8e5, 330.0, 160.0)]:
        A, B, C, D = model.state_space(*c)
        s = np.array(ss.scalars(*c[:3]))
        AB = ss.AB0 + c[3] * ss.ABT + np.tensordot(s, ss.ABj, 1)
        CD = ss.CD0 + np.tensordot(s, ss.CDj, 1)
        # two sums of the same k = 2 + len(s) terms (and the scalars' own rounding): k eps
        # of the terms' absolute values each, entry by entry
        k = 2 + len(s)
        ab = (
            np.abs(ss.AB0) + abs(c[3]) * np.abs(ss.ABT) + np.tensordot(np.abs(s), np.abs(ss.ABj), 1)
        )
        cd = np.abs(ss.CD0) + np.tensordot(np.abs(s), np.abs(ss.CDj), 1)
        assert np.all(np.abs(AB - np.hstack([A, B])) <= rounding(4 * k) * ab)
        assert np.all(np.abs(CD - np.hstack([C, D])) <= rounding(4 * k) * cd)


def exact_reference(model, rows: list[dict[str, float]], h: float, names: list[str]) -> np.ndarray:
    """Outputs along ``rows`` with the inputs held over each step: one expm per step of
    the augmented system [[A, B], [0, 0]] h from ReducedModel.state_space."""
    n = model.n
    x = np.zeros(2 * n)
    out = []
    for r in rows:
        A, B, C, D = model.state_space(r["mach"], r["q_inf"], r["a_inf"], r["delta_T"])
        u = np.array([r[k] for k in system.INPUT_NAMES])
        y = dict(zip(system.output_names(n), C @ x + D @ u, strict=False))
        out.append([y[k] for k in names])
        M = np.zeros((2 * n + 5, 2 * n + 5))
        M[: 2 * n, : 2 * n], M[: 2 * n, 2 * n :] = A, B
        sc = np.ones(2 * n + 5)  # input columns scaled (exact)
        col = np.abs(B).sum(axis=0)
        sc[2 * n :] = np.where(col > 0, col, 1.0)
        E = scipy.linalg.expm(M / sc * h)[: 2 * n] * sc
        x = E @ np.concatenate([x, u])
    return np.array(out)


def stepped(
    core: SlaveCore, rows: list[dict[str, float]], h: float, names: list[str]
) -> np.ndarray:
    out, t = [], 0.0
    for r in rows:
        set_inputs(core, r)
        y = dict(zip(core.out_names, core.outputs(), strict=False))
        out.append([y[k] for k in names])
        assert core.step(t, h) in (Status.OK, Status.WARNING)
        t += h
    return np.array(out)


CASES = [  # (scenario, h [s], duration [s])
    ("ascent", 1e-4, 0.4),
    ("ascent", 1e-3, 4.0),
    ("ascent", 1e-2, 20.0),
    ("fig15", 1e-4, 0.4),
    ("fig15", 1e-3, 4.0),
    ("fig15", 1e-2, 20.0),
]


@pytest.mark.parametrize("config", ["square", "taper_075_sweep_5"])
@pytest.mark.parametrize("scenario,h,duration", CASES)
def test_stepper_matches_the_exact_held_input_solution(config, scenario, h, duration):
    """Tip displacement and lift within 1e-6 of their peaks of the exact held-input
    solution: along the ascent (Mach, q_inf, a_inf, delta_T, pitch and plunge change every
    step: exact steps) and along Fig. 15's heating ramp at a held condition (interpolated
    in delta_T). The stepper's own bound is 1e-12 per step; the test allows 1e-6."""
    man = ascent() if scenario == "ascent" else thesis_fig15()
    if scenario == "fig15":  # start hot: the interpolation works near buckling
        man = dataclasses.replace(man, t_ref_start=100.0)
    rows = signals(man, h * np.arange(int(round(duration / h))))
    names = ["tip_displacement", "lift"]
    core, log = core_for(config)
    got = stepped(core, rows, h, names)
    ref = exact_reference(core.loaded.model, rows, h, names)
    peak = np.abs(ref).max(axis=0)
    err = np.abs(got - ref).max(axis=0) / peak
    assert np.all(peak > 0) and np.all(err <= 1e-6), err
    # in fact within the stepper's interpolation tolerance (1e-12 per step) accumulated over
    # the steps; the exact steps' expm rounding is far below it
    assert np.all(err <= 1e-12 * len(rows)), err


def test_restored_state_continues_bit_for_bit():
    """A state restored into a fresh instance continues exactly as the original, along a
    moving condition and then a held one (both ways of evaluating the step matrix)."""
    h = 1e-3
    rows = signals(ascent(), h * np.arange(400))
    held = [{**rows[-1], "delta_T": rows[-1]["delta_T"] + 0.01 * k} for k in range(300)]
    a, _ = core_for()
    names = list(a.out_names)
    stepped(a, rows[:250], h, names)
    saved = a.get_state()
    tail = rows[250:] + held
    ya = stepped(a, tail, h, names)
    b, _ = core_for()
    b.set_state(saved)
    yb = stepped(b, tail, h, names)
    assert np.array_equal(ya, yb)
    assert np.array_equal(a.x, b.x)


def test_modal_outputs_do_not_depend_on_eigensolver_signs(monkeypatch):
    """Flipping the signs of some eigenvectors (another LAPACK may) changes neither the
    modes nor Q[k], q_modal[k]: reduce() normalizes the signs (tip deflection > 0)."""
    h = 1e-3
    rows = signals(thesis_fig15(), h * np.arange(200))
    names = [f"Q[{k}]" for k in range(1, 16)] + [f"q_modal[{k}]" for k in range(1, 16)]
    core, _ = core_for()
    ref = stepped(core, rows, h, names)
    modes = core.loaded.model.modes
    tip = core.loaded.model.surface.ritz.tip @ modes
    assert np.all(tip > 0) or np.all(np.abs(tip[tip <= 0]) < 1e-6 * np.abs(tip).max())
    natural = system.natural_modes

    def flipped(K, M, n=None):
        w, v = natural(K, M, n)
        return w, v * np.where(np.arange(v.shape[1]) % 2 == 0, -1.0, 1.0)

    monkeypatch.setattr(system, "natural_modes", flipped)
    core2, _ = core_for()
    assert np.array_equal(core2.loaded.model.modes, modes)
    assert np.array_equal(stepped(core2, rows, h, names), ref)
    assert np.abs(ref).max() > 0


def test_mode_signs_do_not_depend_on_rounding():
    """Another CPU or LAPACK build returns the modes to within rounding, not bit for bit.
    The square plate's modes with a node at the tip (2, 5, 8, ...) have mirror-image
    points of equal |deflection|, so "the first point of largest |deflection|" must not
    be decided by the last bits: perturbing every mode by a few hundred eps (relative,
    random, 20 seeds) leaves every sign as it was."""
    model = system.load_model("square")
    surface = model.surface
    field, tip = surface.phi.v, surface.ritz.tip
    ref = system.normalize_mode_signs(model.modes, tip, field)
    w = field.T @ ref
    nodal = np.abs(tip @ ref) < system.TIP_SIGN_THRESHOLD * np.abs(w).max(axis=0)
    assert nodal.sum() >= 3  # the case under test is there
    eps = np.finfo(float).eps
    rng = np.random.default_rng(17)
    for _ in range(20):
        noisy = ref * (1.0 + 300 * eps * rng.standard_normal(ref.shape))
        signed = system.normalize_mode_signs(
            noisy * rng.choice([-1.0, 1.0], ref.shape[1]), tip, field
        )
        assert np.array_equal(np.sign(np.sum(signed * ref, axis=0)), np.ones(ref.shape[1]))


# -- the coordinator's messages (FMU-independent; the FMU tests run them through fmpy) -----


def test_invalid_input_is_an_error_and_keeps_the_state():
    core, log = core_for()
    row = signals(thesis_fig15(), np.array([0.0]))[0]
    stepped(core, [row] * 10, 1e-3, ["lift"])
    x, t = core.x.copy(), core.time
    core.set_input("mach", 0.5)
    assert core.step(t, 1e-3) == Status.ERROR
    ((status, msg),) = log.take()
    assert status == Status.ERROR
    assert msg.startswith("input 'mach' = 0.5 is outside the allowed range [1, inf)")
    assert np.array_equal(core.x, x) and core.time == t
    core.set_input("mach", 12.0)
    assert core.step(t, 1e-3) == Status.OK and core.time == t + 1e-3


def test_warnings_once_per_episode():
    core, log = core_for()
    tb = core.loaded.model.buckling_t_ref
    t = 0.0
    for T in (0.0, 1.01 * tb, 1.02 * tb, 0.5 * tb, 1.01 * tb):
        core.set_input("delta_T", T)
        st = core.step(t, 1e-3)
        t += 1e-3
        msgs = log.take()
        if T in (1.01 * tb,):
            assert st == Status.WARNING and len(msgs) == 1 and "buckling" in msgs[0][1]
        else:
            assert st == Status.OK and not msgs
    core.set_input("mach", 1.5)
    assert core.step(t, 1e-3) == Status.WARNING
    assert "below 2" in log.take()[0][1]


def test_parameter_errors_name_the_parameter():
    log = MessageLog()
    core = SlaveCore(log, n_exposed=15)
    core.set_param("n_modes", 400)
    assert core.initialize() == Status.ERROR
    assert "parameter 'n_modes' = 400 is outside the allowed range [0, 196]" in log.take()[0][1]
    assert core.step(0.0, 1e-3) == Status.ERROR
    assert "the model is not initialized" in log.take()[0][1]


def test_start_condition_constants():
    """The FMU's start condition is Mach 12 at 85,000 ft of the standard atmosphere."""
    from hsvcs.model.atmosphere import THESIS_ALTITUDE_M, standard_atmosphere

    p, _, a, _ = standard_atmosphere(THESIS_ALTITUDE_M)
    # 16-digit literals against the ISA formulas (a chain of about 8 libm calls and
    # operations, each within an ulp on any platform): rounding(16)
    assert A_85KFT == pytest.approx(float(a), rel=rounding(16))
    assert Q_START == pytest.approx(0.5 * 1.4 * float(p) * 12.0**2, rel=rounding(16))


def test_fixed_parameters_after_initialization_are_an_error_and_change_nothing():
    core, log = core_for()
    row = signals(thesis_fig15(), np.array([0.0]))[0]
    stepped(core, [row] * 20, 1e-3, ["lift"])
    x = core.x.copy()
    assert core.set_param("taper", 0.9) == Status.ERROR
    ((status, msg),) = log.take()
    assert status == Status.ERROR and "parameter 'taper' is fixed" in msg
    assert core.outputs() and np.array_equal(core.x, x)  # no reload, state kept
    assert core.step(core.time, 1e-3) == Status.OK


def test_a_state_taken_in_initialization_mode_can_be_restored():
    log = MessageLog()
    a = SlaveCore(log, n_exposed=15)
    a.set_param("config", "taper_075")
    saved = a.get_state()  # before fmi2ExitInitializationMode
    assert a.initialize() == Status.OK
    stepped(a, signals(thesis_fig15(), 1e-3 * np.arange(50)), 1e-3, ["lift"])
    b = SlaveCore(log, n_exposed=15)
    b.set_state(saved)
    assert not b.initialized and b.params["config"] == "taper_075"
    assert b.initialize() == Status.OK
    a.set_state(saved)
    assert np.array_equal(a.x, np.zeros_like(a.x)) and a.time == 0.0


def test_an_overflowing_response_is_rejected_and_the_state_kept():
    """Past buckling the linearization diverges: once |x| would pass 1e154 the step is an
    error naming the cause, the state stays at the last finite one (and numpy warns
    nothing: warnings are errors in this suite)."""
    core, log = core_for()
    core.set_input("delta_T", 2.0 * core.loaded.model.buckling_t_ref)
    core.set_input("alpha", 0.01)
    status, k = Status.OK, 0
    while status != Status.ERROR and k < 5000:
        before = core.x.copy()
        status = core.step(core.time, 0.05)
        k += 1
    assert status == Status.ERROR, k
    assert "the modal state is overflowing" in log.take()[-1][1]
    assert np.array_equal(core.x, before) and np.isfinite(before).all()
    assert np.abs(before).max() > 1e100


def test_a_host_time_grid_reuses_the_held_step_matrices():
    """Hosts step by h = t_next - t from a time grid (fmpy: start + (n + 1) dt - t), so a
    nominally constant h varies in its last bits. A held condition steps by the matrices of
    step_key(h) (h to STEP_KEY_BITS bits) and the rest of h to first order, so such a run
    computes no more matrix exponentials than one with a constant h, and its response
    stays within the 1e-12-per-step bound above of the constant-h run."""
    from hsvcs.fmu.stepper import STEP_KEY_BITS, step_key

    h = 1e-3
    man = dataclasses.replace(thesis_fig15(), t_ref_start=100.0)
    rows = signals(man, h * np.arange(1500))
    hs = [(k + 1) * h - k * h for k in range(len(rows))]
    assert len(set(hs)) > 2  # the host's h does vary
    assert len({step_key(v) for v in hs}) <= 2
    assert all(abs(step_key(v) / v - 1) <= 2.0**-STEP_KEY_BITS for v in hs)
    big = np.nextafter(np.inf, 0.0)  # rounds up past the largest double: h itself
    assert step_key(float(big)) == big
    names = ["tip_displacement", "lift"]
    fixed, _ = core_for()
    ref = stepped(fixed, rows, h, names)
    grid, _ = core_for()
    got, t = [], 0.0
    for r, hk in zip(rows, hs, strict=True):
        set_inputs(grid, r)
        y = dict(zip(grid.out_names, grid.outputs(), strict=False))
        got.append([y[k] for k in names])
        assert grid.step(t, hk) in (Status.OK, Status.WARNING)
        t = (len(got)) * h
    err = np.abs(np.array(got) - ref).max(axis=0) / np.abs(ref).max(axis=0)
    assert np.all(err <= 1e-12 * len(rows)), err
    n_fixed, n_grid = fixed.loaded.stepper.n_expm, grid.loaded.stepper.n_expm
    assert 0 < n_grid <= 2 * n_fixed, (n_grid, n_fixed)
