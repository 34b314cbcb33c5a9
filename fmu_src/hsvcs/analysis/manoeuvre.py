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
from dataclasses import dataclass
from functools import cached_property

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

    def _ramp(self, t: np.ndarray, a: float, b: float) -> np.ndarray:
        s = np.clip(t / self.duration, 0.0, 1.0)
        return a + (b - a) * s

    def inputs(self, t: float | np.ndarray) -> dict[str, np.ndarray]:
        """All nine input signals at time(s) t [s], keyed as in SIGNALS."""
        t = np.asarray(t, dtype=float)
        wa = 2 * math.pi * self.alpha_frequency
        wh = 2 * math.pi * self.plunge_frequency
        A, H = self.alpha_amplitude, self.plunge_amplitude
        mach = self._ramp(t, self.mach_start, self.mach_end)
        alt = self._ramp(t, self.altitude_start, self.altitude_end)
        p, a = self._atmosphere(alt)
        return {
            "alpha": self.alpha_mean + A * np.sin(wa * t),
            "alpha_dot": A * wa * np.cos(wa * t),
            "alpha_ddot": -A * wa * wa * np.sin(wa * t),
            "h_dot": H * wh * np.cos(wh * t),
            "h_ddot": -H * wh * wh * np.sin(wh * t),
            "mach": mach,
            "q_inf": 0.5 * self.gamma * np.asarray(p) * mach**2,
            "a_inf": np.asarray(a) * np.ones_like(t),
            "delta_T": self._ramp(t, self.t_ref_start, self.t_ref_end),
        }

    def rigid_inputs(self, t: float | np.ndarray) -> np.ndarray:
        """u = [alpha, alpha_dot, alpha_ddot, h_dot, h_ddot] at t, shape (..., 5)."""
        s = self.inputs(t)
        return np.stack([s[k] for k in SIGNALS[:5]], axis=-1)


def thesis_fig15() -> Manoeuvre:
    """Thesis Figs. 14-15: Mach 12, 85,000 ft, 20 s, heating 0 -> 300 degF."""
    return Manoeuvre()


def ascent() -> Manoeuvre:
    """A vehicle-level example: climb from 22 km at Mach 8 to 85,000 ft at Mach 12 in
    20 s while the surface heats to 150 K, with the same pitch/plunge harmonics."""
    return Manoeuvre(mach_start=8.0, altitude_start=22000.0, t_ref_end=150.0)
