"""hsvcs.analysis.response.StepIntegrator against scipy solve_ivp (rtol 1e-10)."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
from scipy.integrate import solve_ivp

from hsvcs.analysis.response import StepIntegrator, discretize
from tolerance import exponential


def _random_stable_system(n: int = 4, ni: int = 5, seed: int = 1):
    """Random lightly damped second-order system in first-order form, x = [q; q_dot]."""
    rng = np.random.default_rng(seed)
    omega = np.sort(rng.uniform(50.0, 900.0, n))  # rad/s
    Q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    K = Q @ np.diag(omega**2) @ Q.T
    C = Q @ np.diag(2 * 0.02 * omega) @ Q.T + 0.3 * rng.standard_normal((n, n))  # non-symmetric
    C = 0.5 * (C + C.T) + 0.1 * (C - C.T)
    C += np.eye(n) * max(0.0, -np.linalg.eigvalsh(0.5 * (C + C.T)).min() + 1.0)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-K, -C]])
    B = np.vstack([np.zeros((n, ni)), rng.standard_normal((n, ni))])
    assert np.linalg.eigvals(A).real.max() < 0
    return A, B


def _reference(A, B, x0, u0, u1, h):
    """solve_ivp with ZOH (u1 None) or FOH input over one step."""
    if u1 is None:
        f = lambda t, x: A @ x + B @ u0
    else:
        f = lambda t, x: A @ x + B @ (u0 + (u1 - u0) * t / h)
    sol = solve_ivp(f, (0.0, h), x0, method="DOP853", rtol=1e-10, atol=1e-14)
    return sol.y[:, -1]


@pytest.mark.parametrize("h", [1e-5, 1e-4, 1e-3, 1e-2, 0.1])
@pytest.mark.parametrize("hold", ["zoh", "foh"])
def test_single_step_matches_solve_ivp(h, hold):
    A, B = _random_stable_system()
    rng = np.random.default_rng(7)
    x0 = rng.standard_normal(A.shape[0]) * 1e-2
    u0 = rng.standard_normal(B.shape[1])
    u1 = rng.standard_normal(B.shape[1]) if hold == "foh" else None
    integ = StepIntegrator()
    integ.set_system(A, B)
    x = integ.step(x0, u0, h, u1=u1)
    ref = _reference(A, B, x0, u0, u1, h)
    scale = max(np.abs(ref).max(), np.abs(x0).max())
    assert np.abs(x - ref).max() <= 1e-8 * scale


@pytest.mark.parametrize("hold", ["zoh", "foh"])
def test_many_steps_with_changing_inputs(hold):
    """200 steps of 1e-3 s with a sinusoidal input sampled at the step ends."""
    A, B = _random_stable_system(seed=3)
    h, nsteps = 1e-3, 200
    t = np.arange(nsteps + 1) * h
    U = np.stack([np.sin(2 * np.pi * 7 * t + k) for k in range(B.shape[1])], axis=1)
    integ = StepIntegrator()
    integ.set_system(A, B, key="sys")
    x = np.zeros(A.shape[0])
    xr = x.copy()
    for k in range(nsteps):
        u1 = U[k + 1] if hold == "foh" else None
        x = integ.step(x, U[k], h, u1=u1)
        xr = _reference(A, B, xr, U[k], u1, h)
    assert np.abs(x - xr).max() <= 1e-8 * np.abs(xr).max()
    assert integ.n_discretizations == 1  # one expm for the whole run


def test_cache_keyed_on_system_and_step():
    A, B = _random_stable_system()
    integ = StepIntegrator()
    assert integ.set_system(A, B, key=1)
    assert not integ.set_system(A, B, key=1)  # same key: nothing rebuilt
    x = np.zeros(A.shape[0])
    u = np.ones(B.shape[1])
    for _ in range(5):
        integ.step(x, u, 1e-3)
        integ.step(x, u, 2e-3)
    assert integ.n_discretizations == 2
    assert integ.set_system(A * 1.01, B, key=2)  # new system: cache dropped
    integ.step(x, u, 1e-3)
    assert integ.n_discretizations == 3
    # without key: identified by contents
    integ2 = StepIntegrator()
    assert integ2.set_system(A, B)
    assert not integ2.set_system(A.copy(), B.copy())


def test_discretize_rejects_bad_step():
    A, B = _random_stable_system()
    for h in (0.0, -1e-3, float("nan"), float("inf")):
        with pytest.raises(ValueError):
            discretize(A, B, h)


def test_zoh_equals_foh_with_constant_input():
    A, B = _random_stable_system()
    h = 1e-2
    P0, G0, _ = discretize(A, B, h, "zoh")
    P1, F0, F1 = discretize(A, B, h, "foh")
    # two expm of different augmented matrices (the larger one: FOH's, with discretize's
    # unit-norm input columns): each within exponential(X) ||E||_1 of the exact E, whose
    # blocks Phi and Gamma / s are compared (2e-10 absolute here, ||h A||_1 = 1e4)
    ns, ni = B.shape
    s = np.abs(B).sum(axis=0)
    X = np.zeros((ns + 2 * ni, ns + 2 * ni))
    X[:ns, :ns], X[:ns, ns : ns + ni] = A * h, B / s * h
    X[ns : ns + ni, ns + ni :] = np.eye(ni)
    err = 2 * exponential(X) * np.linalg.norm(scipy.linalg.expm(X), 1)
    assert np.abs(P0 - P1).max() <= err
    assert np.all(np.abs(G0 - (F0 + F1)) <= 2 * err * s)  # F0 + F1: twice


# ---------------------------------------------------------------------------
# hsvcs.fmu.stepper.HeldInputStepper on x' = (A0 + p A1) x + B u, p changing between steps
# ---------------------------------------------------------------------------

from hsvcs.fmu.stepper import HeldInputStepper  # noqa: E402
from hsvcs.model.system import AffineStateSpace  # noqa: E402


def _affine_family(n: int = 5, ni: int = 5, seed: int = 11) -> AffineStateSpace:
    """A(p) = A0 + p A1 with thermal-like softening of the stiffness (buckles near p ~ 300),
    as an affine state space without flight-condition scalars."""
    A0, B = _random_stable_system(n, ni, seed)
    K = -A0[n:, :n]
    A1 = np.zeros_like(A0)
    A1[n:, :n] = K / 300.0  # K(p) = K (1 - p / 300)
    ns = 2 * n
    z = np.zeros((0, ns, ns + ni))
    return AffineStateSpace(
        np.hstack([A0, B]),
        np.hstack([A1, np.zeros_like(B)]),
        z,
        np.zeros((1, ns + ni)),
        np.zeros((0, 1, ns + ni)),
        (),
        (),
    )


@pytest.mark.parametrize("h,rate", [(1e-4, 8.3), (1e-3, 8.3), (1e-2, 8.3), (1e-3, 400.0)])
def test_interpolated_stepping_matches_exact_per_step(h, rate):
    """A held condition with p changing every step (interpolated in p) == exact expm at
    every step's p (scipy, response.StepIntegrator), to ~1e-12."""
    ss = _affine_family()
    integ = HeldInputStepper(ss, (), t_checks=(0.0, 250.0))
    ref = StepIntegrator()
    A0, A1, B = ss.AB0[:, :10], ss.ABT[:, :10], ss.AB0[:, 10:]
    ns = A0.shape[0]
    nsteps = 1500
    z = np.zeros(ns + B.shape[1])
    zr = z.copy()
    for k in range(nsteps):
        t = k * h
        p = 100.0 + rate * t
        u = np.sin(2 * np.pi * 3 * t + np.arange(B.shape[1]))
        z[ns:] = zr[ns:] = u
        z[:ns] = integ.step(z, h, p, (), held=True)
        ref.set_system(A0 + p * A1, B)
        zr[:ns] = ref.step(zr[:ns], u, h)
    err = np.abs(z[:ns] - zr[:ns]).max() / np.abs(zr[:ns]).max()
    # not rounding: the stepper's interpolation tolerance (tol = 1e-12 of each row per
    # step) carried over the steps the damped system remembers
    assert err < 1e-10
    if rate < 10 and h <= 1e-3:
        assert integ.n_expm < nsteps / 20  # the point of interpolating


def test_interpolated_stepping_matches_solve_ivp_piecewise_constant():
    """Against solve_ivp (rtol 1e-10) with p and u held over each step."""
    ss = _affine_family(n=3)
    A0, A1, B = ss.AB0[:, :6], ss.ABT[:, :6], ss.AB0[:, 6:]
    h = 2e-3
    integ = HeldInputStepper(ss, ())
    ns = A0.shape[0]
    z = np.zeros(ns + B.shape[1])
    xr = np.zeros(ns)
    for k in range(150):
        p = 20.0 + 30.0 * k * h
        u = np.cos(2 * np.pi * 5 * k * h + np.arange(B.shape[1]))
        z[ns:] = u
        z[:ns] = integ.step(z, h, p, (), held=True)
        xr = _reference(A0 + p * A1, B, xr, u, None, h)
    assert np.abs(z[:ns] - xr).max() <= 1e-8 * np.abs(xr).max()


def test_stepping_is_history_independent():
    """A fresh stepper (e.g. after an FMU state restore) reproduces each step bit for bit,
    interpolated or exact."""
    ss = _affine_family()
    ns = 10
    a = HeldInputStepper(ss, ())
    z = np.zeros(ns + 5)
    z[ns:] = 1.0
    for k in range(300):
        z[:ns] = a.step(z, 1e-3, 50.0 + 0.01 * k, (), held=True)
    b = HeldInputStepper(ss, ())
    for k in range(300, 310):
        for held in (True, False):
            p = 50.0 + 0.01 * k
            xa, xb = a.step(z, 1e-3, p, (), held), b.step(z, 1e-3, p, (), held)
            assert np.array_equal(xa, xb)
        z[:ns] = xa
    # the two ways agree to the interpolation tolerance (tol = 1e-12 of each row's largest
    # entry at the check points; 10x that between them)
    e, i = a.matrix(1e-3, 7.3, (), False), a.matrix(1e-3, 7.3, (), True)
    assert np.abs(e - i).max() <= 1e-11 * np.abs(e).max()
