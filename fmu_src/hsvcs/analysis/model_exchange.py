"""Model Exchange guidance for the native FMU (docs/native_fmu.md, "Model Exchange").

In Model Exchange the host integrates ``x_t = A x + B u`` (:mod:`hsvcs.analysis.statespace`,
``x = [q; q_t]``) with its own solver. From the poles ``lambda_i`` [1/s] of A at a flight
condition this module gives:

- the stiffness: the fastest pole ``|lambda|_max`` [1/s], the slowest ``|lambda|_min`` and
  their ratio. The poles are lightly damped oscillators (piston-theory damping, plus the
  structural ``[damping] zeta``), so ``|lambda|`` is close to the circular frequency.
- the largest stable explicit (forward) Euler step: ``|1 + h lambda_i| < 1`` for every i,
  i.e. ``h < -2 Re(lambda_i) / |lambda_i|^2`` (a pole of damping ratio zeta_i and
  ``|lambda_i| = omega_i`` gives ``h < 2 zeta_i / omega_i``). A pole with ``Re >= 0`` has no
  stable step at all; a nearly imaginary pole (no structural damping: zeta_i of order
  1e-4 at the FMU's start condition) makes the bound tiny.
- the CVode settings measured by benchmarks/model_exchange.py: the relative tolerance
  that keeps ME within 1e-6 of peak of the CS (exact held-input) solution, and the
  longest communication interval at which fmpy's CVode does not run out of steps.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..model.system import ReducedModel
from .manoeuvre import SIGNALS, Manoeuvre
from .statespace import linearize

#: CVode relative tolerance recommended for the native FMU in fmpy (absolute tolerance =
#: rtol x the states' nominal 1): measured ME-CS difference 3.4e-7 of peak on the
#: benchmark's moving-input scenario (1.5e-6 at 1e-8, 1.1e-5 at 1e-7; error ~ 150-340 rtol)
CVODE_RELATIVE_TOLERANCE = 1e-9
#: the accuracy the recommended tolerance was chosen for [-, of peak]
CVODE_TARGET = 1e-6
#: longest communication (output) interval [s] with fmpy's CVode at that tolerance: its
#: 500 internal steps per interval are exhausted at 1e-2 s (steps of ~1e-5 s)
CVODE_OUTPUT_INTERVAL_MAX = 1e-3


def euler_step_bound(poles: np.ndarray) -> tuple[float | None, int | None]:
    """Largest step h [s] with ``|1 + h lambda_i| < 1`` for all poles [1/s], and the index of
    the pole that sets it; (None, index of a pole with Re >= 0) if no step is stable."""
    poles = np.asarray(poles, dtype=complex)
    if poles.size == 0:
        raise ValueError("no poles")
    re = poles.real
    if (re >= 0.0).any():
        return None, int(np.argmax(re))
    h = -2.0 * re / np.abs(poles) ** 2
    i = int(np.argmin(h))
    return float(h[i]), i


@dataclass(frozen=True)
class MEGuidance:
    """Solver guidance at one flight condition (SI; poles in 1/s, steps in s)."""

    poles: np.ndarray
    operating_point: dict[str, float]
    euler_step: float | None  # None: no explicit Euler step is stable
    euler_pole: complex  # the pole that sets euler_step (or has Re >= 0)

    @property
    def fastest(self) -> complex:
        return complex(self.poles[np.argmax(np.abs(self.poles))])

    @property
    def slowest(self) -> complex:
        return complex(self.poles[np.argmin(np.abs(self.poles))])

    @property
    def stiffness_ratio(self) -> float:
        """|lambda|_max / |lambda|_min [-]."""
        return abs(self.fastest) / abs(self.slowest)

    @property
    def euler_steps_per_period(self) -> float | None:
        """Euler steps per period 2 pi / |lambda|_max of the fastest pole at euler_step."""
        if self.euler_step is None:
            return None
        return 2.0 * math.pi / (abs(self.fastest) * self.euler_step)

    def lines(self) -> list[str]:
        """The guidance as text lines (``hsvcs statespace --me-guidance``)."""
        f, s = self.fastest, self.slowest
        p = self.euler_pole
        zeta = -p.real / abs(p)
        out = [
            f"fastest pole |lambda|max {abs(f):.6g} 1/s ({abs(f) / (2 * math.pi):.5g} Hz, "
            f"Re {f.real:.4g} 1/s); slowest |lambda|min {abs(s):.6g} 1/s; "
            f"stiffness ratio {self.stiffness_ratio:.4g}",
        ]
        if self.euler_step is None:
            out.append(
                f"explicit Euler: unstable for every step (pole {p.real:.4g}{p.imag:+.4g}j "
                "1/s has Re >= 0)"
            )
        else:
            out.append(
                f"explicit Euler: stable for h < {self.euler_step:.4g} s "
                f"(pole {p.real:.4g}{p.imag:+.4g}j 1/s, damping ratio {zeta:.3g}; "
                f"{self.euler_steps_per_period:.4g} steps per period of the fastest pole)"
            )
            if zeta < 1e-3:
                out.append(
                    "  the pole is nearly imaginary (no structural damping): Euler is "
                    "impractical here, use an implicit solver"
                )
        out.append(
            f"CVode (BDF): relative tolerance {CVODE_RELATIVE_TOLERANCE:g} (absolute = rtol x "
            f"nominal 1) for {CVODE_TARGET:g} of peak against co-simulation; no max step "
            f"needed for accuracy; in fmpy a communication interval <= "
            f"{CVODE_OUTPUT_INTERVAL_MAX:g} s"
        )
        return out


def guidance(
    model: ReducedModel, mach: float, q_inf: float, a_inf: float, t_ref: float
) -> MEGuidance:
    """:class:`MEGuidance` of ``model`` at Mach [-], q_inf [Pa], a_inf [m/s], T_ref [K]
    (checked as by :func:`hsvcs.analysis.statespace.linearize`)."""
    ss = linearize(model, mach, q_inf, a_inf, t_ref)
    poles = ss.poles
    h, i = euler_step_bound(poles)
    assert i is not None
    return MEGuidance(poles, dict(ss.operating_point), h, complex(poles[i]))


def held_input_signals(
    edges: Sequence[float] | np.ndarray, values: np.ndarray, names: Sequence[str], stop: float
) -> np.ndarray:
    """An fmpy input table (structured array, field "time" [s] then ``names``) of inputs held
    piecewise constant: row i of ``values`` from ``edges[i]`` to the next edge (the last to
    ``stop``). Each edge after the first is a repeated time point (fmpy's input event: CVode
    restarts there), so a Model Exchange run sees the inputs a co-simulation holds over its
    steps when the edges are communication points."""
    edges = [float(t) for t in edges]
    values = np.asarray(values, dtype=float)
    if values.shape != (len(edges), len(names)):
        raise ValueError(f"values has shape {values.shape}, expected {(len(edges), len(names))}")
    if any(b <= a for a, b in zip(edges, edges[1:], strict=False)) or stop <= edges[-1]:
        raise ValueError("edges must increase strictly and end before stop")
    rows: list[tuple[float, ...]] = []
    for i, t in enumerate(edges):
        if i:
            rows.append((t, *values[i - 1]))
        rows.append((t, *values[i]))
    rows.append((float(stop), *values[-1]))
    return np.array(rows, dtype=_dtype(names))


def _dtype(names: Sequence[str]) -> list[tuple[str, type[float]]]:
    return [("time", float)] + [(n, float) for n in names]


def held_manoeuvre(
    man: Manoeuvre, stop: float, hold: float, step: float
) -> tuple[np.ndarray, np.ndarray]:
    """The nine inputs of ``man`` sampled every ``hold`` [s] and held, to ``stop`` [s]: (the
    co-simulation table, one row per communication point ``k step`` [s], no events; the
    Model Exchange table of :func:`held_input_signals`). ``hold`` is a multiple of ``step``."""
    edges = np.arange(int(round(stop / hold))) * hold
    lv = man.inputs(edges)
    U = np.stack([lv[k] for k in SIGNALS], axis=1)
    t = np.arange(int(round(stop / step)) + 1) * step
    k = np.minimum(np.floor(t / hold + 1e-9).astype(int), len(edges) - 1)
    cs = np.array([(tt, *U[i]) for tt, i in zip(t, k, strict=True)], dtype=_dtype(SIGNALS))
    return cs, held_input_signals(edges, U, SIGNALS, stop)
