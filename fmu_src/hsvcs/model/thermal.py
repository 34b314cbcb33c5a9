"""Thermal in-plane stresses by Bailey's stress-function method and the
geometric (thermal) stiffness (docs/model.md §5).

The temperature rise is dT(x, y) = T_ref tau(eta), uniform through the
thickness; T_ref [K].  Stresses: sigma_x = F_yy, sigma_y = F_xx,
tau_xy = -F_xy [Pa].  Compression (negative stress) lowers the stiffness.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg

from .basis import Field
from .quadrature import QuadratureRule
from .structure import gram


def compliance_matrix(
    F: Field, rule: QuadratureRule, youngs_modulus: float, nu: float
) -> np.ndarray:
    """A_mn of Reissner's functional [1/Pa * m^2]."""
    w = rule.weight
    cross = gram(F.xx, F.yy, w)
    return (
        gram(F.xx, F.xx, w)
        + gram(F.yy, F.yy, w)
        - nu * (cross + cross.T)
        + 2.0 * (1.0 + nu) * gram(F.xy, F.xy, w)
    ) / youngs_modulus


def stress_coefficients(
    F: Field,
    rule: QuadratureRule,
    youngs_modulus: float,
    nu: float,
    thermal_expansion: float,
    t_ref: np.ndarray,
) -> np.ndarray:
    """Solve A c = -alpha_T G, G_n = integral dT (F_n,xx + F_n,yy) dA.

    ``t_ref`` is the temperature rise [K] at the quadrature points.
    """
    A = compliance_matrix(F, rule, youngs_modulus, nu)
    G = (F.xx + F.yy) @ (rule.weight * t_ref)
    return scipy.linalg.solve(A, -thermal_expansion * G, assume_a="pos")


def stresses(F: Field, coefficients: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(sigma_x, sigma_y, tau_xy) [Pa] at the points of F."""
    return coefficients @ F.yy, coefficients @ F.xx, -(coefficients @ F.xy)


def geometric_stiffness(
    phi: Field, F: Field, coefficients: np.ndarray, rule: QuadratureRule, thickness: float
) -> np.ndarray:
    """KT_kl = integral h [sx phi_k,x phi_l,x + sy phi_k,y phi_l,y
    + txy (phi_k,x phi_l,y + phi_k,y phi_l,x)] dA [N/m]."""
    sx, sy, txy = stresses(F, coefficients)
    w = rule.weight * thickness
    cross = gram(phi.x, phi.y, w * txy)
    return gram(phi.x, phi.x, w * sx) + gram(phi.y, phi.y, w * sy) + cross + cross.T


def buckling_t_ref(stiffness: np.ndarray, thermal_stiffness_per_k: np.ndarray) -> float | None:
    """Smallest positive T_ref [K] with det(K + T KT1) = 0, or None if none exists.

    KT1 v = lambda K v gives T = -1 / lambda for every negative lambda.
    """
    sym = lambda a: 0.5 * (a + a.T)
    lam = scipy.linalg.eigh(sym(thermal_stiffness_per_k), sym(stiffness), eigvals_only=True)
    neg = lam[lam < -1e-14 * max(1.0, np.abs(lam).max())]
    return None if neg.size == 0 else float(-1.0 / neg.min())


# -- arbitrary chordwise fields (docs/model.md §13) ------------------------------------------
#
# KT is linear in the temperature field, and it depends on the field only through
# G_n = integral dT (F_n,xx + F_n,yy) dA.  At fixed spanwise station the stress functions
# are polynomials of degree N_F + 3 in eta (the envelope adds 4 to P_(N_F - 1)) and
# dA = a c(x) dxi deta is constant in eta, so G only sees the Legendre moments of
# dT(eta) up to degree N_F + 3: a Legendre basis of that degree represents every
# chordwise field's KT exactly.


def legendre_degree(stress_terms: int) -> int:
    """Smallest Legendre degree in eta whose projection of any chordwise field gives
    the exact KT for ``stress_terms`` = N_F: N_F + 3."""
    return stress_terms + 3


def legendre_shapes(eta: np.ndarray, degree: int) -> np.ndarray:
    """P_j(2 eta - 1) for j = 0..degree at chord fractions eta, shape (degree + 1, n)."""
    s = 2.0 * np.asarray(eta, dtype=float) - 1.0
    return np.array([np.polynomial.legendre.Legendre.basis(j)(s) for j in range(degree + 1)])


def legendre_coefficients(func, degree: int, n_points: int | None = None) -> np.ndarray:
    """L2 projection coefficients c_j of a function of eta on P_j(2 eta - 1), j <= degree
    (Gauss-Legendre with ``n_points``, default degree + 8: exact for polynomials of
    degree <= degree + 15). ``func`` maps an array of eta to values [K]."""
    n = n_points or degree + 8
    t, w = np.polynomial.legendre.leggauss(n)
    eta = 0.5 * (t + 1.0)
    f = np.asarray(func(eta), dtype=float)
    j = np.arange(degree + 1)
    return 0.5 * (2 * j + 1) * (legendre_shapes(eta, degree) @ (w * f))


def cell_projection(edges_eta: np.ndarray, degree: int) -> np.ndarray:
    """Matrix P (degree + 1, n_cells) with c = P @ values: the exact L2 projection of
    a piecewise-constant field (cell averages over ``edges_eta``) on P_j(2 eta - 1).

    Uses integral P_j ds = (P_(j+1) - P_(j-1)) / (2 j + 1) (j >= 1), s = 2 eta - 1.
    """
    s = 2.0 * np.asarray(edges_eta, dtype=float) - 1.0
    L = legendre_shapes(0.5 * (s + 1.0), degree + 1)  # P_0 .. P_(degree+1) at the edges
    out = np.empty((degree + 1, s.size - 1))
    out[0] = 0.5 * np.diff(s)
    for j in range(1, degree + 1):
        out[j] = 0.5 * np.diff(L[j + 1] - L[j - 1])
    return out


def assemble_stiffness(coefficients: np.ndarray, basis: np.ndarray) -> np.ndarray:
    """KT = sum_j c_j KT_j: ``coefficients`` (m,) [K], ``basis`` (m, n, n) [N/m per K]."""
    return np.tensordot(np.asarray(coefficients, dtype=float), basis, axes=1)
