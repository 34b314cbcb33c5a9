"""Planform geometry of the tapered, swept plate (docs/model.md §2).

Coordinates: x spanwise from the clamped root (0) to the tip (a); y chordwise,
downstream positive (the free stream flows in +y); z up.  All lengths in m.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .config import PlanformConfig


@dataclass(frozen=True)
class Planform:
    """Trapezoid with root chord c_r, taper r and sweep Lambda at chord fraction f_ref."""

    span: float
    root_chord: float
    taper: float
    sweep: float
    sweep_reference: float

    @classmethod
    def from_config(cls, p: PlanformConfig) -> Planform:
        return cls(p.span, p.root_chord, p.taper, p.sweep, p.sweep_reference)

    @property
    def tip_chord(self) -> float:
        """c_tip = r c_r [m]."""
        return self.taper * self.root_chord

    @property
    def chord_slope(self) -> float:
        """dc/dx [-]."""
        return -self.root_chord * (1.0 - self.taper) / self.span

    @property
    def le_slope(self) -> float:
        """d y_le / dx [-]."""
        return -self.sweep_reference * self.chord_slope + math.tan(self.sweep)

    @property
    def area(self) -> float:
        """Planform area [m^2]."""
        return 0.5 * self.span * self.root_chord * (1.0 + self.taper)

    def chord(self, x: np.ndarray | float) -> np.ndarray:
        """Local chord c(x) [m]."""
        return self.root_chord + self.chord_slope * np.asarray(x, dtype=float)

    def leading_edge(self, x: np.ndarray | float) -> np.ndarray:
        """y_le(x) = f_ref (c_r - c(x)) + x tan(Lambda) [m]."""
        x = np.asarray(x, dtype=float)
        return self.sweep_reference * (self.root_chord - self.chord(x)) + x * math.tan(self.sweep)

    def trailing_edge(self, x: np.ndarray | float) -> np.ndarray:
        """y_te(x) = y_le(x) + c(x) [m]."""
        return self.leading_edge(x) + self.chord(x)

    def chord_fraction(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """eta = (y - y_le(x)) / c(x), 0 at the leading edge, 1 at the trailing edge."""
        return (np.asarray(y) - self.leading_edge(x)) / self.chord(x)

    @property
    def y_range(self) -> tuple[float, float]:
        """Smallest and largest y over the planform [m]."""
        ys = [
            0.0,
            self.root_chord,
            float(self.leading_edge(self.span)),
            float(self.trailing_edge(self.span)),
        ]
        return min(ys), max(ys)

    @property
    def tip_midchord(self) -> tuple[float, float]:
        """(x, y) of the tip mid-chord point, where the tip displacement is read [m]."""
        return self.span, float(self.leading_edge(self.span)) + 0.5 * self.tip_chord

    def outline(self) -> np.ndarray:
        """Corner points (x, y) root LE, tip LE, tip TE, root TE, root LE [m]; for plots."""
        a = self.span
        return np.array(
            [
                [0.0, 0.0],
                [a, float(self.leading_edge(a))],
                [a, float(self.trailing_edge(a))],
                [0.0, self.root_chord],
                [0.0, 0.0],
            ]
        )
