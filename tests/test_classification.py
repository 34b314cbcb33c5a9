"""Instabilities classified (issue 18): coalescence flutter, divergence, single-mode
aerodynamic-damping instability; the reported point is never a single-mode root."""

from __future__ import annotations

import numpy as np
import pytest

from hsvcs.analysis.boundary import PlateFlutterSystem, flutter_point, negative_weight_mach
from hsvcs.analysis.flutter import CallableSystem, classify_root, find_instability
from hsvcs.model.config import from_mapping
from hsvcs.model.system import load_model

# issue 18's design with classical piston theory (its single-mode rear-face roots are
# classical second order's; local piston theory has none)
DESIGN = {
    "planform": {"taper": 0.5, "sweep": 0.3, "plate_thickness": 0.05},
    "aerodynamics": {"theory": "classical"},
}


def test_negative_weight_mach_closed_form():
    """Order 2: f = 1 + (gamma + 1)/2 M s < 0 on the rear face above 2 / ((gamma + 1) tau_w);
    orders 1 and 3 stay positive (order 3: discriminant k1^2 - 2 k1 < 0)."""
    m = load_model("square")
    assert negative_weight_mach(m) == pytest.approx(2 / (2.4 * 0.0336), rel=1e-15)
    assert negative_weight_mach(load_model("square", piston_order=1)) is None
    assert negative_weight_mach(load_model("square", piston_order=3)) is None


def test_two_dof_closed_forms():
    """Hand-built systems: a negatively damped oscillator weakly coupled to a second is
    single-mode; a circulatory (follower) coupling of two undamped modes is coalescence;
    a negative stiffness is divergence."""
    w1, w2 = 10.0, 30.0

    def A(c1, k12, k21, k1=w1**2):
        K = np.array([[k1, k12], [k21, w2**2]])
        C = np.diag([c1, 1.0])
        return np.block([[np.zeros((2, 2)), np.eye(2)], [-K, -C]])

    def critical(a):
        lam, V = np.linalg.eig(a)
        i = int(np.argmax(lam.real + 1e-12 * lam.imag))
        return classify_root(a, lam[i], V[:, i])

    single = critical(A(-0.1, 1.0, 1.0))
    assert single.label == "single_mode" and single.mode == 0 and single.own_damping == -0.1
    coal = critical(A(1.0, 400.0, -400.0))  # equal damping, skew stiffness: merged pair
    assert coal.label == "coalescence"
    assert critical(A(1.0, 0.0, 0.0, k1=-4.0)).label == "divergence"


def test_single_mode_branch_crosses_where_its_own_damping_vanishes():
    """Independent path: a branch listed apart is the mode's own damping, so it crosses
    near the zero of that mode's diagonal modal damping c_kk(M), which is affine in M at a
    fixed altitude (order 2); and above the negative-weight Mach."""
    m = load_model(from_mapping(DESIGN), n_modes=15)
    p = flutter_point(m, 0.0)
    assert p.instability == "coalescence" and p.dominant_modes[:2] == [1, 0]
    (r,) = p.outside_theory
    k = r.classification.mode
    sys_ = PlateFlutterSystem(m, 0.0)
    c = [-sys_.state_matrices(np.array([x]))[0][m.n + k, m.n + k] for x in (20.0, 80.0)]
    zero = 20.0 + 60.0 * c[0] / (c[0] - c[1])
    assert r.mach == pytest.approx(zero, rel=0.05) and r.mach < zero
    assert r.mach > negative_weight_mach(m)
    assert r.classification.share > 0.99


def test_order_1_has_no_single_mode_branch():
    """First-order piston theory has f = 1 > 0: every mode's own aerodynamic damping is
    positive at every Mach, so nothing is single-mode, even with the full basis."""
    m = load_model(from_mapping(DESIGN), n_modes=0, piston_order=1)
    sys_ = PlateFlutterSystem(m, 0.0)
    A = sys_.state_matrices(np.linspace(2.0, 100.0, 25))
    assert np.all(-np.diagonal(A, axis1=1, axis2=2)[:, m.n :] > 0)
    p = flutter_point(m, 0.0, skip_single_mode=False)
    assert p.instability in ("coalescence", "divergence", "stable") and not p.outside_theory


def test_skip_continues_past_single_mode_roots_generic():
    """find_instability(skip_single_mode=True) on a callable family: a mode whose own
    damping c(M) = 1 - M / 10 vanishes at M = 10 is skipped; the coalescence of two other
    modes (skew stiffness g M, merging at M = M_c) is reported."""

    def fam(ms):
        out = []
        for M in ms:
            K = np.diag([100.0, 400.0, 2500.0])
            K[0, 1], K[1, 0] = 9.0 * M, -9.0 * M
            C = np.diag([0.5, 0.5, 1.0 - M / 10.0])
            out.append(np.block([[np.zeros((3, 3)), np.eye(3)], [-K, -C]]))
        return np.array(out)

    sys_ = CallableSystem(fam)
    plain = find_instability(sys_, 1.0, 60.0, n_grid=60)
    assert plain.instability == "single_mode" and plain.mach == pytest.approx(10.0, rel=1e-4)
    res = find_instability(sys_, 1.0, 60.0, n_grid=60, skip_single_mode=True)
    assert res.instability == "coalescence" and res.mach > 10.0
    assert [r.mach for r in res.skipped] == [pytest.approx(10.0, rel=1e-4)]
    # closed form of the coalescence: with equal damping c the 2-dof block has
    # lambda^2 + c lambda + mu = 0 for the eigenvalues mu = a +- i b of its stiffness,
    # a = (w1^2 + w2^2)/2, b = sqrt((g M)^2 - ((w2^2 - w1^2)/2)^2); lambda = i w needs
    # w^2 = a and c w = b, i.e. (g M)^2 = 150^2 + c^2 a
    a, c, g = 250.0, 0.5, 9.0
    m_c = np.sqrt(150.0**2 + c * c * a) / g
    assert res.mach == pytest.approx(m_c, rel=1e-4)
    assert res.frequency_hz == pytest.approx(np.sqrt(a) / (2 * np.pi), rel=1e-3)
