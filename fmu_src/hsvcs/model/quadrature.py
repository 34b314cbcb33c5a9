"""Gauss-Legendre quadrature on the mapped trapezoid (docs/model.md §4).

The unit square (xi, eta) maps onto the planform by x = a xi,
y = y_le(x) + c(x) eta, dA = a c(x) dxi deta.  The chord is split at
eta = 1/2 so that the piston-theory slope jump and the kink of the default
temperature profile fall on an element boundary.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .geometry import Planform


@dataclass(frozen=True)
class QuadratureRule:
    """Points and weights on the planform; arrays of shape (n_points,)."""

    x: np.ndarray  # [m]
    y: np.ndarray  # [m]
    eta: np.ndarray  # chord fraction [-]
    weight: np.ndarray  # area weight [m^2]; sum = planform area

    def integrate(self, values: np.ndarray) -> np.ndarray:
        """Integral over the planform of values sampled at the points (last axis)."""
        return values @ self.weight


def gauss_01(n: int) -> tuple[np.ndarray, np.ndarray]:
    """n-point Gauss-Legendre nodes and weights on [0, 1]."""
    t, w = np.polynomial.legendre.leggauss(n)
    return 0.5 * (t + 1.0), 0.5 * w


def cell_integrals(
    edges: np.ndarray, f: Callable[[np.ndarray], np.ndarray], n: int = 8
) -> np.ndarray:
    """Integral of ``f`` over each cell [edges[i], edges[i+1]] by an n-point Gauss rule
    (exact for polynomials of degree 2n - 1 inside each cell), shape (n_cells,)."""
    t, w = gauss_01(n)
    a, b = edges[:-1, None], edges[1:, None]
    return (b - a)[:, 0] * (f(a + t * (b - a)) @ w)


def trapezoid_rule(planform: Planform, n_span: int, n_chord_half: int) -> QuadratureRule:
    """Tensor Gauss rule: n_span points in xi, n_chord_half points in each chord half.

    Exact for polynomial integrands of degree <= 2 n - 1 in each of xi and eta.
    """
    xi, wx = gauss_01(n_span)
    e, we = gauss_01(n_chord_half)
    eta = np.concatenate([0.5 * e, 0.5 + 0.5 * e])
    weta = np.concatenate([0.5 * we, 0.5 * we])
    XI, ETA = np.meshgrid(xi, eta, indexing="ij")
    W = np.outer(wx, weta)
    x = planform.span * XI
    c = planform.chord(x)
    y = planform.leading_edge(x) + c * ETA
    w = W * planform.span * c
    return QuadratureRule(x.ravel(), y.ravel(), ETA.ravel(), w.ravel())


def default_points(terms: int, stress_terms: int) -> tuple[int, int]:
    """Point counts (n_span, n_chord_half) that integrate the bases' products exactly.

    In xi (the trapezoid's y = y_le + c eta is linear in xi, dA carries c(xi)):
    deflection functions have degree <= 2N, stress functions <= 2 N_F + 4 (the
    envelope adds 6), so the geometric stiffness integrand F_yy phi_x phi_x
    reaches 4N + 2N_F + 3 and the compliance integrand 4 N_F + 9; n Gauss
    points are exact to degree 2n - 1.  In eta per half chord the degrees are
    lower (2N + N_F + 1 at most).
    """
    n = max(2 * terms + stress_terms + 2, 2 * stress_terms + 5) + 1
    return n, max(n // 2 + 2, 6)
