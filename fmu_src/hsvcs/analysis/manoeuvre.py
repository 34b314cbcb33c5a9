"""Prescribed rigid-body manoeuvres and flight trajectories (inputs of the model).

A :class:`Manoeuvre` gives, at any time t [s], the FMU's inputs with mutually
consistent derivatives: pitch ``alpha = alpha_0 + A sin(2 pi f t)`` [rad] and
plunge ``h = H sin(2 pi f_h t)`` [m, down positive] with their exact first and
second derivatives, Mach and altitude ramping linearly (q_inf, a_inf from the
standard atmosphere), and the heating T_ref ramping linearly [K].

``thesis_fig15()`` is the scenario of the thesis' Figs. 14-15: Mach 12 at
85,000 ft for 20 s with heating from 0 to 300 degF (166.7 K).  The thesis'
own input histories are not mutually consistent (their amplitudes do not
match one harmonic), so the amplitudes here are our choice and stated.
"""

from __future__ import annotations

import math
from bisect import bisect_right
from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np

from ..model.atmosphere import THESIS_ALTITUDE_M, standard_atmosphere
from ..model.units import degf_to_k

SIGNALS = (
    "alpha",
    "alpha_dot",
    "alpha_ddot",
    "h_dot",
    "h_ddot",
    "mach",
    "q_inf",
    "a_inf",
    "delta_T",
)
UNITS = ("rad", "rad/s", "rad/s2", "m/s", "m/s2", "1", "Pa", "m/s", "K")


@dataclass(frozen=True)
class Manoeuvre:
    """Pitch/plunge harmonics on a linear Mach, altitude and heating ramp (SI)."""

    duration: float = 20.0  # s, length of the ramps (held constant afterwards)
    alpha_mean: float = 0.0  # rad
    alpha_amplitude: float = math.radians(2.0)  # rad
    alpha_frequency: float = 0.5  # Hz
    plunge_amplitude: float = 0.5  # m
    plunge_frequency: float = 0.25  # Hz
    mach_start: float = 12.0
    mach_end: float = 12.0
    altitude_start: float = THESIS_ALTITUDE_M  # m
    altitude_end: float = THESIS_ALTITUDE_M  # m
    t_ref_start: float = 0.0  # K
    t_ref_end: float = degf_to_k(300.0)  # K (300 degF)
    gamma: float = 1.4

    @cached_property
    def _atmosphere(self):
        """log p and a against altitude along the ramp: the standard atmosphere sampled
        once (cubic splines through 257 points; the library is slow per call)."""
        from scipy.interpolate import CubicSpline

        lo, hi = sorted((self.altitude_start, self.altitude_end))
        h = np.linspace(lo, hi, 257) if hi > lo else np.array([lo])
        p, _, a, _ = standard_atmosphere(h)
        if h.size == 1:
            return lambda x: (np.full_like(x, p[0]), np.full_like(x, a[0]))
        lp, sa = CubicSpline(h, np.log(p)), CubicSpline(h, a)
        return lambda x: (np.exp(lp(x)), sa(x))

    @cached_property
    def _scalar_atmosphere(self) -> Callable[[float], tuple[float, float]]:
        """:attr:`_atmosphere` at one altitude [m] in plain floats: the same splines'
        coefficients (scipy's PPoly: interval x_i <= h < x_i+1, the last one at the end,
        sum_k c_k (h - x_i)^k in ascending powers), read once; (p [Pa], a [m/s])."""
        from scipy.interpolate import CubicSpline

        lo, hi = sorted((self.altitude_start, self.altitude_end))
        h = np.linspace(lo, hi, 257) if hi > lo else np.array([lo])
        p, _, a, _ = standard_atmosphere(h)
        if h.size == 1:
            const = (float(p[0]), float(a[0]))
            return lambda x: const
        knots = h.tolist()
        last = len(knots) - 2
        # per interval: the coefficients of the ascending powers (PPoly's c[::-1, i])
        lp = [tuple(c) for c in CubicSpline(h, np.log(p)).c[::-1].T.tolist()]
        sa = [tuple(c) for c in CubicSpline(h, a).c[::-1].T.tolist()]
        exp = math.exp

        def poly(c: tuple[float, ...], s: float) -> float:
            res, z = 0.0, 1.0
            for ck in c[:-1]:
                res += ck * z
                z *= s
            return res + c[-1] * z

        def at(x: float) -> tuple[float, float]:
            i = min(max(bisect_right(knots, x) - 1, 0), last)
            s = x - knots[i]
            return exp(poly(lp[i], s)), poly(sa[i], s)

        return at

    def _ramp(self, t: Any, a: float, b: float, clip: Callable[..., Any] = np.clip) -> Any:
        s = clip(t / self.duration, 0.0, 1.0)
        return a + (b - a) * s

    def _signals(
        self,
        t: Any,
        sin: Callable[[Any], Any],
        cos: Callable[[Any], Any],
        atmosphere: Callable[[Any], tuple[Any, Any]],
        clip: Callable[..., Any],
    ) -> tuple[Any, ...]:
        """The nine signals at t (SIGNALS order), of arrays (numpy's functions) or of one
        float (math's): the one formula of both paths."""
        wa = 2 * math.pi * self.alpha_frequency
        wh = 2 * math.pi * self.plunge_frequency
        A, H = self.alpha_amplitude, self.plunge_amplitude
        mach = self._ramp(t, self.mach_start, self.mach_end, clip)
        alt = self._ramp(t, self.altitude_start, self.altitude_end, clip)
        p, a = atmosphere(alt)
        sa, sh = sin(wa * t), sin(wh * t)
        return (
            self.alpha_mean + A * sa,
            A * wa * cos(wa * t),
            -A * wa * wa * sa,
            H * wh * cos(wh * t),
            -H * wh * wh * sh,
            mach,
            0.5 * self.gamma * p * mach**2,
            a,
            self._ramp(t, self.t_ref_start, self.t_ref_end, clip),
        )

    def inputs(self, t: float | np.ndarray) -> dict[str, np.ndarray]:
        """All nine input signals at time(s) t [s], keyed as in SIGNALS."""
        t = np.asarray(t, dtype=float)
        v = self._signals(t, np.sin, np.cos, self._atmosphere, np.clip)
        out = dict(zip(SIGNALS, v, strict=True))
        out["q_inf"] = np.asarray(out["q_inf"])
        out["a_inf"] = np.asarray(out["a_inf"]) * np.ones_like(t)
        return out

    def scalar_inputs(self, t: float) -> tuple[float, ...]:
        """:meth:`inputs` at one time t [s] as floats in SIGNALS order, without numpy or
        scipy calls (a co-simulation step: VehicleTrajectory); the same formula, equal to
        :meth:`inputs` up to the rounding of math's sin, cos, exp against numpy's."""
        return self._signals(float(t), math.sin, math.cos, self._scalar_atmosphere, _clip)

    def rigid_inputs(self, t: float | np.ndarray) -> np.ndarray:
        """u = [alpha, alpha_dot, alpha_ddot, h_dot, h_ddot] at t, shape (..., 5)."""
        s = self.inputs(t)
        return np.stack([s[k] for k in SIGNALS[:5]], axis=-1)


def _clip(v: float, lo: float, hi: float) -> float:
    """np.clip of one float."""
    return lo if v < lo else hi if v > hi else v


def thesis_fig15() -> Manoeuvre:
    """Thesis Figs. 14-15: Mach 12, 85,000 ft, 20 s, heating 0 -> 300 degF."""
    return Manoeuvre()


def ascent() -> Manoeuvre:
    """A vehicle-level example: climb from 22 km at Mach 8 to 85,000 ft at Mach 12 in
    20 s while the surface heats to 150 K, with the same pitch/plunge harmonics."""
    return Manoeuvre(mach_start=8.0, altitude_start=22000.0, t_ref_end=150.0)
