"""Typical section: p-method against the closed-form Routh-Hurwitz boundary.

The references below are derived independently in this file from the
section's parameters (first-order piston theory, hand-derived chord moments),
not taken from the module.
"""

import dataclasses
import math

import numpy as np
import pytest
from numpy.polynomial import Polynomial as P

from hsvcs.analysis.flutter import StateSpaceFamily, find_instability, growth_rate
from hsvcs.analysis.typical_section import (
    TypicalSection,
    characteristic_coefficients,
    closed_form_divergence_mach,
    closed_form_flutter_mach,
    closed_form_instability,
    compare_orders,
    format_orders,
    hurwitz_polynomials,
)
from tolerance import eigenvalue, rounding


@pytest.fixture(scope="module")
def sec():
    return TypicalSection.representative()


def hand_quartic(s: TypicalSection):
    """a0..a4 as polynomials in M, first-order piston theory, by hand:
    F0 = 2b, F1 = -2 a_h b^2, F2 = 2/3 b^3 (1 + 3 a_h^2); C_A = 2 rho a [[F0, F1],
    [F1, F2]]; K_A = 2 rho a^2 M [[0, F0], [0, F1]]."""
    b, ah = s.b, s.a_h
    F0, F1, F2 = 2 * b, -2 * ah * b**2, 2 / 3 * b**3 * (1 + 3 * ah**2)
    m = s.m
    S = m * s.x_alpha * b
    I = m * s.r_alpha**2 * b**2
    c0 = 2 * s.rho_inf * s.a_inf
    beta = 2 * s.rho_inf * s.a_inf**2
    a4 = P([m * I - S**2])
    a3 = P([c0 * (m * F2 + I * F0 - 2 * S * F1)])
    a2 = P([m * s.k_alpha + I * s.k_h + c0**2 * (F0 * F2 - F1**2), beta * (m * F1 - S * F0)])
    a1 = P([c0 * (F0 * s.k_alpha + F2 * s.k_h)])
    a0 = P([s.k_h * s.k_alpha, s.k_h * beta * F1])
    return a0, a1, a2, a3, a4


def test_protocol(sec):
    assert isinstance(sec, StateSpaceFamily)
    A = sec.state_matrices(np.array([2.0, 5.0, 9.0]))
    assert A.shape == (3, 4, 4)
    # no-flow matrix: uncoupled-frequency check for x_alpha = 0
    s0 = dataclasses.replace(sec, x_alpha=0.0)
    A0 = s0.no_flow_matrix()
    w = np.sort(np.abs(np.linalg.eigvals(A0).imag))[::2]
    # geev's rounding (Bauer-Fike: 1.7e-9 rad/s here; observed 3e-14)
    np.testing.assert_allclose(
        w, sorted([s0.omega_h, s0.omega_alpha]), rtol=rounding(4), atol=eigenvalue(A0)
    )


def test_characteristic_polynomial_matches_hand_derivation(sec):
    hand = hand_quartic(sec)
    code = characteristic_coefficients(sec)
    for h, c in zip(hand, code, strict=True):
        # two ways of summing a few products of the section's parameters: rounding(32)
        # (observed: 2 eps)
        np.testing.assert_allclose(
            np.pad(c.coef, (0, 3 - c.coef.size)),
            np.pad(h.coef, (0, 3 - h.coef.size)),
            rtol=rounding(32),
            atol=0,
        )
    # and with the eigenvalues of the state matrix at some Mach
    M = 7.3
    A = sec.state_matrices([M])[0]
    lam = np.linalg.eigvals(A)
    coef = np.array([hand[k](M) for k in range(5)])
    # the coefficients of prod (s - lam_i) carry the roots' relative errors, at most
    # eigenvalue(A) / min |lam| each, four times (observed: 14 eps)
    tol = 4 * eigenvalue(A) / np.abs(lam).min() + rounding(16)
    np.testing.assert_allclose(np.poly(lam) * coef[4], coef[::-1], rtol=tol)


def test_hurwitz_determinant_is_linear_in_mach(sec):
    """The claim 'quadratic in M' for first order: the M^2 term vanishes
    identically (a1, a3 are Mach-independent), D3 is linear."""
    a0, a1, a2, a3, a4 = hand_quartic(sec)
    D3 = a1 * a2 * a3 - a0 * a3**2 - a1**2 * a4
    assert D3.degree() == 1
    _, D3_code = hurwitz_polynomials(sec)
    assert D3_code.degree() == 1
    # products and sums of the coefficients: k eps of the terms' absolute values (the
    # M^1 coefficient cancels to 1/15 of them; observed: 3 eps)
    b0, b1, b2, b3, b4 = (P(np.abs(a.coef)) for a in (a0, a1, a2, a3, a4))
    size = (b1 * b2 * b3 + b0 * b3**2 + b1**2 * b4).coef
    assert np.all(np.abs(D3_code.coef - D3.coef) <= rounding(32) * size[: D3.coef.size])
    # second order: genuinely nonlinear
    assert hurwitz_polynomials(sec.with_order(2))[1].degree() > 1


def test_first_order_flutter_matches_closed_form(sec):
    a0, a1, a2, a3, a4 = hand_quartic(sec)
    A1, A3, A4 = a1.coef[0], a3.coef[0], a4.coef[0]
    M_ref = (A1**2 * A4 - A1 * A3 * a2.coef[0] + A3**2 * a0.coef[0]) / (
        A1 * A3 * a2.coef[1] - A3**2 * a0.coef[1]
    )
    f_ref = math.sqrt(A1 / A3) / (2 * math.pi)
    assert 5 < M_ref < 50
    # the two forms of one quotient: a few roundings of each sum's absolute terms
    num = abs(A1**2 * A4) + abs(A1 * A3 * a2.coef[0]) + abs(A3**2 * a0.coef[0])
    den = abs(A1 * A3 * a2.coef[1]) + abs(A3**2 * a0.coef[1])
    num_r = A1**2 * A4 - A1 * A3 * a2.coef[0] + A3**2 * a0.coef[0]
    den_r = A1 * A3 * a2.coef[1] - A3**2 * a0.coef[1]
    rel = rounding(16) * (num / abs(num_r) + den / abs(den_r))
    assert closed_form_flutter_mach(sec) == pytest.approx(M_ref, rel=rel)
    r = find_instability(sec, 1.0, 60.0, rtol=1e-9)
    assert r.kind == "flutter"
    assert r.mach == pytest.approx(M_ref, rel=1e-6)
    assert r.frequency_hz == pytest.approx(f_ref, rel=1e-6)
    # flutter frequency between the uncoupled plunge and pitch frequencies
    assert sec.omega_h < 2 * math.pi * r.frequency_hz < sec.omega_alpha
    # consistency at the found point
    lam = np.linalg.eigvals(sec.state_matrices([r.mach])[0])
    assert abs(lam.real.max()) < 1e-6 * np.abs(lam).max()
    g = growth_rate(sec, [r.mach * (1 - 1e-5), r.mach * (1 + 1e-5)])
    assert g[0] < 0 < g[1]
    assert r.participation.sum() == pytest.approx(1.0)
    d = r.as_dict()
    assert d["kind"] == "flutter" and d["mach"] == r.mach


def test_default_tolerance(sec):
    M_ref = closed_form_flutter_mach(sec)
    r = find_instability(sec, 1.0, 60.0)
    assert abs(r.mach - M_ref) <= 1e-4 * M_ref


def test_divergence_case():
    # e.a. at 90 % chord, c.g. ahead of it: the real root crosses first.
    # First-order divergence: k_alpha + 2 rho a^2 M F1 = 0, F1 = -2 a_h b^2.
    s = TypicalSection.representative(a_h=0.8, x_alpha=-0.2)
    M_D = s.k_alpha / (2 * s.rho_inf * s.a_inf**2 * 2 * s.a_h * s.b**2)
    r = find_instability(s, 1.0, 60.0, rtol=1e-9)
    assert r.kind == "divergence"
    assert r.mach == pytest.approx(M_D, rel=1e-6)
    assert r.frequency_hz == 0.0
    assert closed_form_divergence_mach(s) == pytest.approx(M_D, rel=1e-10)
    assert closed_form_instability(s).kind == "divergence"
    with pytest.raises(ValueError, match="divergence"):
        closed_form_flutter_mach(s)


def test_buckled_case(sec):
    s = dataclasses.replace(sec, k_alpha=-0.1 * sec.k_alpha)
    r = find_instability(s, 1.0, 60.0)
    assert r.kind == "buckled" and r.mach is None
    assert r.eigenvalue.imag == 0 and r.eigenvalue.real > 0
    assert closed_form_instability(s).kind == "buckled"


def test_stable_below_small_mach_max(sec):
    M_F = closed_form_flutter_mach(sec)
    r = find_instability(sec, 1.0, 0.9 * M_F)
    assert r.kind == "stable" and r.mach is None and r.frequency_hz is None


def test_steady_lift_and_centre_of_pressure():
    """docs/model.md §6 checks: C_L = 4 alpha / M (orders 1, 2),
    (4 alpha / M)(1 + (gamma+1) M^2 tau^2 / 4) (order 3); second-order c.p.
    (gamma+1) M tau c / 8 ahead of mid-chord."""
    s = TypicalSection.representative(a_h=0.0)  # e.a. at mid-chord
    M, alpha, tau, g = 6.0, 0.01, s.tau, s.gamma
    for order in (1, 2):
        # closed forms of a few operations each (here and below): rounding(16)
        assert s.with_order(order).steady_lift_coefficient(M, alpha) == pytest.approx(
            4 * alpha / M, rel=rounding(16)
        )
    CL3 = s.with_order(3).steady_lift_coefficient(M, alpha)
    assert CL3 == pytest.approx(4 * alpha / M * (1 + (g + 1) * M**2 * tau**2 / 4), rel=rounding(16))
    F0, F1, _ = s.with_order(2).piston_integrals(M)[:, 0]
    assert -F1 / F0 == pytest.approx((g + 1) * M * tau * 2 * s.b / 8, rel=rounding(16))
    assert s.with_order(1).piston_integrals(M)[1, 0] == 0.0  # no thickness term: exact


def test_aero_matrix_structure(sec):
    CA, KA = sec.with_order(2).aero_matrices([3.0, 8.0])
    np.testing.assert_allclose(CA, np.swapaxes(CA, 1, 2))
    assert np.all(KA[:, :, 0] == 0)
    # first-order damping independent of Mach, stiffness linear in Mach
    CA1, KA1 = sec.aero_matrices([3.0, 6.0])
    np.testing.assert_allclose(CA1[0], CA1[1])
    np.testing.assert_allclose(KA1[1], 2 * KA1[0])


def test_higher_orders_match_their_closed_form(sec):
    rows = compare_orders(sec, mach_min=1.0, mach_max=60.0, rtol=1e-9)
    print("\n" + format_orders(rows))
    assert [r["order"] for r in rows] == [1, 2, 3]
    for r in rows:
        assert r["kind"] == r["kind_closed_form"] == "flutter"
        assert r["rel_diff"] < 1e-6
    # thickness (second-order) terms move the c.p. forward: destabilizing here
    assert rows[1]["mach_p_method"] < rows[0]["mach_p_method"]


@pytest.mark.parametrize(
    "kw, name",
    [
        (dict(order=4), "order"),
        (dict(a_h=1.5), "a_h"),
        (dict(x_alpha=0.6), "x_alpha"),
        (dict(b=-1.0), "b"),
        (dict(tau=-0.1), "tau"),
    ],
)
def test_validation(sec, kw, name):
    with pytest.raises(ValueError, match=name):
        dataclasses.replace(sec, **kw)
