"""Flutter at a fixed Mach, and the flutter envelope in Mach-altitude (docs/analysis.md).

* :class:`FixedMachSystem` -- the plate at a fixed Mach and T_ref as a family A(q_inf) over
  the dynamic pressure [Pa]: each q is flown at the altitude of the standard atmosphere
  where ``gamma p M^2 / 2 = q`` (``p = 2 q / (gamma M^2)``, then the altitude of that
  pressure), with that altitude's speed of sound; outside the atmosphere's range the speed
  of sound of the nearest end is kept (and the altitude reported as outside).
* :func:`flutter_at_mach` -- the lowest dynamic pressure [Pa] of coalescence flutter or
  divergence at a Mach, and the altitude [m] it corresponds to: at that altitude the flutter
  Mach of :func:`hsvcs.analysis.boundary.flutter_point` is the given Mach. Single-mode
  aerodynamic-damping instabilities below it are skipped and listed apart
  (``outside_theory``), by the same search and classification as ``flutter_point``
  (:func:`hsvcs.analysis.flutter.find_instability` with ``skip_single_mode``).
* :func:`flutter_envelope` -- the flutter Mach over altitude for each T_ref (the boundary in
  Mach-altitude, and in Mach-q), with :func:`write_envelope` for CSV + PNG, a trajectory
  overlaid and the margin along it (:func:`hsvcs.analysis.boundary.trajectory_margin`).
"""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from ambiance import Atmosphere

from ..model.atmosphere import ALTITUDE_MAX_M, ALTITUDE_MIN_M, standard_atmosphere
from ..model.limits import ALTITUDE, DELTA_T, MACH_INPUT, MACH_MAX_SEARCH, Q_INF, RangeError
from ..model.system import ReducedModel
from .boundary import (
    MACH_MAX,
    TrajectoryMargin,
    flutter_boundary,
    negative_weight_mach,
    trajectory_margin,
)
from .flutter import DEFAULT_TOL, InstabilityResult, SkippedRoot, find_instability, shifted_growth

__all__ = [
    "P_MAX_PA",
    "P_MIN_PA",
    "altitude_at_pressure",
    "FixedMachSystem",
    "FixedMachFlutter",
    "flutter_at_mach",
    "Envelope",
    "flutter_envelope",
    "write_envelope",
]

P_MAX_PA: float = float(standard_atmosphere(ALTITUDE_MIN_M)[0])
"""Static pressure at the bottom of the standard atmosphere's range [Pa]."""
P_MIN_PA: float = float(standard_atmosphere(ALTITUDE_MAX_M)[0])
"""Static pressure at the top of the standard atmosphere's range [Pa]."""
_RANGE = (ALTITUDE_MIN_M, ALTITUDE_MAX_M)
NEWTON_STEPS = 3
"""Newton steps that polish ambiance's inversion (its tolerance leaves ~1e-7 in p)."""
Q_SPAN = 100.0
"""The dynamic-pressure search of :func:`flutter_at_mach` reaches this factor beyond the
atmosphere's range at each end by default."""


def altitude_at_pressure(p_pa: float | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Geometric altitude [m] of the standard atmosphere at static pressure ``p_pa`` [Pa]
    (ambiance's inversion, polished by :data:`NEWTON_STEPS` Newton steps on ln p), and
    whether it lies inside the atmosphere's range; outside it, the nearest end of the range."""
    p = np.atleast_1d(np.asarray(p_pa, dtype=float))
    if not np.all(np.isfinite(p) & (p > 0)):
        raise RangeError(f"pressure = {p[~(np.isfinite(p) & (p > 0))][0]!r} Pa must be > 0")
    inside = (p >= P_MIN_PA) & (p <= P_MAX_PA)
    target = np.clip(p, P_MIN_PA, P_MAX_PA)
    h = np.clip(np.asarray(Atmosphere.from_pressure(target).h, dtype=float), *_RANGE)
    for _ in range(NEWTON_STEPS):  # polish: d ln p / dh = -rho g / p (hydrostatic)
        atm = Atmosphere(h)
        dlnp = np.log(atm.pressure / target)
        h = np.clip(h + dlnp * atm.pressure / (atm.density * atm.grav_accel), *_RANGE)
    return h, inside


@dataclass(frozen=True)
class FixedMachSystem:
    """The plate at a fixed Mach and T_ref [K] as a family A(q_inf) [Pa] (module docstring)."""

    model: ReducedModel
    t_ref: float
    mach: float

    @property
    def n_dof(self) -> int:
        return self.model.n

    @property
    def structural_damping(self) -> np.ndarray | None:
        """2 zeta_k omega_k [1/s] (None without damping), for the root classification
        (:func:`hsvcs.analysis.flutter.classify_root`), as ``PlateFlutterSystem`` has it."""
        return self.model.damping

    @property
    def gamma(self) -> float:
        return self.model.config.discretization.gamma

    def pressure(self, q_inf: np.ndarray | float) -> np.ndarray:
        """Static pressure p = 2 q / (gamma M^2) [Pa]."""
        return 2.0 * np.asarray(q_inf, dtype=float) / (self.gamma * self.mach**2)

    def altitude(self, q_inf: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """Altitude [m] of each q (clipped to the atmosphere's range) and whether inside."""
        q = np.atleast_1d(np.asarray(q_inf, dtype=float))
        p = np.where(q > 0, self.pressure(q), P_MAX_PA)
        return altitude_at_pressure(p)

    def a_of(self, q_inf: np.ndarray | float) -> float | np.ndarray:
        """Speed of sound [m/s] at the altitude of each q (q <= 0: the atmosphere's bottom)."""
        h, _ = self.altitude(q_inf)
        a = standard_atmosphere(h)[2]
        return float(a[0]) if np.ndim(q_inf) == 0 else a

    def state_matrices(self, q_inf: np.ndarray) -> np.ndarray:
        q = np.atleast_1d(np.asarray(q_inf, dtype=float))
        return self.model.state_matrix(self.mach, q, self.a_of(q), self.t_ref)

    def no_flow_matrix(self) -> np.ndarray:
        return self.model.state_matrix(1.0, 0.0, self.a_of(0.0), self.t_ref)


@dataclass(frozen=True)
class FixedMachFlutter:
    """Lowest dynamic pressure of instability at a fixed Mach and T_ref.

    kind : "flutter" | "divergence" | "buckled" (unstable without flow) | "stable" (up to
        ``q_max_pa``) | "unstable_at_min" (already unstable at ``q_min_pa``).
    q_flutter_pa : the dynamic pressure [Pa] (None unless flutter / divergence).
    altitude_m : the altitude [m] of the standard atmosphere at which gamma p M^2 / 2 =
        q_flutter (the nearest end of the range when outside it); inside_atmosphere says.
    frequency_hz : the critical root's frequency [Hz].
    outside_theory : single-mode aerodynamic-damping instabilities at lower q (never the
        reported point; ``SkippedRoot.mach`` holds their q_inf [Pa]), as ``flutter`` lists
        them; negative_weight_mach : the Mach above which the piston-theory weight is
        negative behind mid-chord (None: never), where such roots appear.
    """

    mach: float
    t_ref_k: float
    kind: str
    q_flutter_pa: float | None
    altitude_m: float | None
    inside_atmosphere: bool
    frequency_hz: float | None
    q_min_pa: float
    q_max_pa: float
    result: InstabilityResult | None = field(default=None, repr=False)
    outside_theory: tuple[SkippedRoot, ...] = ()
    negative_weight_mach: float | None = None

    @property
    def where(self) -> str:
        """The altitude in words (or why there is none)."""
        if self.q_flutter_pa is None or self.altitude_m is None:
            return "-"
        if self.inside_atmosphere:
            return f"{self.altitude_m:.1f} m"
        side = "below" if self.altitude_m < 0.5 * (ALTITUDE_MIN_M + ALTITUDE_MAX_M) else "above"
        return (
            f"{side} the standard atmosphere's range [{ALTITUDE_MIN_M:g}, {ALTITUDE_MAX_M:g}] m "
            f"(static pressure {2 * self.q_flutter_pa / (1.4 * self.mach**2):.4g} Pa)"
        )

    def as_dict(self) -> dict:
        return {
            "mach": self.mach,
            "t_ref_k": self.t_ref_k,
            "kind": self.kind,
            "q_flutter_pa": self.q_flutter_pa,
            "altitude_m": self.altitude_m if self.inside_atmosphere else None,
            "inside_atmosphere": self.inside_atmosphere,
            "frequency_hz": self.frequency_hz,
            "q_search_pa": [self.q_min_pa, self.q_max_pa],
            "instability": None if self.result is None else self.result.instability,
            "outside_theory": [
                {
                    "q_inf_pa": r.mach,
                    "frequency_hz": r.frequency_hz,
                    **r.classification.as_dict(),
                }
                for r in self.outside_theory
            ],
            "negative_weight_mach": self.negative_weight_mach,
        }


def flutter_at_mach(
    model: ReducedModel,
    mach: float,
    t_ref: float = 0.0,
    q_min: float | None = None,
    q_max: float | None = None,
    n_grid: int = 97,
    rtol: float = 1e-4,
    tol: float = DEFAULT_TOL,
) -> FixedMachFlutter:
    """Lowest q_inf [Pa] in [q_min, q_max] at which the plate goes unstable at ``mach``.

    Brackets on ``geomspace(q_min, q_max, n_grid)`` (one stacked eig call; default range:
    the atmosphere's dynamic pressures at this Mach widened by :data:`Q_SPAN` at each end)
    and refines the first crossing with brentq to ``rtol`` relative
    (:func:`hsvcs.analysis.flutter.find_instability` on the bracket). A single-mode
    aerodynamic-damping root there is skipped as by ``flutter_point``: the search goes on
    over the rest of the grid ignoring such roots, which are listed in ``outside_theory``.
    """
    mach = MACH_INPUT.check("mach", mach)
    t_ref = DELTA_T.check("t_ref", t_ref)
    system = FixedMachSystem(model, t_ref, mach)
    g = system.gamma
    lo = Q_SPAN**-1 * 0.5 * g * P_MIN_PA * mach**2 if q_min is None else q_min
    hi = Q_SPAN * 0.5 * g * P_MAX_PA * mach**2 if q_max is None else q_max
    lo, hi = Q_INF.check("q_min", lo), Q_INF.check("q_max", hi)
    if not (lo > 0 and hi > lo):
        raise RangeError(f"q_max = {hi:g} Pa must exceed q_min = {lo:g} Pa > 0")

    w = negative_weight_mach(model)

    def done(kind: str, res: InstabilityResult | None = None) -> FixedMachFlutter:
        q = None if res is None or kind not in ("flutter", "divergence") else res.mach
        h, inside = (None, False) if q is None else system.altitude(q)
        f = None if res is None else res.frequency_hz
        alt = None if h is None else float(h[0])
        ok = bool(inside if isinstance(inside, bool) else inside[0])
        skipped = () if res is None else res.skipped
        return FixedMachFlutter(mach, t_ref, kind, q, alt, ok, f, lo, hi, res, skipped, w)

    h0 = shifted_growth(np.linalg.eigvals(system.no_flow_matrix()), tol)[0]
    if h0 > 0:
        return done("buckled")
    grid = np.geomspace(lo, hi, int(n_grid))
    h, _ = shifted_growth(np.linalg.eigvals(system.state_matrices(grid)), tol)
    bad = np.flatnonzero(h > 0)
    if bad.size == 0:
        return done("stable")
    k = int(bad[0])
    if k == 0:
        return done("unstable_at_min")
    res = find_instability(
        system,
        float(grid[k - 1]),
        float(grid[k]),
        2,
        rtol,
        tol,
        skip_single_mode=True,
        continue_grid=grid[k:],
    )
    return done(res.kind, res)


@dataclass(frozen=True)
class Envelope:
    """The flutter boundary over altitude for each T_ref: arrays (nT, nH).

    mach : flutter Mach (NaN where buckled or stable up to ``mach_max``); q_pa : its dynamic
    pressure gamma p M^2 / 2 [Pa]; kind : per (T, h)."""

    model_name: str
    t_ref_k: np.ndarray
    altitude_m: np.ndarray
    mach: np.ndarray
    q_pa: np.ndarray
    frequency_hz: np.ndarray
    kind: list[list[str]]
    mach_max: float
    outside_piston: np.ndarray


def flutter_envelope(
    model: ReducedModel,
    t_refs: Sequence[float] | np.ndarray,
    altitudes_m: Sequence[float] | np.ndarray,
    mach_max: float = MACH_MAX,
    **kwargs: Any,
) -> Envelope:
    """Flutter Mach at every (T_ref, altitude) pair: one batched
    :func:`hsvcs.analysis.boundary.flutter_boundary` call."""
    T = np.atleast_1d(np.asarray(t_refs, dtype=float))
    H = np.atleast_1d(np.asarray(altitudes_m, dtype=float))
    for i, h in enumerate(H):
        ALTITUDE.check(f"altitudes_m[{i}]", float(h))
    mach_max = MACH_MAX_SEARCH.check("mach_max", mach_max)
    TT, HH = np.meshgrid(T, H, indexing="ij")
    fb = flutter_boundary(model, TT.ravel(), HH.ravel(), mach_max=mach_max, **kwargs)
    shape = TT.shape
    mach = fb.mach.reshape(shape)
    p = standard_atmosphere(HH)[0]
    q = 0.5 * model.config.discretization.gamma * p * mach**2
    kinds = np.array(fb.kind, dtype=object).reshape(shape)
    outside = np.array([bool(pt.piston_theory_issues) for pt in fb.points]).reshape(shape)
    return Envelope(
        model.config.name,
        T,
        H,
        mach,
        q,
        fb.frequency_hz.reshape(shape),
        [list(row) for row in kinds],
        mach_max,
        outside,
    )


def write_envelope(
    env: Envelope,
    out_dir: str | Path,
    margin: TrajectoryMargin | None = None,
    gamma: float = 1.4,
) -> list[Path]:
    """``envelope.csv`` (t_ref_k, altitude_m, kind, mach_flutter, q_flutter_pa,
    frequency_hz), ``envelope.png`` and, with a trajectory, ``margin.csv`` (the columns of
    ``hsvcs margin``); returns the paths."""
    from .plots import plot_envelope
    from .trajectory import write_margin

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    files = []
    path = out / "envelope.csv"
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(
            ["t_ref_k", "altitude_m", "kind", "mach_flutter", "q_flutter_pa", "frequency_hz"]
        )
        for i, t in enumerate(env.t_ref_k):
            for j, h in enumerate(env.altitude_m):
                w.writerow(
                    [
                        f"{t:.10g}",
                        f"{h:.10g}",
                        env.kind[i][j],
                        f"{env.mach[i, j]:.8g}",
                        f"{env.q_pa[i, j]:.8g}",
                        f"{env.frequency_hz[i, j]:.8g}",
                    ]
                )
    files.append(path)
    traj_q = None
    if margin is not None:
        files.append(write_margin(margin, out / "margin.csv"))
        traj_q = 0.5 * gamma * standard_atmosphere(margin.altitude_m)[0] * margin.mach**2
    files.append(plot_envelope(env, out / "envelope.png", margin=margin, trajectory_q=traj_q))
    return files


def envelope_with_trajectory(
    model: ReducedModel,
    t_refs: Sequence[float] | np.ndarray,
    altitudes_m: Sequence[float] | np.ndarray,
    trajectory: dict[str, np.ndarray] | None = None,
    mach_max: float = MACH_MAX,
) -> tuple[Envelope, TrajectoryMargin | None]:
    """The envelope and, for a trajectory (columns of ``hsvcs margin``), the margin along it
    (its search runs to at least 1.5 x the trajectory's top Mach, and so does the envelope's)."""
    margin = None
    if trajectory is not None:
        margin = trajectory_margin(
            model,
            trajectory["time_s"],
            trajectory["mach"],
            trajectory["altitude_m"],
            trajectory["t_ref_k"],
            mach_max=mach_max,
        )
        mach_max = margin.mach_max
    if not math.isfinite(mach_max):
        raise RangeError(f"mach_max = {mach_max!r} is not finite")
    return flutter_envelope(model, t_refs, altitudes_m, mach_max), margin
