"""Assembly of every condition-independent matrix of one surface, built once per
configuration: the only place the quadrature is used (docs/model.md §4-§6)."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .aero import PistonOperators
from .basis import Field, deflection_basis, stress_basis
from .config import SurfaceConfig
from .geometry import Planform
from .quadrature import QuadratureRule, default_points, trapezoid_rule
from .structure import bending_stiffness, frequencies_hz, mass_matrix, stiffness_matrix
from .thermal import buckling_t_ref, geometric_stiffness, stress_coefficients


@dataclass(frozen=True)
class Operators:
    """The matrices of the equations of motion (docs/model.md §7) in one set of
    generalized coordinates.

    - ``M`` [kg], ``K`` [N/m], ``KT1`` [N/m per K of T_ref]
    - ``aero``: piston-theory parts (see :class:`PistonOperators`)
    - ``inertial``: (n, 2) with QI = rho h_p integral phi [h_ddot + (y - y_p) alpha_ddot] dA
      = inertial @ [h_ddot, alpha_ddot] [N]
    - ``tip``: (n,) tip mid-chord deflection w = tip @ q [m]
    """

    M: np.ndarray
    K: np.ndarray
    KT1: np.ndarray
    aero: PistonOperators
    inertial: np.ndarray
    tip: np.ndarray

    @property
    def n(self) -> int:
        return self.M.shape[0]

    def project(self, modes: np.ndarray) -> Operators:
        """Galerkin projection onto the columns of ``modes`` (q = modes @ q_r)."""
        tr = lambda a: modes.T @ a @ modes
        return Operators(
            tr(self.M),
            tr(self.K),
            tr(self.KT1),
            self.aero.project(modes),
            modes.T @ self.inertial,
            self.tip @ modes,
        )


@dataclass(frozen=True)
class SurfaceMatrices:
    """The Ritz-level model of a configuration, plus what post-processing needs."""

    config: SurfaceConfig
    planform: Planform
    rule: QuadratureRule
    phi: Field  # deflection basis at the quadrature points
    stress: Field  # stress-function basis at the quadrature points
    stress_per_k: np.ndarray  # stress-function coefficients for T_ref = 1 K
    ritz: Operators

    @property
    def mass_kg(self) -> float:
        """Plate mass [kg]."""
        m = self.config.material
        return float(m.density * self.config.planform.plate_thickness * self.rule.weight.sum())

    @property
    def area_m2(self) -> float:
        """Planform area [m^2] (by quadrature; equals the trapezoid's)."""
        return float(self.rule.weight.sum())

    def frequencies_hz(self, t_ref: float = 0.0, n: int | None = None) -> np.ndarray:
        """Natural frequencies [Hz] of the plate heated to T_ref [K] in vacuum, full Ritz
        basis, ascending (negative: unstable, i.e. buckled)."""
        return frequencies_hz(self.ritz.K + t_ref * self.ritz.KT1, self.ritz.M, n)

    @property
    def buckling_t_ref(self) -> float | None:
        """Thermal buckling T_ref [K] of the full Ritz basis, None if it cannot buckle."""
        return buckling_t_ref(self.ritz.K, self.ritz.KT1)


def build_surface(cfg: SurfaceConfig, points: tuple[int, int] | None = None) -> SurfaceMatrices:
    """Integrate M, K, KT1, aerodynamic, forcing and output operators once.

    ``points`` = (n_span, n_chord_half) Gauss points; default exact for the bases.
    """
    mat, pf, disc = cfg.material, cfg.planform, cfg.discretization
    planform = Planform.from_config(pf)
    n_span, n_half = points or default_points(disc.terms, disc.stress_terms)
    rule = trapezoid_rule(planform, n_span, n_half)
    phi = deflection_basis(planform, disc.terms, rule.x, rule.y)
    F = stress_basis(planform, disc.stress_terms, rule.x, rule.y)

    h = pf.plate_thickness
    M = mass_matrix(phi, rule, mat.density, h)
    K = stiffness_matrix(
        phi, rule, bending_stiffness(mat.youngs_modulus, h, mat.poisson_ratio), mat.poisson_ratio
    )
    dT1 = cfg.heating.tau_of_eta(rule.eta)
    c1 = stress_coefficients(
        F, rule, mat.youngs_modulus, mat.poisson_ratio, mat.thermal_expansion, dT1
    )
    KT1 = geometric_stiffness(phi, F, c1, rule, h)
    arm = rule.y - cfg.pivot
    inertial = mat.density * h * (phi.v * rule.weight) @ np.column_stack([np.ones_like(arm), arm])
    xt, yt = planform.tip_midchord
    tip = deflection_basis(planform, disc.terms, np.array([xt]), np.array([yt])).v[:, 0]
    aero = PistonOperators.integrate(phi, rule, cfg.airfoil.thickness_ratio, cfg.pivot)
    ops = Operators(M, K, KT1, aero, inertial, tip)
    return SurfaceMatrices(cfg, planform, rule, phi, F, c1, ops)


def with_terms(cfg: SurfaceConfig, terms: int) -> SurfaceConfig:
    """The configuration with N = N_F = ``terms`` (and n_modes clipped to N^2)."""
    d = cfg.discretization
    return replace(
        cfg,
        discretization=replace(
            d,
            terms=terms,
            stress_terms=terms,
            n_modes=d.n_modes if isinstance(d.n_modes, str) else min(d.n_modes, terms**2),
        ),
    )


@dataclass(frozen=True)
class ChordwiseStiffness:
    """KT_j [N/m per K] of the Ritz basis for the chordwise shapes dT = P_j(2 eta - 1) K,
    j = 0..degree (docs/model.md §13): KT of any chordwise field with Legendre
    coefficients c is ``sum_j c_j KT_j`` (:func:`hsvcs.model.thermal.assemble_stiffness`)."""

    degree: int
    KT: np.ndarray  # (degree + 1, n_ritz, n_ritz)
    stress: np.ndarray  # (degree + 1, N_F^2) stress-function coefficients of each shape

    def project(self, modes: np.ndarray) -> np.ndarray:
        """The KT_j in the coordinates q = modes @ q_r, (degree + 1, n, n)."""
        return np.einsum("ki,jkl,lm->jim", modes, self.KT, modes)


def chordwise_stiffness(surface: SurfaceMatrices, degree: int | None = None) -> ChordwiseStiffness:
    """KT_j of :class:`ChordwiseStiffness` for ``surface``; ``degree`` defaults to
    :func:`hsvcs.model.thermal.legendre_degree` (exact for every chordwise field). Integrated on
    a rule with ``degree // 2 + 2`` more chordwise points than the surface's."""
    from .thermal import legendre_degree, legendre_shapes

    cfg = surface.config
    mat, disc = cfg.material, cfg.discretization
    d = legendre_degree(disc.stress_terms) if degree is None else int(degree)
    n_span, n_half = default_points(disc.terms, disc.stress_terms)
    rule = trapezoid_rule(surface.planform, n_span, n_half + d // 2 + 2)
    phi = deflection_basis(surface.planform, disc.terms, rule.x, rule.y)
    F = stress_basis(surface.planform, disc.stress_terms, rule.x, rule.y)
    h = cfg.planform.plate_thickness
    KT, stress = [], []
    for shape in legendre_shapes(rule.eta, d):
        c = stress_coefficients(
            F, rule, mat.youngs_modulus, mat.poisson_ratio, mat.thermal_expansion, shape
        )
        KT.append(geometric_stiffness(phi, F, c, rule, h))
        stress.append(c)
    return ChordwiseStiffness(d, np.array(KT), np.array(stress))
