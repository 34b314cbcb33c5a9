"""Polynomial bases and their derivatives up to second order (docs/model.md §4, §5).

Deflection: ``phi_ij(x, y) = (x/a)^2 P_i(x) P_j(y)`` with Legendre polynomials
mapped onto [0, a] in x and onto the planform's y-range in y.  It spans the
same space as the thesis' monomials ``xi^(i+2) psi^j`` and stays well
conditioned for N > 5.  Index k = i * N + j.

Stress function: ``F_mn = f(x, y) P_m(x) P_n(y)`` with the envelope
``f = (1 - x/a)^2 [(y - y_le)(y_te - y) / c_r^2]^2`` that leaves the tip and
both side edges traction free.

A :class:`Field` holds the value and the derivatives (x, y, xx, xy, yy) of a
set of functions at the quadrature points, shape (n_functions, n_points);
:func:`product` applies the product rule.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.polynomial import Legendre

from .geometry import Planform


@dataclass(frozen=True)
class Field:
    """Values and derivatives [unit of f, per m, per m^2] of functions at points."""

    v: np.ndarray
    x: np.ndarray
    y: np.ndarray
    xx: np.ndarray
    xy: np.ndarray
    yy: np.ndarray


def product(a: Field, b: Field) -> Field:
    """Point-wise product a * b with its derivatives (broadcasting over functions)."""
    return Field(
        v=a.v * b.v,
        x=a.x * b.v + a.v * b.x,
        y=a.y * b.v + a.v * b.y,
        xx=a.xx * b.v + 2 * a.x * b.x + a.v * b.xx,
        xy=a.xy * b.v + a.x * b.y + a.y * b.x + a.v * b.xy,
        yy=a.yy * b.v + 2 * a.y * b.y + a.v * b.yy,
    )


def _scaled(f: Field, s: float) -> Field:
    return Field(f.v * s, f.x * s, f.y * s, f.xx * s, f.xy * s, f.yy * s)


def _legendre_1d(
    n: int, domain: tuple[float, float], t: np.ndarray, weight_sq: bool = False
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Values, first and second derivatives of n Legendre polynomials on domain.

    With ``weight_sq`` each is multiplied by ((t - domain[0]) / length)^2.
    Returns three arrays of shape (n, len(t)).
    """
    lo, hi = domain
    xi2 = (Legendre.identity(domain=[lo, hi]) - lo) / (hi - lo)
    out = np.empty((3, n, t.size))
    for i in range(n):
        p = Legendre.basis(i, domain=[lo, hi])
        if weight_sq:
            p = p * xi2 * xi2
        out[0, i], out[1, i], out[2, i] = p(t), p.deriv(1)(t), p.deriv(2)(t)
    return out[0], out[1], out[2]


def _tensor(planform: Planform, n: int, x: np.ndarray, y: np.ndarray, clamp: bool) -> Field:
    """n^2 products P_i(x) P_j(y) (times (x/a)^2 if ``clamp``), index i * n + j."""
    X, Xx, Xxx = _legendre_1d(n, (0.0, planform.span), x, weight_sq=clamp)
    Y, Yy, Yyy = _legendre_1d(n, planform.y_range, y)

    def k(A: np.ndarray, B: np.ndarray) -> np.ndarray:
        return (A[:, None, :] * B[None, :, :]).reshape(n * n, -1)

    return Field(v=k(X, Y), x=k(Xx, Y), y=k(X, Yy), xx=k(Xxx, Y), xy=k(Xx, Yy), yy=k(X, Yyy))


def deflection_basis(planform: Planform, n: int, x: np.ndarray, y: np.ndarray) -> Field:
    """The n^2 deflection functions phi_k [-] and derivatives at points (x, y) [m]."""
    return _tensor(planform, n, x, y, clamp=True)


def stress_envelope(planform: Planform, x: np.ndarray, y: np.ndarray) -> Field:
    """f(x, y) = (1 - x/a)^2 [(y - y_le)(y_te - y) / c_r^2]^2 [-] and derivatives."""
    a, cr = planform.span, planform.root_chord
    z, o = np.zeros_like(x), np.ones_like(x)
    u = Field(v=(1 - x / a) ** 2, x=-2 * (1 - x / a) / a, y=z, xx=2 / a**2 * o, xy=z, yy=z)
    p = Field(v=y - planform.leading_edge(x), x=-planform.le_slope * o, y=o, xx=z, xy=z, yy=z)
    te_slope = planform.le_slope + planform.chord_slope
    s = Field(v=planform.trailing_edge(x) - y, x=te_slope * o, y=-o, xx=z, xy=z, yy=z)
    g = _scaled(product(p, s), 1.0 / cr**2)
    return product(u, product(g, g))


def stress_basis(planform: Planform, n: int, x: np.ndarray, y: np.ndarray) -> Field:
    """The n^2 stress functions F_k [-] (per unit coefficient) and derivatives."""
    env = stress_envelope(planform, x, y)
    env = Field(*(arr[None] for arr in (env.v, env.x, env.y, env.xx, env.xy, env.yy)))
    return product(_tensor(planform, n, x, y, clamp=False), env)
