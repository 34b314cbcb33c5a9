"""Shock-expansion edge flow on the double wedge (docs/model.md §13) against NACA
Report 1135 (Ames Research Staff, 1953, "Equations, tables, and charts for
compressible flow") and independent closed forms."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hsvcs.model.atmosphere import THESIS_ALTITUDE_M, standard_atmosphere
from hsvcs.model.edgeflow import (
    GAMMA,
    DetachedShockError,
    face_states,
    free_stream,
    inverse_prandtl_meyer,
    max_deflection,
    oblique_shock,
    prandtl_meyer,
)
from tolerance import rounding

G = GAMMA

# NACA Report 1135, Table II (supersonic flow, gamma = 1.4), column nu [deg]
NACA_1135_TABLE_II_NU = {
    1.5: 11.905,
    2.0: 26.380,
    2.5: 39.124,
    3.0: 49.757,
    4.0: 65.785,
    5.0: 76.920,
}


@pytest.mark.parametrize(("mach", "nu_deg"), sorted(NACA_1135_TABLE_II_NU.items()))
def test_prandtl_meyer_against_naca_1135_table(mach, nu_deg):
    assert math.degrees(prandtl_meyer(mach)) == pytest.approx(nu_deg, abs=6e-4)
    assert inverse_prandtl_meyer(math.radians(nu_deg)) == pytest.approx(mach, rel=2e-5)


def _naca_cubic_weak_beta(mach: float, delta: float) -> float:
    """Weak shock angle [rad] from the cubic in sin^2(beta) of NACA 1135
    (sin^6 + b sin^4 + c sin^2 + d = 0; the middle root is the weak shock)."""
    m2, sd2 = mach * mach, math.sin(delta) ** 2
    b = -(m2 + 2.0) / m2 - G * sd2
    c = (2.0 * m2 + 1.0) / m2**2 + ((G + 1.0) ** 2 / 4.0 + (G - 1.0) / m2) * sd2
    d = -(math.cos(delta) ** 2) / m2**2
    roots = np.sort(np.roots([1.0, b, c, d]).real)
    return math.asin(math.sqrt(roots[1]))


def _naca_ratios(mach: float, beta: float) -> tuple[float, float, float]:
    """p2/p1, T2/T1 and M2 from M1 sin(beta) only (NACA 1135 oblique-shock relations;
    M2 without the deflection angle)."""
    s = (mach * math.sin(beta)) ** 2
    p = (2.0 * G * s - (G - 1.0)) / (G + 1.0)
    t = (2.0 * G * s - (G - 1.0)) * ((G - 1.0) * s + 2.0) / ((G + 1.0) ** 2 * s)
    m2sq = ((G + 1.0) ** 2 * mach**4 * s / mach**2 - 4.0 * (s - 1.0) * (G * s + 1.0)) / (
        (2.0 * G * s - (G - 1.0)) * ((G - 1.0) * s + 2.0)
    )
    return p, t, math.sqrt(m2sq)


@pytest.mark.parametrize(
    ("mach", "delta_deg"),
    [(1.5, 5.0), (2.0, 10.0), (3.0, 20.0), (5.0, 15.0), (8.0, 5.0), (12.0, 1.925), (20.0, 30.0)],
)
def test_oblique_shock_against_naca_1135_cubic(mach, delta_deg):
    delta = math.radians(delta_deg)
    beta, p, t, m2 = oblique_shock(mach, delta)
    ref_beta = _naca_cubic_weak_beta(mach, delta)
    ref_p, ref_t, ref_m2 = _naca_ratios(mach, ref_beta)
    assert beta == pytest.approx(ref_beta, rel=1e-9)
    assert (p, t, m2) == pytest.approx((ref_p, ref_t, ref_m2), rel=1e-9)


def test_oblique_shock_chart_value_mach_2_ten_degrees():
    # NACA 1135 Charts 1-2 / every oblique-shock table: M1 = 2, delta = 10 deg ->
    # beta = 39.31 deg, p2/p1 = 1.707, M2 = 1.641
    beta, p, _, m2 = oblique_shock(2.0, math.radians(10.0))
    assert math.degrees(beta) == pytest.approx(39.31, abs=0.01)
    assert p == pytest.approx(1.707, abs=1e-3)
    assert m2 == pytest.approx(1.641, abs=1e-3)


# maximum deflection of an attached shock, gamma = 1.4 [deg] (Bar-Meir, Fundamentals of
# Compressible Fluid Mechanics, table "Maximum values of oblique shock"; NACA 1135 Chart 2)
MAX_DEFLECTION_DEG = {2.0: 22.9735, 3.0: 34.0734, 5.0: 41.1177, 10.0: 44.4290}


@pytest.mark.parametrize(("mach", "dmax"), sorted(MAX_DEFLECTION_DEG.items()))
def test_detachment_limit(mach, dmax):
    assert math.degrees(max_deflection(mach)) == pytest.approx(dmax, abs=2e-4)
    oblique_shock(mach, math.radians(dmax - 0.01))  # attached
    with pytest.raises(DetachedShockError, match=r"detaches.*Mach"):
        oblique_shock(mach, math.radians(dmax + 0.01))


def test_face_states_detached_shock_names_the_condition():
    with pytest.raises(DetachedShockError, match=r"deflection of 25 deg at Mach 2"):
        face_states(2.0, 5e4, 300.0, math.radians(25.0) - math.atan(0.0336), 0.0336)


def test_free_stream_from_fmu_inputs_is_the_atmosphere():
    p, rho, a, _ = standard_atmosphere(THESIS_ALTITUDE_M)
    mach = 12.0
    fs = free_stream(mach, 0.5 * G * float(p) * mach**2, float(a))
    # p = 2 q / (gamma M^2) of q = gamma p M^2 / 2: a few roundings each way
    assert fs.pressure == pytest.approx(float(p), rel=rounding(8))
    assert fs.density == pytest.approx(float(rho), rel=1e-4)  # ambiance's R differs by 1e-5
    assert fs.velocity == pytest.approx(mach * float(a), rel=rounding(2))


def test_double_wedge_faces():
    tau, mach, a = 0.0336, 12.0, 300.0
    theta = math.atan(tau)
    uf, ur, lf, lr = face_states(mach, 1e5, a, 0.0, tau)
    assert (uf, ur) == (lf, lr)  # symmetric at alpha = 0
    # rear faces: Prandtl-Meyer by 2 theta, isentropic from the front state
    assert prandtl_meyer(ur.mach) == pytest.approx(prandtl_meyer(uf.mach) + 2 * theta, rel=1e-12)
    t0 = lambda s: s.temperature * (1 + 0.2 * s.mach**2)
    assert t0(ur) == pytest.approx(t0(uf), rel=1e-12)
    assert ur.pressure / uf.pressure == pytest.approx(
        (ur.temperature / uf.temperature) ** (G / (G - 1)), rel=1e-12
    )
    # alpha = theta: the upper front face is parallel to the free stream
    inf = free_stream(mach, 1e5, a)
    uf, ur, lf, _ = face_states(mach, 1e5, a, theta, tau)
    assert (uf.mach, uf.pressure, uf.temperature) == pytest.approx(
        (inf.mach, inf.pressure, inf.temperature), rel=1e-12
    )
    assert lf.pressure / inf.pressure == pytest.approx(oblique_shock(mach, 2 * theta)[1], rel=1e-12)
    # nose up beyond theta: the upper front face expands
    uf, *_ = face_states(mach, 1e5, a, 2 * theta, tau)
    assert uf.mach > mach and uf.pressure < inf.pressure


@pytest.mark.parametrize("mach", [1.05, 1.5, 2.0, 3.0, 5.0, 8.0, 12.0, 20.0, 30.0])
def test_weak_shock_angle_is_the_root_to_rounding(mach):
    # the weak root satisfies the theta-beta-M relation, written independently as
    # tan(delta) = 2 cot(beta) (M^2 sin^2 beta - 1) / (M^2 (gamma + cos 2 beta) + 2),
    # from a tiny deflection to close to detachment
    dmax = max_deflection(mach)
    for frac in (1e-6, 1e-3, 0.1, 0.5, 0.9, 0.999):
        delta = frac * dmax
        beta = oblique_shock(mach, delta)[0]
        assert math.asin(1 / mach) < beta < math.pi / 2
        m2 = (mach * math.sin(beta)) ** 2
        tan_delta = 2 / math.tan(beta) * (m2 - 1) / (mach**2 * (G + math.cos(2 * beta)) + 2)
        # this form cancels in M^2 sin^2 beta - 1 at small deflections: its relative
        # rounding is eps m2 / |m2 - 1| (plus a few roundings)
        rel = rounding(16) * (1.0 + m2 / abs(m2 - 1.0))
        assert math.atan(tan_delta) == pytest.approx(delta, rel=rel, abs=0)


def test_inverse_prandtl_meyer_is_the_root_to_rounding():
    nu_max = 0.5 * math.pi * (math.sqrt((G + 1) / (G - 1)) - 1)
    for nu in np.r_[1e-9, 1e-6, 1e-3, np.linspace(0.01, 0.95, 30) * nu_max]:
        mach = inverse_prandtl_meyer(nu)
        # nu ~ (M - 1)^(3/2) near M = 1: an error dM of the root (an ulp of M, or brentq's
        # xtol = 1e-14) moves nu by 1.5 dM / (M - 1) relative
        dm = max(rounding(2) * mach, 1e-14)
        rel = rounding(16) + 1.5 * dm / (mach - 1.0)
        assert prandtl_meyer(mach) == pytest.approx(nu, rel=rel, abs=0)
