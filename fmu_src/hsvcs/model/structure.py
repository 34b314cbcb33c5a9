"""Kirchhoff-plate mass and stiffness in the Ritz basis, and natural modes (docs/model.md §4)."""

from __future__ import annotations

import numpy as np
import scipy.linalg

from .basis import Field
from .quadrature import QuadratureRule


def bending_stiffness(youngs_modulus: float, thickness: float, poisson_ratio: float) -> float:
    """D = E h^3 / (12 (1 - nu^2)) [N m]."""
    return youngs_modulus * thickness**3 / (12.0 * (1.0 - poisson_ratio**2))


def gram(a: np.ndarray, b: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Weighted Gram matrix sum_p a[k, p] w[p] b[l, p]."""
    return (a * w) @ b.T


def mass_matrix(phi: Field, rule: QuadratureRule, density: float, thickness: float) -> np.ndarray:
    """M_kl = integral rho h phi_k phi_l dA [kg]."""
    return density * thickness * gram(phi.v, phi.v, rule.weight)


def stiffness_matrix(phi: Field, rule: QuadratureRule, d: float, nu: float) -> np.ndarray:
    """K_kl = integral D [w_xx w_xx + w_yy w_yy + nu(..) + 2(1-nu) w_xy w_xy] dA [N/m]."""
    w = rule.weight
    cross = gram(phi.xx, phi.yy, w)
    return d * (
        gram(phi.xx, phi.xx, w)
        + gram(phi.yy, phi.yy, w)
        + nu * (cross + cross.T)
        + 2.0 * (1.0 - nu) * gram(phi.xy, phi.xy, w)
    )


def natural_modes(
    stiffness: np.ndarray, mass: np.ndarray, n: int | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Eigenpairs of (K, M), ascending: circular frequencies omega [rad/s] and
    mass-normalized mode shapes (columns, Phi^T M Phi = I).

    Negative eigenvalues (a buckled plate) give negative omega = -sqrt(|lambda|).
    """
    sym = lambda a: 0.5 * (a + a.T)
    subset = None if n is None else (0, n - 1)
    lam, vec = scipy.linalg.eigh(sym(stiffness), sym(mass), subset_by_index=subset)
    return np.sign(lam) * np.sqrt(np.abs(lam)), vec


def frequencies_hz(stiffness: np.ndarray, mass: np.ndarray, n: int | None = None) -> np.ndarray:
    """Natural frequencies [Hz] of (K, M), ascending (negative: unstable)."""
    return natural_modes(stiffness, mass, n)[0] / (2.0 * np.pi)
