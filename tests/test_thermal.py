"""Thermal stresses, geometric stiffness and buckling (docs/model.md §5)."""

from __future__ import annotations

import numpy as np
import pytest

from hsvcs.model.basis import stress_basis
from hsvcs.model.config import SurfaceConfig
from hsvcs.model.structure import frequencies_hz
from hsvcs.model.surface import build_surface
from hsvcs.model.thermal import stresses
from tolerance import rounding


def test_kt1_symmetric(square):
    kt = square.ritz.KT1
    # KT1_ij and KT1_ji are the same sum of n products in another order: n eps (summed)
    assert np.abs(kt - kt.T).max() <= rounding(square.rule.weight.size) * np.abs(kt).max()


@pytest.mark.parametrize("name", ["square", "taper_075_sweep_5", "validation_r050_sweep_10"])
def test_edge_heating_lowers_frequencies_monotonically(name, surface_of):
    s = surface_of(name)
    tb = s.buckling_t_ref or 1e3
    temps = np.linspace(0.0, 0.98 * tb, 12)
    f = np.array([frequencies_hz(s.ritz.K + t * s.ritz.KT1, s.ritz.M, 2) for t in temps])
    assert np.all(np.diff(f[:, 0]) < 0) and np.all(np.diff(f[:, 1]) < 0)
    # over the thesis range 0-300 degF the first two approach each other
    thesis = temps <= 300 / 1.8
    assert np.all(np.diff(f[thesis, 1] - f[thesis, 0]) < 0)


def _midspan_stress(profile: str, n_f: int = 5):
    cfg = SurfaceConfig().with_overrides(span=6.3, profile=profile, stress_terms=n_f)
    s = build_surface(cfg)
    eta = np.linspace(0.0, 1.0, 401)
    x = np.full_like(eta, 3.15)
    F = stress_basis(s.planform, n_f, x, eta * 3.15)
    scale = cfg.material.youngs_modulus * cfg.material.thermal_expansion  # per K of T_ref
    return cfg, eta, np.array(stresses(F, s.stress_per_k)) / scale


def test_strip_solution_for_chordwise_profile():
    # Long plate (span = 2 chords): away from root and tip, sigma_x is the strip
    # solution -E alpha (dT - chord mean of dT).
    cfg, eta, (sx, _, _) = _midspan_stress("edge")
    dT = cfg.heating.tau_of_eta(eta)
    ref = -(dT - np.trapezoid(dT, eta))
    err = sx - ref
    assert np.sqrt(np.trapezoid(err**2, eta)) < 0.03
    mid = (eta >= 0.1) & (eta <= 0.9)
    assert np.abs(err[mid]).max() < 0.05
    # hot edges in compression, cool middle in tension
    assert sx[0] < 0 and sx[-1] < 0 and sx[200] > 0


def test_uniform_heating_is_stress_free_away_from_root():
    # Free expansion is only restrained at the clamped root: one chord away the
    # stresses are small against the fully restrained E alpha dT (RMS over the chord).
    _, eta, stress = _midspan_stress("uniform")
    rms = np.sqrt(np.trapezoid(stress**2, eta, axis=1))
    assert np.all(rms < 0.03)


def test_buckling_temperature_is_where_stiffness_loses_definiteness(square):
    tb = square.buckling_t_ref
    assert tb is not None and tb > 0
    lam = lambda t: np.linalg.eigvalsh(square.ritz.K + t * square.ritz.KT1).min()
    assert lam(0.999 * tb) > 0 > lam(1.001 * tb)
    # docs/model.md §5: the default profile does not buckle the square plate at 300 degF
    assert tb > 300 / 1.8


def test_heated_basis_convergence_spec_claim(surface_of):
    # docs/model.md §4: at 300 degF the 25-term basis puts the square plate's second
    # frequency about 10% high against a converged basis; refinement lowers it.
    t = 300 / 1.8
    f2 = []
    for n in (5, 7, 9, 11):
        s = surface_of("square", terms=n, stress_terms=n)
        f2.append(frequencies_hz(s.ritz.K + t * s.ritz.KT1, s.ritz.M, 2)[1])
    assert np.all(np.diff(f2) < 0)
    assert 0.05 < f2[0] / f2[-1] - 1 < 0.2
    assert abs(f2[-2] / f2[-1] - 1) < 0.01  # converged
