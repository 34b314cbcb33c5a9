"""Structural damping (issue 18): ``[damping] zeta``, C = diag(2 zeta omega) in modal
coordinates, NASTRAN's g = 2 zeta."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hsvcs.analysis.boundary import flutter_point
from hsvcs.model.config import ConfigError, from_mapping, load_config
from hsvcs.model.system import load_model

EPS = np.finfo(float).eps

# issue 18's design with classical piston theory (its single-mode rear-face roots are
# classical second order's; local piston theory has none)
DESIGN = {
    "planform": {"taper": 0.5, "sweep": 0.3, "plate_thickness": 0.05},
    "aerodynamics": {"theory": "classical"},
}


@pytest.mark.parametrize("zeta", [0.0, 0.01, 0.03])
def test_branch_g_is_minus_two_zeta_at_zero_airspeed(zeta):
    """With no flow each mode is an oscillator q'' + 2 zeta w q' + w^2 q = 0, roots
    -zeta w +- i w sqrt(1 - zeta^2): g = 2 Re / |Im| = -2 zeta / sqrt(1 - zeta^2)."""
    m = load_model("square", zeta=zeta)
    A = m.state_matrix(10.0, 0.0, 300.0, 0.0)
    lam, V = np.linalg.eig(A)
    # Bauer-Fike: |d lambda| <= cond(V) |dA| with the backward error |dA| <= 2n eps |A|
    d_lam = np.linalg.cond(V) * 2 * A.shape[0] * EPS * np.linalg.norm(A, 2)
    up = lam[lam.imag > 0]
    up = up[np.argsort(up.imag)]
    g = 2 * up.real / up.imag
    w = np.abs(m.omega)
    assert np.all(np.abs(g + 2 * zeta / math.sqrt(1 - zeta**2)) <= 4 * d_lam / (w * 0.5))
    assert np.all(np.abs(up.imag - w * math.sqrt(1 - zeta**2)) <= d_lam + 4 * EPS * w)


def test_per_mode_list_and_affine_state_space():
    """A list gives each mode its own ratio; the affine state space (the FMUs') carries it."""
    zeta = [0.01 * (k + 1) for k in range(15)]
    m = load_model("square", zeta=zeta)
    assert m.damping == pytest.approx(2 * np.array(zeta) * m.omega, rel=1e-15)
    ss = m.affine
    n = m.n
    A_aff = ss.AB0[:, : 2 * n] + 50.0 * ss.ABT[:, : 2 * n]
    A = m.state_matrix(1.0, 0.0, 300.0, 50.0)  # no flow: the affine scalars vanish
    assert np.array_equal(A_aff, A)
    assert np.array_equal(np.diag(-A[n:, n:]), m.damping)


def test_config_damping_validation():
    assert load_config("square").damping.zeta == 0.0
    for name in ("taper_075", "taper_085", "taper_075_sweep_5", "validation_r050_sweep_10"):
        cfg = load_config(name)
        assert cfg.damping.zeta == 0.0 and cfg.discretization.n_modes == 15
    with pytest.raises(ConfigError, match=r"damping.zeta = -0.01 .*\[0, 1\)"):
        from_mapping({"damping": {"zeta": -0.01}})
    with pytest.raises(ConfigError, match=r"damping.zeta\[1\] = 1.5"):
        from_mapping({"damping": {"zeta": [0.01, 1.5]}})
    short = from_mapping({"damping": {"zeta": [0.01, 0.02]}, "discretization": {"n_modes": 3}})
    with pytest.raises(ConfigError, match="damping.zeta has 2 values but the model keeps 3"):
        load_model(short)
    assert "thesis" in load_config("square").damping.describe()


def test_damping_delays_the_coalescence_flutter():
    """The square plate's gradual coalescence moves a lot with 1 % damping (the issue's
    independent check: near Mach 74 against 57.8 without), and damping only delays it."""
    machs = [flutter_point(load_model("square", zeta=z), 0.0).mach for z in (0.0, 0.005, 0.01)]
    assert machs[0] == pytest.approx(57.8, abs=0.05)
    assert machs[2] == pytest.approx(74.0, abs=0.5)
    assert machs[0] < machs[1] < machs[2]


def test_damping_removes_the_weak_high_mode_crossings():
    """On the design of issue 18 with the full basis, undamped high modes cross alone
    (single-mode, listed apart) below the coalescence; 0.5 % damping removes them."""
    cfg = from_mapping(DESIGN)
    bare = flutter_point(load_model(cfg, n_modes=0), 0.0)
    assert bare.outside_theory and bare.outside_theory[0].frequency_hz > 300.0
    damped = flutter_point(load_model(cfg, n_modes=0, zeta=0.005), 0.0)
    assert not damped.outside_theory
    assert damped.instability == "coalescence" and damped.mach > bare.mach
