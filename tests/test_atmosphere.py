"""Standard atmosphere and flight condition, against published ISA values.

References
----------
* ISO 2533:1975 / ICAO layer definitions (geopotential altitude H): sea level
  288.15 K, 101325 Pa, 1.225 kg/m^3, 340.294 m/s; tropopause H = 11 km:
  216.65 K, 22632.06 Pa; H = 20 km: 216.65 K, 5474.89 Pa; lapse rates
  -6.5 K/km (0-11 km), 0 (11-20 km), +1 K/km (20-32 km);
  g0 = 9.80665 m/s^2, R = 287.05287 J/(kg K), Earth radius 6356.766 km.
* U.S. Standard Atmosphere 1976, Table I (geometric altitude Z):
  Z = 11 km: 216.774 K, 2.2700e4 Pa, 0.36480 kg/m^3;
  Z = 25 km: 221.552 K, 2.5492e3 Pa, 4.0084e-2 kg/m^3;
  Z = 26 km: 222.544 K, 2.1883e3 Pa, 3.4257e-2 kg/m^3.
"""

import math

import numpy as np
import pytest

from hsvcs.model.atmosphere import (
    FT_TO_M,
    THESIS_ALTITUDE_M,
    FlightCondition,
    standard_atmosphere,
)
from tolerance import rounding

R0 = 6356766.0  # m, US76 effective Earth radius
G0 = 9.80665
R_AIR = 287.05287


def geometric(H):
    """Geometric altitude [m] for a geopotential altitude H [m]."""
    return R0 * H / (R0 - H)


def geopotential(Z):
    return R0 * Z / (R0 + Z)


def isa_closed_form(Z):
    """Independent hydrostatic ISA (layers 0-32 km) from the ISO layer table."""
    H = geopotential(Z)
    layers = [
        (0.0, 288.15, 101325.0, -6.5e-3),
        (11000.0, 216.65, 22632.06, 0.0),
        (20000.0, 216.65, 5474.89, 1.0e-3),
    ]
    Hb, Tb, pb, L = [lay for lay in layers if lay[0] <= H][-1]
    T = Tb + L * (H - Hb)
    if L == 0.0:
        p = pb * math.exp(-G0 * (H - Hb) / (R_AIR * Tb))
    else:
        p = pb * (T / Tb) ** (-G0 / (R_AIR * L))
    rho = p / (R_AIR * T)
    a = math.sqrt(1.4 * R_AIR * T)
    return p, rho, a, T


def test_thesis_altitude_in_metres():
    """85,000 ft with the international foot, 12 inches of 2.54 cm (ISO 31 / NIST)."""
    # two different orders of correctly rounded products: each rounding is at most eps / 2
    assert THESIS_ALTITUDE_M == pytest.approx(85000 * 12 * 0.0254, rel=rounding(3))
    assert FT_TO_M == pytest.approx(12 * 0.0254, rel=rounding(2))


def test_altitude_limits_are_the_standard_atmosphere_range():
    """hsvcs.model.limits.ALTITUDE (which the FMU copy carries without ambiance) is the range
    ambiance implements (ISO 2533 up to 81 km)."""
    from ambiance import CONST

    from hsvcs.model.limits import ALTITUDE

    assert (ALTITUDE.lo, ALTITUDE.hi) == (CONST.h_min, CONST.h_max)
    with pytest.raises(ValueError, match=r"altitude_m = 90000\.0 is outside"):
        standard_atmosphere(90000.0)


def test_sea_level():
    p, rho, a, T = standard_atmosphere(0.0)
    assert isinstance(p, float)
    assert p == pytest.approx(101325.0, rel=1e-6)
    assert rho == pytest.approx(1.225, rel=1e-4)
    assert a == pytest.approx(340.29, abs=0.01)
    assert T == pytest.approx(288.15, abs=1e-6)


def test_tropopause_geopotential_11km():
    p, rho, a, T = standard_atmosphere(geometric(11000.0))
    assert T == pytest.approx(216.65, abs=1e-3)
    assert p == pytest.approx(22632.06, rel=1e-4)


@pytest.mark.parametrize(
    "Z, T_ref, p_ref, rho_ref",
    [
        (11000.0, 216.774, 2.2700e4, 0.36480),
        (25000.0, 221.552, 2.5492e3, 4.0084e-2),
        (26000.0, 222.544, 2.1883e3, 3.4257e-2),
    ],
)
def test_us76_table(Z, T_ref, p_ref, rho_ref):
    p, rho, a, T = standard_atmosphere(Z)
    assert T == pytest.approx(T_ref, abs=2e-3)
    assert p == pytest.approx(p_ref, rel=5e-4)
    assert rho == pytest.approx(rho_ref, rel=5e-4)


def test_thesis_altitude_against_hydrostatics():
    p, rho, a, T = standard_atmosphere(THESIS_ALTITUDE_M)
    p_ref, rho_ref, a_ref, T_ref = isa_closed_form(THESIS_ALTITUDE_M)
    assert p == pytest.approx(p_ref, rel=1e-3)
    assert rho == pytest.approx(rho_ref, rel=1e-3)
    assert a == pytest.approx(a_ref, rel=1e-4)
    assert T == pytest.approx(T_ref, abs=1e-2)
    # between the US76 table rows at 25 and 26 km, order 2.2e3 Pa
    assert 2.1883e3 < p < 2.5492e3
    assert p == pytest.approx(2.22e3, rel=0.01)


def test_vectorized_matches_closed_form():
    Z = np.array([0.0, 5000.0, 15000.0, 25908.0, 31000.0])
    p, rho, a, T = standard_atmosphere(Z)
    assert p.shape == Z.shape
    for i, z in enumerate(Z):
        ref = isa_closed_form(z)
        np.testing.assert_allclose([p[i], rho[i], a[i], T[i]], ref, rtol=1e-3)
    p2, *_ = standard_atmosphere(Z.reshape(5, 1))
    assert p2.shape == (5, 1)


@pytest.mark.parametrize("bad", [-6000.0, 82000.0, float("nan")])
def test_altitude_out_of_range(bad):
    with pytest.raises(ValueError, match="altitude_m"):
        standard_atmosphere(bad)
    with pytest.raises(ValueError, match="altitude_m"):
        standard_atmosphere(np.array([0.0, bad]))


def test_flight_condition_at_altitude():
    fc = FlightCondition.at_altitude(10.0, THESIS_ALTITUDE_M)
    p, rho, a, _ = standard_atmosphere(THESIS_ALTITUDE_M)
    assert fc.q_inf == pytest.approx(0.5 * 1.4 * p * 100.0, rel=1e-6)
    assert fc.q_inf == pytest.approx(0.5 * rho * (10.0 * a) ** 2, rel=1e-6)
    assert fc.velocity == pytest.approx(10.0 * a)
    assert fc.p_inf == pytest.approx(p, rel=1e-6)
    assert fc.altitude_m == THESIS_ALTITUDE_M


def test_flight_condition_from_state():
    # sea level: any two of (p, rho, a) define the third
    fc = FlightCondition.from_state(2.0, p_inf=101325.0, rho_inf=1.225)
    assert fc.a_inf == pytest.approx(340.29, abs=0.02)
    fc2 = FlightCondition.from_state(2.0, rho_inf=1.225, a_inf=fc.a_inf)
    # q from (p, rho) and from (rho, a = sqrt(gamma p / rho)): under ten roundings each
    assert fc2.q_inf == pytest.approx(fc.q_inf, rel=rounding(16))
    fc3 = FlightCondition.from_state(2.0, p_inf=101325.0, rho_inf=1.225, a_inf=340.294)
    assert fc3.q_inf == pytest.approx(0.5 * 1.4 * 101325.0 * 4.0, rel=1e-3)
    with pytest.raises(ValueError, match="inconsistent"):
        FlightCondition.from_state(2.0, p_inf=101325.0, rho_inf=1.225, a_inf=300.0)
    with pytest.raises(ValueError, match="at least two"):
        FlightCondition.from_state(2.0, p_inf=101325.0)


@pytest.mark.parametrize("mach", [0.0, -1.0, float("inf")])
def test_flight_condition_bad_mach(mach):
    with pytest.raises(ValueError, match="mach"):
        FlightCondition.at_altitude(mach, 0.0)
    with pytest.raises(ValueError, match="mach"):
        FlightCondition.from_state(mach, rho_inf=1.0, a_inf=300.0)


def test_flight_condition_inconsistent_q():
    with pytest.raises(ValueError, match="q_inf"):
        FlightCondition(mach=2.0, q_inf=1.0, a_inf=300.0, rho_inf=1.0)
