"""Mass, stiffness and natural modes against docs/model.md §12 references."""

from __future__ import annotations

import numpy as np
import pytest

from hsvcs.model.basis import stress_basis
from hsvcs.model.config import SurfaceConfig
from hsvcs.model.structure import bending_stiffness, frequencies_hz, natural_modes
from hsvcs.model.surface import build_surface
from hsvcs.model.system import reduce
from hsvcs.model.thermal import compliance_matrix
from tolerance import rounding, solved

TABLE3_SQUARE_MODEL = [14.28, 34.62, 87.10, 112.63, 127.01]
TABLE3_TAPERED_NASTRAN = [16.57, 57.00, 91.45, 157.70, 238.20]
LEISSA = [3.492, 8.525, 21.43, 27.33, 31.11]


def test_square_plate_matches_thesis_model_column(square):
    f = frequencies_hz(square.ritz.K, square.ritz.M, 5)
    np.testing.assert_allclose(f, TABLE3_SQUARE_MODEL, rtol=1e-3)


def test_mass_and_area(square, surface_of):
    assert square.mass_kg == pytest.approx(382.0, rel=1e-3)
    # the quadrature weights' sum (positive terms): n eps relative
    assert square.area_m2 == pytest.approx(3.15**2, rel=rounding(square.rule.weight.size + 2))
    tapered = surface_of("taper_075")
    assert tapered.area_m2 == pytest.approx(
        3.15 * 3.15 * 1.75 / 2, rel=rounding(tapered.rule.weight.size + 4)
    )


def test_tapered_swept_plate_against_nastran(surface_of):
    s = surface_of("validation_r050_sweep_10")
    f = frequencies_hz(s.ritz.K, s.ritz.M, 5)
    err = np.abs(f / TABLE3_TAPERED_NASTRAN - 1)
    assert np.all(err[:4] < 0.03) and err[4] < 0.05


def _leissa(terms: int) -> tuple[np.ndarray, float]:
    """Leissa's frequency parameters of the first five modes with ``terms`` Ritz terms, and
    their relative rounding bound eps cond(M) (the pencil (K, M) reduced by Cholesky)."""
    cfg = SurfaceConfig().with_overrides(poisson_ratio=0.3, terms=terms, stress_terms=1, n_modes=0)
    s = build_surface(cfg)
    m, p = cfg.material, cfg.planform
    d = bending_stiffness(m.youngs_modulus, p.plate_thickness, 0.3)
    omega = natural_modes(s.ritz.K, s.ritz.M, 5)[0]
    return omega * p.span**2 * np.sqrt(m.density * p.plate_thickness / d), solved(s.ritz.M)


def test_leissa_square_cantilever_and_monotone_convergence():
    lam, tol = (np.array(v) for v in zip(*(_leissa(n) for n in range(3, 11)), strict=True))
    # Ritz upper bound: adding terms (nested spaces) never raises a frequency, to the
    # rounding of the two eigensolves compared (eps cond(M) each: 2e-12 .. 4e-9 here)
    assert np.all(np.diff(lam, axis=0) <= (tol[1:] + tol[:-1])[:, None] * lam[1:])
    np.testing.assert_allclose(lam[-1], LEISSA, rtol=0.01)
    # converged values sit slightly below Leissa's (his series is an upper bound too)
    assert np.all(lam[-1] < LEISSA)


def test_mass_normalized_modes(square):
    omega, modes = natural_modes(square.ritz.K, square.ritz.M)
    # M-orthonormal to eps cond(M) (the Cholesky-reduced eigenproblem; 1e-11 here)
    np.testing.assert_allclose(
        modes.T @ square.ritz.M @ modes, np.eye(modes.shape[1]), rtol=0, atol=solved(square.ritz.M)
    )
    assert np.all(np.diff(omega) > 0)


@pytest.mark.parametrize("n_modes", [5, 0])
def test_reduced_model_modal_mass_is_identity(square, n_modes):
    """ReducedModel uses M = I in its state-space matrices: reduce() must give
    mass-normalized modes."""
    model = reduce(square, n_modes)
    # as test_mass_normalized_modes: eps cond(M) of the Ritz mass matrix
    np.testing.assert_allclose(model.ops.M, np.eye(model.n), rtol=0, atol=solved(square.ritz.M))


@pytest.mark.parametrize("n_modes", [26, -1, 2.5])
def test_reduce_rejects_n_modes_outside_the_ritz_basis(square, n_modes):
    from hsvcs.model.limits import RangeError

    # square: 5 x 5 Ritz terms, so 0 (all) .. 25 modes
    with pytest.raises(RangeError, match=r"^n_modes = .* \[0, 25\] \(integers\)"):
        reduce(square, n_modes)


@pytest.mark.parametrize("name", ["square", "validation_r050_sweep_10", "taper_075_sweep_5"])
def test_matrices_converge_with_quadrature(name):
    # the default points integrate the polynomial integrands exactly: more points
    # change nothing beyond round-off, on tapered and swept plates too
    from hsvcs.model.config import load_config

    cfg = load_config(name)
    a, b = build_surface(cfg), build_surface(cfg, points=(40, 20))
    # M and K: sums over n points of terms whose absolute sum is at most
    # sqrt(M_ii M_jj) <= max |M| (Cauchy-Schwarz), so n eps max |M| for each rule; KT1
    # also solves the stress system once per rule: eps cond(A) each (test_chordwise_stiffness)
    n = a.rule.weight.size + b.rule.weight.size
    m_, d = cfg.material, cfg.discretization
    stress = sum(
        solved(
            compliance_matrix(
                stress_basis(s.planform, d.stress_terms, s.rule.x, s.rule.y),
                s.rule,
                m_.youngs_modulus,
                m_.poisson_ratio,
            )
        )
        for s in (a, b)
    )
    for m in ("M", "K", "KT1"):
        x, y = getattr(a.ritz, m), getattr(b.ritz, m)
        bound = rounding(n) + (stress if m == "KT1" else 0.0)
        assert np.abs(x - y).max() <= bound * np.abs(y).max(), m


def test_square_plate_mode_symmetry(square):
    # Unswept rectangle: modes are symmetric (bending) or antisymmetric (torsion)
    # about mid-chord; mode 1 is first bending, mode 2 first torsion.
    from hsvcs.analysis.plots import mode_grid

    _, _, phi = mode_grid(square, 21)
    _, vec = natural_modes(square.ritz.K, square.ritz.M, 3)
    w = np.tensordot(vec.T, phi, 1)  # (mode, x, y); y reversed = mirror about mid-chord
    mirror = w[:, :, ::-1]
    scale = np.abs(w).max(axis=(1, 2))
    assert np.abs(w[0] - mirror[0]).max() < 1e-8 * scale[0]
    assert np.abs(w[1] + mirror[1]).max() < 1e-8 * scale[1]
    assert np.abs(w[2] - mirror[2]).max() < 1e-8 * scale[2]


def test_plot_modes_writes_png(tmp_path, square):
    from hsvcs.analysis.plots import plot_modes

    out = plot_modes(square, tmp_path / "m.png", (0.0, 100.0), 2)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
