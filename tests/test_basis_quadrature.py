"""Bases, their analytic derivatives, and the mapped-trapezoid quadrature."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hsvcs.model.basis import deflection_basis, stress_basis, stress_envelope
from hsvcs.model.geometry import Planform
from hsvcs.model.quadrature import trapezoid_rule
from tolerance import rounding

PLANFORMS = [
    Planform(3.15, 3.15, 1.0, 0.0, 0.25),
    Planform(3.15, 3.15, 0.5, math.radians(-10), 0.25),
    Planform(2.0, 1.5, 0.75, math.radians(20), 0.0),
]


@pytest.mark.parametrize("pf", PLANFORMS)
@pytest.mark.parametrize("basis", [deflection_basis, stress_basis])
def test_derivatives_match_finite_differences(pf, basis):
    rng = np.random.default_rng(0)
    x = rng.uniform(0.1, 0.9, 7) * pf.span
    y = pf.leading_edge(x) + rng.uniform(0.1, 0.9, 7) * pf.chord(x)
    h = 1e-4
    f = lambda dx, dy: basis(pf, 4, x + dx, y + dy).v
    b = basis(pf, 4, x, y)
    scale = np.abs(b.v).max() + 1.0
    fd = {
        "x": (f(h, 0) - f(-h, 0)) / (2 * h),
        "y": (f(0, h) - f(0, -h)) / (2 * h),
        "xx": (f(h, 0) - 2 * b.v + f(-h, 0)) / h**2,
        "yy": (f(0, h) - 2 * b.v + f(0, -h)) / h**2,
        "xy": (f(h, h) - f(h, -h) - f(-h, h) + f(-h, -h)) / (4 * h * h),
    }
    for name, approx in fd.items():
        np.testing.assert_allclose(getattr(b, name), approx, atol=1e-5 * scale * 100, err_msg=name)


@pytest.mark.parametrize("pf", PLANFORMS)
def test_clamped_root_and_traction_free_envelope(pf):
    # phi and phi_x vanish at the root; the envelope and its normal derivative
    # vanish on the tip and both side edges.
    t = np.linspace(0.05, 0.95, 9)
    root = deflection_basis(pf, 5, np.zeros(9), t * pf.root_chord)
    # the basis: products of O(1) polynomials (degree <= 5 in x/a and y/c, under 32 roundings
    # of terms <= 1 in size; derivatives <= 10 / a per unit), zero at the root but for rounding
    assert np.abs(root.v).max() <= rounding(32)
    assert np.abs(root.x).max() <= rounding(32) * 10 / pf.span
    x = t * pf.span
    # the envelope has an exact zero factor there (y - y_le(x) at y = y_le(x), the same code
    # path; 1 - x/a at x = a): exactly 0, and so is its normal derivative (product rule)
    for y in (pf.leading_edge(x), pf.trailing_edge(x)):
        e = stress_envelope(pf, x, y)
        assert np.all(e.v == 0.0) and np.all(e.y == 0.0)
    e = stress_envelope(pf, np.full(9, pf.span), pf.leading_edge(pf.span) + t * pf.tip_chord)
    assert np.all(e.v == 0.0) and np.all(e.x == 0.0)


@pytest.mark.parametrize("pf", PLANFORMS)
def test_quadrature_area_centroid_and_exactness(pf):
    rule = trapezoid_rule(pf, 6, 4)
    # sums of n positive terms (relative error <= n eps), the Gauss nodes and weights a few
    # eps off themselves (factor 4), and a few operations in the closed forms
    tol = rounding(4 * (rule.weight.size + 8))
    assert rule.integrate(np.ones_like(rule.x)) == pytest.approx(pf.area, rel=tol)
    # closed form: first moment about the root of a trapezoid
    a, cr, r = pf.span, pf.root_chord, pf.taper
    mx = cr * a**2 * (1 / 2 - (1 - r) / 3)
    assert rule.integrate(rule.x) == pytest.approx(mx, rel=tol)
    # doubling the points changes nothing for a polynomial of degree 7 (x^3 y^4 >= 0)
    f = lambda r_: (r_.x**3 * r_.y**4) @ r_.weight
    fine = trapezoid_rule(pf, 12, 8)
    assert f(rule) == pytest.approx(f(fine), rel=rounding(4 * (fine.weight.size + 16)))
