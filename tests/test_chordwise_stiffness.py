"""Thermal stiffness of an arbitrary chordwise field, KT = sum_j c_j KT_j on a Legendre
basis in eta (docs/model.md §13)."""

from __future__ import annotations

import numpy as np
import pytest

from hsvcs.model.atmosphere import THESIS_ALTITUDE_M, standard_atmosphere
from hsvcs.model.basis import stress_basis
from hsvcs.model.config import SurfaceConfig
from hsvcs.model.coupling import ThermalCoupling
from hsvcs.model.quadrature import default_points, trapezoid_rule
from hsvcs.model.surface import build_surface, chordwise_stiffness
from hsvcs.model.system import load_model, reduce
from hsvcs.model.thermal import (
    assemble_stiffness,
    compliance_matrix,
    geometric_stiffness,
    legendre_coefficients,
    legendre_degree,
    legendre_shapes,
    stress_coefficients,
    stresses,
)
from tolerance import solved, summed


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max() / np.abs(b).max())


def _two_solves(s, rule) -> float:
    """Bound of |KT_a - KT_b| / |KT| for two paths that each solve the stress system
    A c = -alpha G once (exact rules, so the paths agree but for rounding): 2 eps cond(A),
    A the compliance matrix on ``rule`` (cond 2e5 to 1.4e8 for the shipped configs; the
    differences observed are 1e-2 to 1e-4 of this bound). KT is linear in c."""
    m, d = s.config.material, s.config.discretization
    F = stress_basis(s.planform, d.stress_terms, rule.x, rule.y)
    return solved(compliance_matrix(F, rule, m.youngs_modulus, m.poisson_ratio), factor=2.0)


@pytest.mark.parametrize("name", ["square", "taper_075_sweep_5", "validation_r050_sweep_10"])
def test_prescribed_profile_comes_out_of_the_basis(name, surface_of):
    s = surface_of(name)
    cs = chordwise_stiffness(s)
    c = legendre_coefficients(s.config.heating.tau_of_eta, cs.degree)
    # 1.35 (2 eta - 1)^2 = 0.45 P_0 + 0.9 P_2: a Gauss projection of a quadratic, exact but
    # for rounding: c_j = (2j + 1)/2 sum_i w_i f_i P_j(t_i), so |dc_j| <= (2j + 1)/2 n eps
    # sum |w f P_j|, times 4 as leggauss's nodes and weights are themselves a few eps off
    t, w = np.polynomial.legendre.leggauss(cs.degree + 8)  # legendre_coefficients' rule
    terms = legendre_shapes(0.5 * (t + 1.0), 2) * (w * s.config.heating.tau_of_eta(0.5 * (t + 1)))
    for j, want in enumerate([0.45, 0.0, 0.9]):
        assert abs(c[j] - want) <= 4 * (2 * j + 1) / 2 * summed(terms[j]), j
    rule = trapezoid_rule(
        s.planform,
        *default_points(s.config.discretization.terms, s.config.discretization.stress_terms),
    )
    assert _rel(assemble_stiffness(c, cs.KT), s.ritz.KT1) < _two_solves(s, rule)


POLY = np.polynomial.Polynomial([40.0, 90.0, -150.0, 260.0])  # dT(eta) [K], not symmetric


def test_polynomial_field_against_strip_solution():
    # long plate (span = 2 chords): at mid-span sigma_x is the free strip's
    # -E alpha [dT - mean(dT) - 12 (eta - 1/2) integral dT (eta - 1/2) d eta]
    cfg = SurfaceConfig().with_overrides(span=6.3)
    s = build_surface(cfg)
    cs = chordwise_stiffness(s)
    c = legendre_coefficients(POLY, cs.degree)
    eta = np.linspace(0.0, 1.0, 401)
    F = stress_basis(
        s.planform, cfg.discretization.stress_terms, np.full_like(eta, 3.15), eta * 3.15
    )
    sx, _, _ = stresses(F, c @ cs.stress)
    m = cfg.material
    dT = POLY(eta)
    mean = np.trapezoid(dT, eta)
    slope = 12.0 * np.trapezoid(dT * (eta - 0.5), eta)
    ref = -m.youngs_modulus * m.thermal_expansion * (dT - mean - slope * (eta - 0.5))
    scale = np.abs(ref).max()
    err = (sx - ref) / scale
    # the N_F = 5 stress basis resolves the free-edge layers of a cubic less well than
    # the symmetric quadratic of test_thermal (RMS 3 %): 5 % of the peak stress
    assert np.sqrt(np.trapezoid(err**2, eta)) < 0.05
    assert np.abs(err[(eta >= 0.1) & (eta <= 0.9)]).max() < 0.05


def test_polynomial_field_kt_equals_direct_assembly(surface_of):
    # the same field through the existing path (stress solve with dT at the points of
    # an exact rule): identical to rounding
    s = surface_of("taper_075_sweep_5")
    cs = chordwise_stiffness(s)
    kt = assemble_stiffness(legendre_coefficients(POLY, cs.degree), cs.KT)
    m, d = s.config.material, s.config.discretization
    rule = trapezoid_rule(s.planform, 24, 16)
    from hsvcs.model.basis import deflection_basis

    phi = deflection_basis(s.planform, d.terms, rule.x, rule.y)
    F = stress_basis(s.planform, d.stress_terms, rule.x, rule.y)
    c = stress_coefficients(
        F, rule, m.youngs_modulus, m.poisson_ratio, m.thermal_expansion, POLY(rule.eta)
    )
    direct = geometric_stiffness(phi, F, c, rule, s.config.planform.plate_thickness)
    assert _rel(kt, direct) < _two_solves(s, rule)


def _computed_field(coupling: ThermalCoupling, seconds: float = 20.0) -> np.ndarray:
    p, _, a, _ = standard_atmosphere(THESIS_ALTITUDE_M)
    return coupling.thermal.advance(
        coupling.initial_state(), seconds, 12.0, 0.7 * float(p) * 144.0, float(a), 0.02
    )


def test_truncation_error_of_the_basis_for_a_computed_field():
    # a computed field (hot leading edge, step at mid-chord) is far from polynomial, but
    # KT only sees its Legendre moments up to degree N_F + 3: the truncation error
    # vanishes from that degree on
    model = load_model("square", n_modes=0)
    full = ThermalCoupling.of(model, degree=16)
    field = _computed_field(full)
    ref = full.stiffness(field)
    c = full.coefficients(field)
    n_f = model.config.discretization.stress_terms
    err = [_rel(assemble_stiffness(c[: d + 1], full.modal_kt[: d + 1]), ref) for d in range(17)]
    exact = legendre_degree(n_f)
    assert exact == n_f + 3
    assert min(err[:exact]) > 1e-4  # lower degrees miss part of KT
    assert max(err[exact:]) < 1e-10
    # and the basis agrees with brute-force quadrature of the cell field on a fine rule
    s, d, m = model.surface, model.config.discretization, model.config.material
    rule = trapezoid_rule(s.planform, 24, 1600)
    from hsvcs.model.basis import deflection_basis

    phi = deflection_basis(s.planform, d.terms, rule.x, rule.y)
    F = stress_basis(s.planform, d.stress_terms, rule.x, rule.y)
    cells = np.minimum((rule.eta * full.thermal.n_cells).astype(int), full.thermal.n_cells - 1)
    dT = field[cells] - full.thermal.initial_temperature
    cf = stress_coefficients(F, rule, m.youngs_modulus, m.poisson_ratio, m.thermal_expansion, dT)
    brute = (
        model.modes.T
        @ geometric_stiffness(phi, F, cf, rule, s.config.planform.plate_thickness)
        @ model.modes
    )
    assert _rel(ref, brute) < 2e-3


def test_buckling_check_uses_the_actual_field():
    model = reduce(build_surface(SurfaceConfig()))
    cp = ThermalCoupling.of(model)
    tb = model.buckling_t_ref
    assert tb is not None
    edges = cp.thermal.edges_eta
    # exact cell averages of tau = 1.35 (2 eta - 1)^2: 1.35 [(2e - 1)^3 / 6] / d eta
    prim = 1.35 * (2 * edges - 1) ** 3 / 6.0
    tau_cells = np.diff(prim) / np.diff(edges)
    t0 = cp.thermal.initial_temperature
    assert not cp.buckled(t0 + 0.99 * tb * tau_cells)
    assert cp.buckled(t0 + 1.01 * tb * tau_cells)
    assert cp.t_ref_equivalent(t0 + 100.0 * tau_cells) == pytest.approx(100.0, rel=1e-4)
    # a uniform rise is stress free away from the root: no buckling at 3 T_b
    assert not cp.buckled(np.full(cp.thermal.n_cells, t0 + 3.0 * tb))
