"""International Standard Atmosphere and free-stream flight conditions.

A thin wrapper over the `ambiance` package (ISO 2533:1975 / US Standard
Atmosphere 1976 up to 81 km). Altitudes are *geometric* heights above mean sea
level in metres, as in `ambiance`. All quantities are SI.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from ambiance import Atmosphere

__all__ = [
    "FT_TO_M",
    "THESIS_ALTITUDE_M",
    "ALTITUDE_MIN_M",
    "ALTITUDE_MAX_M",
    "standard_atmosphere",
    "FlightCondition",
]

from .limits import ALTITUDE, MACH_INPUT, Range
from .units import FT_TO_M

THESIS_ALTITUDE_M: float = 85000 * FT_TO_M
"""Flight altitude of the thesis studies, 85,000 ft = 25,908 m (geometric)."""

ALTITUDE_MIN_M: float = float(ALTITUDE.lo)  # type: ignore[arg-type]
"""Lowest geometric altitude the ISA implementation covers [m] (ambiance's h_min, -5004 m)."""

ALTITUDE_MAX_M: float = float(ALTITUDE.hi)  # type: ignore[arg-type]
"""Highest geometric altitude the ISA implementation covers [m] (ambiance's h_max, 81020 m)."""


def _check_altitude(altitude_m: np.ndarray, what: str = "altitude_m") -> None:
    """RangeError naming the first altitude outside :data:`hsvcs.model.limits.ALTITUDE`."""
    flat = np.ravel(altitude_m)
    bad = ~(np.isfinite(flat) & (flat >= ALTITUDE_MIN_M) & (flat <= ALTITUDE_MAX_M))
    if bad.any():
        ALTITUDE.check(what, float(flat[np.argmax(bad)]))


def standard_atmosphere(altitude_m: float | np.ndarray):
    """ISA state at a geometric altitude.

    Parameters
    ----------
    altitude_m : geometric altitude(s) above mean sea level [m], scalar or
        array, within [ALTITUDE_MIN_M, ALTITUDE_MAX_M].

    Returns
    -------
    (p_inf [Pa], rho_inf [kg/m^3], a_inf [m/s], T [K]) -- floats for a scalar
    input, arrays of the input's shape otherwise.
    """
    h = np.asarray(altitude_m, dtype=float)
    _check_altitude(h)
    atm = Atmosphere(h.ravel())
    out = tuple(
        np.asarray(v, dtype=float).reshape(h.shape)
        for v in (atm.pressure, atm.density, atm.speed_of_sound, atm.temperature)
    )
    if h.ndim == 0:
        return tuple(float(v) for v in out)
    return out


_POSITIVE = Range(0.0, None, lo_open=True)


def _positive(name: str, value: float) -> float:
    """``value`` as float; RangeError unless it is a finite number > 0."""
    return float(_POSITIVE.check(name, value))


@dataclass(frozen=True)
class FlightCondition:
    """Free-stream state for piston theory.

    Attributes
    ----------
    mach : free-stream Mach number M [-], >= 1 (:data:`hsvcs.model.limits.MACH_INPUT`).
    q_inf : dynamic pressure rho U^2 / 2 = gamma p M^2 / 2 [Pa].
    a_inf : speed of sound [m/s].
    rho_inf : density [kg/m^3].
    altitude_m : geometric altitude [m] if built from the atmosphere, else None.
    gamma : ratio of specific heats [-].
    """

    mach: float
    q_inf: float
    a_inf: float
    rho_inf: float
    altitude_m: float | None = None
    gamma: float = 1.4

    def __post_init__(self) -> None:
        object.__setattr__(self, "mach", MACH_INPUT.check("mach", self.mach))
        for name in ("q_inf", "a_inf", "rho_inf"):
            object.__setattr__(self, name, _positive(name, getattr(self, name)))
        g = float(self.gamma)
        if not math.isfinite(g) or g <= 1.0:
            raise ValueError(f"gamma must be a finite number > 1, got {self.gamma!r}")
        object.__setattr__(self, "gamma", g)
        q_check = 0.5 * self.rho_inf * (self.mach * self.a_inf) ** 2
        if abs(q_check - self.q_inf) > 1e-9 * q_check:
            raise ValueError(
                f"q_inf = {self.q_inf:g} Pa is inconsistent with rho_inf U^2 / 2 = "
                f"{q_check:g} Pa (U = mach * a_inf); use at_altitude() or from_state()"
            )

    @property
    def velocity(self) -> float:
        """Free-stream speed U = M a_inf [m/s]."""
        return self.mach * self.a_inf

    @property
    def p_inf(self) -> float:
        """Static pressure rho a^2 / gamma [Pa] (perfect gas)."""
        return self.rho_inf * self.a_inf**2 / self.gamma

    @classmethod
    def at_altitude(
        cls, mach: float, altitude_m: float = THESIS_ALTITUDE_M, gamma: float = 1.4
    ) -> FlightCondition:
        """Flight condition at a geometric altitude of the ISA [m].

        q_inf = gamma p_inf M^2 / 2 (equal to rho U^2 / 2 for gamma = 1.4, the
        ISA's own value; for another gamma, rho is kept and a = sqrt(gamma p/rho)).
        """
        mach = MACH_INPUT.check("mach", mach)
        alt = ALTITUDE.check("altitude_m", altitude_m)
        p, rho, a, _ = standard_atmosphere(alt)
        return cls.from_state(mach, p_inf=p, rho_inf=rho, gamma=gamma, altitude_m=alt)

    @classmethod
    def from_state(
        cls,
        mach: float,
        p_inf: float | None = None,
        rho_inf: float | None = None,
        a_inf: float | None = None,
        gamma: float = 1.4,
        altitude_m: float | None = None,
        rtol: float = 1e-3,
    ) -> FlightCondition:
        """Flight condition from explicit free-stream values.

        Give any two of p_inf [Pa], rho_inf [kg/m^3], a_inf [m/s]; the third
        follows from a^2 = gamma p / rho. If all three are given they must
        satisfy that relation to relative tolerance `rtol` (on a^2).
        """
        mach = MACH_INPUT.check("mach", mach)
        given = {
            k: v
            for k, v in (("p_inf", p_inf), ("rho_inf", rho_inf), ("a_inf", a_inf))
            if v is not None
        }
        if len(given) < 2:
            raise ValueError(
                "from_state needs at least two of p_inf, rho_inf, a_inf; "
                f"got {sorted(given) or 'none'}"
            )
        for k, v in given.items():
            _positive(k, v)
        if gamma <= 1.0:
            raise ValueError(f"gamma must be > 1, got {gamma!r}")
        if p_inf is not None and rho_inf is not None and a_inf is not None:
            a2 = gamma * p_inf / rho_inf
            if abs(a_inf**2 - a2) > rtol * a2:
                raise ValueError(
                    f"a_inf = {a_inf:g} m/s is inconsistent with sqrt(gamma p_inf / rho_inf) = "
                    f"{math.sqrt(a2):g} m/s (relative tolerance {rtol:g} on a^2)"
                )
        elif a_inf is None:
            assert p_inf is not None and rho_inf is not None
            a_inf = math.sqrt(gamma * p_inf / rho_inf)
        elif rho_inf is None:
            assert p_inf is not None
            rho_inf = gamma * p_inf / a_inf**2
        else:
            assert p_inf is None
        q = 0.5 * rho_inf * (mach * a_inf) ** 2
        return cls(
            mach=mach, q_inf=q, a_inf=a_inf, rho_inf=rho_inf, altitude_m=altitude_m, gamma=gamma
        )
