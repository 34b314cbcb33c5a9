"""Local piston theory on the shock-expansion flow (issue 19, docs/model.md "Local piston
theory"): limits, quasi-steady consistency, the affine form and stability."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg

from hsvcs.analysis.boundary import flutter_point
from hsvcs.model import edgeflow
from hsvcs.model.aero import (
    PistonTheoryWarning,
    check_validity,
    local_flow,
    summed_piston_warnings,
    warn_validity,
)
from hsvcs.model.config import ConfigError, load_config
from hsvcs.model.limits import InputError
from hsvcs.model.system import load_model
from tolerance import rounding

A_INF = 301.7  # m/s, 85,000 ft
Q_INF = 2.0e4  # Pa


def _local(name: str = "square", **kw):
    return load_model(name, theory="local", n_modes=6, **kw)


def test_theory_is_validated():
    with pytest.raises(ConfigError, match="aerodynamics.theory = 'newtonian'"):
        load_config("square").with_overrides(theory="newtonian")


def test_classical_does_not_depend_on_the_incidence():
    m = load_model("square", n_modes=6)
    a = m.state_space(20.0, Q_INF, A_INF, 30.0)
    b = m.at_incidence(0.15).state_space(20.0, Q_INF, A_INF, 30.0)
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))


def test_flat_plate_at_zero_incidence_is_classical_first_order():
    """tau_w = 0, alpha = 0: every face sees the free stream, rho a = 2 q / (M^2 a), so the
    perturbation is classical first order; the steady lift slope is the exact one of the
    shock-expansion flow, Ackeret's 4 q / beta instead of piston theory's 4 q / M."""
    mach = 8.0
    loc = _local(thickness_ratio=0.0)
    cla = load_model("square", n_modes=6, thickness_ratio=0.0, piston_order=1)
    xs = loc.state_space(mach, Q_INF, A_INF, 0.0)
    ys = cla.state_space(mach, Q_INF, A_INF, 0.0)
    for x, y in ((xs[0], ys[0]), (xs[2], ys[2])):
        np.testing.assert_allclose(x, y, rtol=0, atol=rounding(16) * np.abs(y).max())
    for x, y in ((xs[1], ys[1]), (xs[3], ys[3])):
        np.testing.assert_allclose(x[:, 1:], y[:, 1:], rtol=0, atol=rounding(16) * np.abs(y).max())
        ackeret = mach / math.sqrt(mach**2 - 1.0)
        # the secant at alpha = 1e-4: the odd pressure difference's cubic term, O(alpha^2)
        np.testing.assert_allclose(
            x[:, 0], ackeret * y[:, 0], rtol=1e-6, atol=1e-9 * np.abs(y).max()
        )


def test_small_m_tau_tends_to_classical_second_order():
    """As M tau -> 0 local theory's KA tends to classical second order (error O((M tau)^2)
    + O(M tau / M^2)), while it differs from first order by O(M tau)."""
    mach = 20.0
    e1, e2 = [], []
    taus = [0.004, 0.002, 0.001]
    for tau in taus:
        loc = _local(thickness_ratio=tau).aero(mach, Q_INF, A_INF)
        c1 = load_model("square", n_modes=6, thickness_ratio=tau, piston_order=1)
        c2 = load_model("square", n_modes=6, thickness_ratio=tau, piston_order=2)
        k1, k2 = c1.aero(mach, Q_INF, A_INF).KA, c2.aero(mach, Q_INF, A_INF).KA
        scale = np.abs(k1).max()
        e1.append(np.abs(loc.KA - k1).max() / scale)
        e2.append(np.abs(loc.KA - k2).max() / scale)
    # first order: the difference halves with tau; second order: much smaller, and
    # shrinking at least as fast as tau (its O(M tau / M^2) floor is (1 - beta/M) M tau)
    assert e1[0] / e1[1] == pytest.approx(2.0, rel=0.05)
    assert e1[1] / e1[2] == pytest.approx(2.0, rel=0.05)
    m_tau = mach * np.array(taus)
    floor = (mach / math.sqrt(mach**2 - 1.0) - 1.0) * m_tau * (1.4 + 1.0) / 2.0
    assert all(b < 0.1 * a for a, b in zip(e1, e2, strict=True))
    assert all(b <= 2.0 * (f + mt**2) for b, f, mt in zip(e2, floor, m_tau, strict=True))


@pytest.mark.parametrize("mach", [3.0, 6.0, 10.0, 20.0, 30.0])
@pytest.mark.parametrize("alpha", [0.0, 0.1, 0.2])
def test_quasi_steady_pitch_stiffness_against_shock_expansion(mach, alpha):
    """A rigid pitch d alpha is a slope w_y = -d alpha on every face: local theory's
    pressure change S d alpha against the finite difference of the exact shock-expansion
    pressure difference. Close (the piston relation is the simple-wave tangent of the
    shock/expansion) but not equal: documented in docs/model.md."""
    tau = 0.0336
    h = 1e-5
    if edgeflow.detachment(mach, alpha + h, tau) is not None:
        pytest.skip("detached")
    try:
        local_flow(mach, Q_INF, A_INF, alpha + h, tau)
    except InputError as exc:  # the upper rear face expands to vacuum (Mach 30, 0.2 rad)
        assert "vacuum" in str(exc)
        return
    lf = local_flow(mach, Q_INF, A_INF, alpha, tau)
    up = local_flow(mach, Q_INF, A_INF, alpha + h, tau).pressure
    dn = local_flow(mach, Q_INF, A_INF, alpha - h, tau).pressure
    for half in (0, 1):
        exact = (up[half] - dn[half]) / (2 * h)
        rel = lf.stiffness[half] / exact - 1.0
        assert exact > 0.0
        assert abs(rel) < 0.3  # measured: up to 25 % (front face, Mach 25-30, alpha 0.1-0.15)
        assert abs(rel) > 1e-4  # not the same thing


def test_affine_form_equals_the_state_space():
    m = _local()
    ss = m.affine
    for alpha in (0.0, 0.05, 0.2):
        A, B, C, D = m.at_incidence(alpha).state_space(12.0, Q_INF, A_INF, 40.0)
        s = ss.scalars(12.0, Q_INF, A_INF, alpha)
        AB = ss.AB0 + 40.0 * ss.ABT + np.tensordot(s, ss.ABj, 1)
        CD = ss.CD0 + np.tensordot(s, ss.CDj, 1)
        np.testing.assert_allclose(
            AB, np.hstack([A, B]), rtol=0, atol=rounding(16) * np.abs(AB).max()
        )
        np.testing.assert_allclose(
            CD, np.hstack([C, D]), rtol=0, atol=rounding(16) * np.abs(CD).max()
        )


def test_steady_loads_are_the_shock_expansion_pressures():
    """At incidence alpha, lift = D[lift, alpha] alpha = the pressure difference of the
    shock-expansion flow on each half times the half's area (independent path)."""
    m = _local()
    alpha = 0.12
    _, _, _, D = m.at_incidence(alpha).state_space(10.0, Q_INF, A_INF, 0.0)
    lf = local_flow(10.0, Q_INF, A_INF, alpha, m.config.airfoil.thickness_ratio)
    rule = m.surface.rule
    front = rule.eta < 0.5
    lift = lf.pressure[0] * rule.weight[front].sum() + lf.pressure[1] * rule.weight[~front].sum()
    assert D[-2, 0] * alpha == pytest.approx(lift, rel=rounding(64))


def _growth(A: np.ndarray, t_end: float) -> float:
    """|x(t_end)| / |x(t_end / 2)| of x' = A x from a fixed initial state (time domain: the
    exponential, not the eigenvalues; the first half lets the transient of the well-damped
    roots die out)."""
    steps = 400
    E = scipy.linalg.expm(A * (t_end / steps))
    x = np.ones(A.shape[0])
    half = 0.0
    for k in range(steps):
        x = E @ x
        if k == steps // 2 - 1:
            half = float(np.linalg.norm(x))
    return float(np.linalg.norm(x)) / half


def test_p_method_against_time_domain_at_the_lpt_flutter_point():
    m = _local()
    p = flutter_point(m, 0.0)
    assert p.kind == "flutter" and p.mach is not None
    from hsvcs.analysis.boundary import PlateFlutterSystem

    sysm = PlateFlutterSystem(m, 0.0)
    period = 1.0 / p.frequency_hz
    below = sysm.state_matrices(np.array([0.97 * p.mach]))[0]
    above = sysm.state_matrices(np.array([1.03 * p.mach]))[0]
    # over 200 periods a decaying (growing) root shrinks (grows) the response
    assert _growth(above, 400 * period) > 1.0
    assert _growth(below, 400 * period) < 1.0


@pytest.mark.parametrize(
    "overrides", [{}, {"taper": 0.5, "sweep": 0.3, "plate_thickness": 0.05}], ids=["square", "user"]
)
def test_no_single_mode_roots_with_local_theory(overrides):
    """rho_e a_e > 0 on every face: no mode loses its own aerodynamic damping."""
    m = load_model("square", theory="local", **overrides)
    p = flutter_point(m, 0.0, skip_single_mode=False)
    assert p.instability != "single_mode"
    assert p.outside_theory == ()
    lf = local_flow(60.0, Q_INF, A_INF, 0.0, m.config.airfoil.thickness_ratio)
    assert min(lf.damping) > 0.0


def test_local_validity_is_local_piston_theorys_own():
    """No M tau warning with local theory; near-sonic faces, large local perturbation Mach
    and a detached shock (an error, edgeflow.detachment's message) are reported."""
    tau = 0.0336
    assert check_validity(60.0, tau, 0.0, "local") == []  # classical: M tau = 2 > 1
    assert check_validity(60.0, tau, 0.0, "classical") != []
    low = check_validity(2.1, tau, 0.0, "local")  # the rear faces expand to M_e ~ 2.2
    edge = edgeflow.face_states(2.1, 1.0, 1.0, 0.0, tau)
    assert (min(f.mach for f in edge) < 2.0) == bool(low)
    lf = edgeflow.face_states(1.3, 1.0, 1.0, 0.0, tau)
    assert (
        min(f.mach for f in lf) < 2.0 and "near-sonic" in check_validity(1.3, tau, 0.0, "local")[0]
    )
    big = check_validity(10.0, tau, 0.0, "local", slope=0.2)  # M_e |w_y| ~ 2
    assert len(big) == 1 and "perturbation Mach" in big[0]
    why = edgeflow.detachment(3.0, 0.65, tau)
    assert why is not None
    with pytest.raises(edgeflow.DetachedShockError) as exc:
        check_validity(3.0, tau, 0.65, "local")
    assert str(exc.value) == why


def test_local_warnings_are_summed_once():
    with pytest.warns(PistonTheoryWarning) as rec:
        with summed_piston_warnings(3):
            warn_validity(1.3, 0.0336, 0.0, "local")
            warn_validity(60.0, 0.0336, 0.0, "local")
            warn_validity(1.4, 0.0336, 0.0, "local")
    assert len(rec) == 1
    assert rec[0].message.outside == 2 and rec[0].message.total == 3


def test_pythonfmu_local_theory_steady_lift_and_detached_shock():
    """aero_theory = 'local' in the pythonfmu FMU: at rest the lift output is the exact
    shock-expansion lift at the input alpha (independent path: the face pressures times
    the areas of the halves); a detached shock is fmi2Error with edgeflow.detachment's
    message, the state kept."""
    from hsvcs.fmu.slave import MessageLog, SlaveCore, Status

    log = MessageLog()
    core = SlaveCore(log)
    assert core.set_param("aero_theory", "local") == Status.OK
    mach, alpha = 10.0, 0.1
    core.set_input("mach", mach)
    core.set_input("alpha", alpha)
    assert core.initialize() == Status.OK, log.take()
    L = core.loaded
    assert L is not None and L.model.theory == "local"
    q = core.inp[core.input_index["q_inf"]]
    a = core.inp[core.input_index["a_inf"]]
    lf = local_flow(mach, q, a, alpha, L.model.config.airfoil.thickness_ratio)
    rule = L.model.surface.rule
    front = rule.eta < 0.5
    lift = lf.pressure[0] * rule.weight[front].sum() + lf.pressure[1] * rule.weight[~front].sum()
    y = core.outputs()
    assert y[core.out_names.index("lift")] == pytest.approx(lift, rel=rounding(64))
    assert core.step(0.0, 1e-3) == Status.OK
    x = core.x.copy()
    core.set_input("alpha", 0.9)
    why = edgeflow.detachment(mach, 0.9, L.model.config.airfoil.thickness_ratio)
    assert why is not None
    assert core.step(1e-3, 1e-3) == Status.ERROR
    assert why in log.take()[-1][1]
    assert np.array_equal(core.x, x)
    bad = SlaveCore(log)
    assert bad.set_param("aero_theory", "newtonian") == Status.OK
    assert bad.initialize() == Status.ERROR
    assert "'aero_theory' = 'newtonian' is not allowed" in log.take()[-1][1]
