"""Piston theory against closed forms (docs/model.md §6)."""

from __future__ import annotations

import numpy as np
import pytest

from hsvcs.model.aero import (
    PistonOperators,
    PistonTheoryWarning,
    check_validity,
    order_coefficients,
    validity_issues,
    warn_validity,
)
from hsvcs.model.basis import Field
from hsvcs.model.config import SurfaceConfig
from hsvcs.model.surface import build_surface
from hsvcs.model.system import INPUT_NAMES, reduce
from tolerance import rounding

GAMMA, TAU = 1.4, 0.0336
MACH, A_INF, Q_INF = 10.0, 301.7, 1.2e5
ALPHA = INPUT_NAMES.index("alpha")


def _model(order: int, **over):
    cfg = SurfaceConfig().with_overrides(theory="classical", piston_order=order, **over)
    return reduce(build_surface(cfg), 6)


def _loads_per_alpha(model):
    """(lift, pivot moment) per unit steady rigid pitch, plate held undeformed."""
    _, _, _, D = model.state_space(MACH, Q_INF, A_INF, 0.0)
    return D[-2, ALPHA], D[-1, ALPHA]


@pytest.mark.parametrize("order", [1, 2, 3])
@pytest.mark.parametrize("taper", [1.0, 0.6])
def test_rigid_lift_coefficient(order, taper):
    m = _model(order, taper=taper)
    lift, _ = _loads_per_alpha(m)
    cl = lift / (Q_INF * m.surface.area_m2)
    expected = 4 / MACH * (1 + (GAMMA + 1) * MACH**2 * TAU**2 / 4 if order == 3 else 1)
    # a Gauss sum of n same-sign terms (relative error <= n eps) and a few operations
    assert cl == pytest.approx(expected, rel=rounding(m.surface.rule.weight.size + 16))


@pytest.mark.parametrize(
    "order, shift",
    [
        (1, 0.0),
        (2, (GAMMA + 1) * MACH * TAU / 8),
        (3, (GAMMA + 1) * MACH * TAU / 8 / (1 + (GAMMA + 1) * MACH**2 * TAU**2 / 4)),
    ],
)
def test_centre_of_pressure_ahead_of_midchord(order, shift):
    # Untapered plate, pivot at mid-chord: M_p / L = distance of the centre of
    # pressure ahead of mid-chord = (gamma + 1) M tau c / 8 with second order.
    m = _model(order)
    lift, moment = _loads_per_alpha(m)
    # the moment is a Gauss sum of n terms of either sign with arms |y - y_p| <= c / 2 = 1.575 m:
    # abs error <= n eps sum |terms| <= n eps |lift| c / 2 (1.4e-13 m for the 396 points)
    tol = rounding(m.surface.rule.weight.size + 16)
    assert moment / lift == pytest.approx(shift * 3.15, rel=tol, abs=tol * 3.15 / 2)


def test_aero_damping_symmetric_positive_definite():
    for order in (1, 2, 3):
        s = build_surface(SurfaceConfig().with_overrides(piston_order=order))
        f = s.ritz.aero.at(MACH, Q_INF, A_INF, order, GAMMA)
        ca, ka = f.CA, f.KA
        assert ca.shape == ka.shape == (s.ritz.n, s.ritz.n)
        # CA_kl and CA_lk: one Gauss sum in two orders of the products; with a positive
        # weight, sum |phi_k phi_l w| <= sqrt(CA_kk CA_ll) <= max |CA|: n eps max |CA|
        n_pts = s.rule.weight.size
        assert np.abs(ca - ca.T).max() <= rounding(n_pts) * np.abs(ca).max()
        assert np.linalg.eigvalsh(ca).min() > 0
        assert np.abs(ka - ka.T).max() > 1e-3 * np.abs(ka).max()  # KA not symmetric


def _chord_integral(n: int, c: float, yp: float, k: np.ndarray) -> float:
    """Closed form of integral_0^c f(eta) (y - y_p)^n dy, f = k0 + k1 M s + k2 M^2 s^2."""
    total = 0.0
    for y0, y1, s in ((0.0, c / 2, TAU), (c / 2, c, -TAU)):
        f = k[0] + k[1] * MACH * s + k[2] * MACH**2 * s**2
        total += f * ((y1 - yp) ** (n + 1) - (y0 - yp) ** (n + 1)) / (n + 1)
    return total


@pytest.mark.parametrize("order", [1, 2, 3])
def test_rigid_plunge_and_pitch_generalized_forces(order):
    # Shapes phi = [1, -(y - y_p)] (plunge up, pitch nose up) on an untapered plate
    s = build_surface(SurfaceConfig().with_overrides(pivot=1.2))
    rule, yp, span, c = s.rule, 1.2, 3.15, 3.15
    arm = rule.y - yp
    z, o = np.zeros_like(arm), np.ones_like(arm)
    shapes = Field(
        v=np.vstack([o, -arm]),
        x=np.vstack([z, z]),
        y=np.vstack([z, -o]),
        xx=np.vstack([z, z]),
        xy=np.vstack([z, z]),
        yy=np.vstack([z, z]),
    )
    ops = PistonOperators.integrate(shapes, rule, TAU, yp)
    f = ops.at(MACH, Q_INF, A_INF, order, GAMMA)
    k = np.array(order_coefficients(order, GAMMA))
    I = [span * _chord_integral(n, c, yp, k) for n in range(3)]
    coef = 4 * Q_INF / (MACH * MACH * A_INF)
    U = MACH * A_INF
    ca = coef * np.array([[I[0], -I[1]], [-I[1], I[2]]])
    ka = coef * U * np.array([[0.0, -I[0]], [0.0, I[1]]])
    fa = coef * np.array([[I[0], I[1]], [-I[1], -I[2]]])
    # the two shapes are the lift and pivot-moment weights: the load rows are the same
    for C, K, F in ((f.CA, f.KA, f.FA), (f.CL, f.KL, f.FL)):
        np.testing.assert_allclose(C, ca, rtol=1e-12, atol=1e-9 * np.abs(ca).max())
        np.testing.assert_allclose(K, ka, rtol=1e-12, atol=1e-9 * np.abs(ka).max())
        np.testing.assert_allclose(F, fa, rtol=1e-12, atol=1e-9 * np.abs(fa).max())


def test_inertial_forcing_closed_form():
    # Basis function k = 0 is (x/a)^2: QI_0 = rho h integral (x/a)^2 [h_ddot + (y - y_p) alpha_ddot]
    # = rho h a c / 3 h_ddot on the square plate (pivot at mid-chord: no pitch part).
    s = build_surface(SurfaceConfig())
    rho_h, a = 550.0 * 0.07, 3.15
    # Gauss sums of n terms: relative n eps for the positive one; the pitch part's terms
    # change sign with arms <= a / 2, so abs error <= n eps (rho h a^2 / 3)(a / 2)
    tol = rounding(s.rule.weight.size + 16)
    assert s.ritz.inertial[0, 0] == pytest.approx(rho_h * a * a / 3, rel=tol)
    assert abs(s.ritz.inertial[0, 1]) <= tol * rho_h * a**3 / 6
    assert s.ritz.tip[0] == pytest.approx(1.0, rel=rounding(8))  # (x/a)^2 at x = a: 2 ops


def test_validity_checks_report_without_warning_unless_asked():
    import warnings

    assert check_validity(5.0, TAU, 0.05) == [] and validity_issues(5.0, TAU, 0.05) == {}
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # check_validity issues none
        issues = validity_issues(40.0, TAU, -0.03)
        assert set(issues) == {"mach_thickness", "mach_alpha"}
        assert check_validity(40.0, TAU, -0.03) == list(issues.values())
        assert set(validity_issues(1.5, TAU)) == {"mach_low"}
    with pytest.warns(PistonTheoryWarning, match="piston theory is not valid"):
        assert warn_validity(1.5, TAU) == check_validity(1.5, TAU)
