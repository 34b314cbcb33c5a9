"""Flutter boundary of a plate model at constant altitude (docs/model.md §7, §9).

Glue between :class:`hsvcs.model.system.ReducedModel` and the generic p-method of
:mod:`hsvcs.analysis.flutter`:

* :class:`PlateFlutterSystem` -- the plate at a fixed altitude and T_ref as a
  ``StateSpaceFamily`` A(M) (``q = gamma p_inf M^2 / 2``, ``U = M a_inf``).
* :func:`flutter_point` / :func:`flutter_boundary` -- lowest instability Mach
  for one or many T_ref [K] (the Mach x temperature grid is one stacked eig
  call), with its frequency [Hz], the participating modes and a resolution
  check (docs/model.md §7).
* :func:`critical_t_ref` -- the reverse question: the lowest T_ref [K] at
  which the plate goes unstable at a given Mach and altitude.
* :func:`trajectory_margin` -- the flutter margin ``M_flutter(T_ref, altitude) / M - 1``
  along a trajectory (CSV files: :mod:`hsvcs.analysis.trajectory`).
* :func:`plate_loci` -- eigenvalue loci against Mach.

Eigenvalues lambda = g + i omega [1/s]; unstable when g > 0. Modes are numbered
from 1 in messages and from 0 in arrays (participation index = cold mode index).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field, replace
from functools import lru_cache
from typing import Any, Literal, cast, overload

import numpy as np
from scipy.optimize import linear_sum_assignment

from ..model.aero import PistonTheoryWarning, check_validity, order_coefficients, warn_validity
from ..model.atmosphere import THESIS_ALTITUDE_M, standard_atmosphere
from ..model.limits import (
    ALPHA,
    ALTITUDE,
    COUNT,
    DELTA_T,
    MACH_INPUT,
    MACH_MAX_SEARCH,
    MACH_MIN,
    Range,
    RangeError,
    check_array,
)
from ..model.system import ReducedModel, refined_model
from .flutter import (
    DEFAULT_TOL,
    CriticalParameterResult,
    InstabilityResult,
    Loci,
    SkippedRoot,
    _classify_with,
    _critical_index,
    _critical_of,
    _root,
    critical_parameter,
    find_instability,
    loci,
    march_grid,
    shifted_growth,
)

__all__ = [
    "MACH_MIN",
    "MACH_MAX",
    "PoorlyResolvedInstabilityWarning",
    "PlateFlutterSystem",
    "FlutterPoint",
    "FlutterBoundary",
    "flutter_point",
    "flutter_boundary",
    "CriticalTemperature",
    "critical_t_ref",
    "TrajectoryMargin",
    "trajectory_margin",
    "plate_loci",
    "resolved_modes",
    "flutter_margin",
    "Convergence",
    "negative_weight_mach",
    "MACH_RTOL",
    "FREQUENCY_RTOL",
]

MACH_RTOL = 0.01
"""A result is converged when its flutter Mach (or critical T_ref) changes by less than this
(relative) under refinement (terms + 2, :func:`hsvcs.model.system.refined_model`) ..."""
FREQUENCY_RTOL = 0.02
"""... and its frequency by less than this."""


def negative_weight_mach(model: ReducedModel) -> float | None:
    """Lowest Mach at which the piston-theory weight ``f = 1 + k1 M s + k2 M^2 s^2`` turns
    negative somewhere on the plate (s = -tau_w behind mid-chord), or None if never.

    Order 2 (k2 = 0): ``M = 1 / (k1 tau_w) = 2 / ((gamma + 1) tau_w)`` (24.8 for the
    thesis' 3.36 % wedge). Order 3 (k2 = k1 / 2): ``f = 1 - k1 x + k1 x^2 / 2`` with
    x = M tau_w has discriminant k1^2 - 2 k1 < 0 for gamma < 3, so f > 0 always (None);
    order 1: f = 1 (None). Above it a rear-localized mode can have negative aerodynamic
    damping of its own (docs/model.md, "Classification")."""
    d, tau = model.config.discretization, model.config.airfoil.thickness_ratio
    if model.theory == "local":  # rho_e a_e > 0 on every face: never negative
        return None
    _, k1, k2 = order_coefficients(d.piston_order, d.gamma)
    if tau <= 0.0 or k1 == 0.0:
        return None
    # f(x) = 1 - k1 x + k2 x^2 on the rear face, x = M tau_w > 0
    if k2 == 0.0:
        return 1.0 / (k1 * tau)
    disc = k1 * k1 - 4.0 * k2
    if disc < 0.0:
        return None
    return (k1 - math.sqrt(disc)) / (2.0 * k2 * tau)


@dataclass(frozen=True)
class Convergence:
    """How much a result changes when the basis is refined (terms + 2, its own retained
    modes; :func:`hsvcs.model.system.refined_model`).

    terms, n_modes : the refined basis. value : the refined flutter Mach (or critical
    T_ref [K]); frequency_hz : its frequency. value_change, frequency_change : relative
    changes |refined - this| / |refined| (0 when both have none, e.g. both stable;
    inf when the kinds differ). ``converged``: value_change < MACH_RTOL (1 %) and
    frequency_change < FREQUENCY_RTOL (2 %).
    """

    terms: int
    n_modes: int
    kind: str
    value: float | None
    frequency_hz: float | None
    value_change: float
    frequency_change: float

    @property
    def converged(self) -> bool:
        return self.value_change < MACH_RTOL and self.frequency_change < FREQUENCY_RTOL

    @classmethod
    def compare(
        cls,
        refined: ReducedModel,
        kind: str,
        value: float | None,
        frequency: float | None,
        kind_r: str,
        value_r: float | None,
        frequency_r: float | None,
    ) -> Convergence:
        def change(a: float | None, b: float | None) -> float:
            if a is None and b is None:
                return 0.0
            if a is None or b is None:
                return math.inf
            if b == 0.0:
                return 0.0 if a == 0.0 else math.inf
            return abs(a - b) / abs(b)

        dv = change(value, value_r) if kind == kind_r else math.inf
        df = change(frequency, frequency_r) if kind == kind_r else math.inf
        return cls(
            refined.config.discretization.terms, refined.n, kind_r, value_r, frequency_r, dv, df
        )

    def as_dict(self) -> dict:
        fin = lambda x: x if math.isfinite(x) else None
        return {
            "terms": self.terms,
            "n_modes": self.n_modes,
            "kind": self.kind,
            "value": self.value,
            "frequency_hz": self.frequency_hz,
            "value_change": fin(self.value_change),
            "frequency_change": fin(self.frequency_change),
        }


MACH_MAX = 100.0
"""Default upper end of the Mach search; no instability below it is reported as "stable"."""
N_GRID = 64
"""Default number of Mach grid points (bracketing grid of the p-method)."""


class PoorlyResolvedInstabilityWarning(UserWarning):
    """The critical eigenvector is dominated by poorly resolved (top) modes of the Ritz basis."""


@dataclass(frozen=True)
class PlateFlutterSystem:
    """A reduced plate at fixed altitude [m] and T_ref [K] as a StateSpaceFamily A(M).

    ``p_inf`` [Pa] and ``a_inf`` [m/s] come from the standard atmosphere unless
    given; ``q_inf = gamma p_inf M^2 / 2`` [Pa] at every Mach.
    """

    model: ReducedModel
    t_ref: float
    altitude_m: float = THESIS_ALTITUDE_M
    p_inf: float | None = None
    a_inf: float | None = None

    def __post_init__(self) -> None:
        if self.p_inf is None or self.a_inf is None:
            p, _, a, _ = standard_atmosphere(float(self.altitude_m))
            object.__setattr__(self, "p_inf", p if self.p_inf is None else float(self.p_inf))
            object.__setattr__(self, "a_inf", a if self.a_inf is None else float(self.a_inf))

    @property
    def n_dof(self) -> int:
        return self.model.n

    @property
    def structural_damping(self) -> np.ndarray | None:
        """The structural part 2 zeta_k omega_k [1/s] (n,) of the modal damping (None without
        damping): :func:`hsvcs.analysis.flutter.classify_root` judges a mode's own damping
        against the aerodynamic damping of the others."""
        return self.model.damping

    @property
    def gamma(self) -> float:
        return self.model.config.discretization.gamma

    def q_inf(self, machs: np.ndarray | float) -> np.ndarray:
        """Dynamic pressure gamma p_inf M^2 / 2 [Pa]."""
        return 0.5 * self.gamma * cast(float, self.p_inf) * np.asarray(machs, dtype=float) ** 2

    def state_matrices(self, machs: np.ndarray) -> np.ndarray:
        """A(M) for each Mach, (nM, 2n, 2n)."""
        machs = np.atleast_1d(np.asarray(machs, dtype=float))
        return self.model.state_matrix(
            machs, self.q_inf(machs), cast(float, self.a_inf), self.t_ref
        )

    def no_flow_matrix(self) -> np.ndarray:
        """The heated plate without aerodynamics (q_inf = 0), (2n, 2n)."""
        return self.model.state_matrix(1.0, 0.0, cast(float, self.a_inf), self.t_ref)


def resolved_modes(model: ReducedModel) -> int:
    """Number of leading cold modes counted as well resolved: the lower half of
    the Ritz spectrum (``n_ritz // 2``; 12 of 25 for N = 5)."""
    return model.surface.ritz.n // 2


def _resolution(model: ReducedModel, participation: np.ndarray | None) -> float:
    """Share of the critical eigenvector's participation in the poorly resolved modes."""
    if participation is None:
        return 0.0
    return float(np.sum(participation[resolved_modes(model) :]))


@dataclass(frozen=True)
class FlutterPoint:
    """Stability of the plate at one T_ref [K] and altitude [m] over Mach.

    kind : "flutter" | "divergence" | "buckled" (unstable without flow) | "stable"
        (no instability in [mach_min, mach_max]).
    mach : critical Mach (None for buckled / stable).
    frequency_hz : |Im lambda| / 2 pi of the critical root [Hz].
    dominant_modes : cold modes (0-based) with participation >= 5 %, largest first.
    unresolved_share : participation of the modes above ``resolved_modes(model)``;
        ``well_resolved`` is False when it exceeds 1/2 (a likely spurious root).
    piston_theory_issues : why piston theory is outside its range at the critical
        Mach (docs/model.md §10: M >= 2-3, M tau_w not too large); empty when valid.
    """

    t_ref_k: float
    altitude_m: float
    result: InstabilityResult
    unresolved_share: float = 0.0
    piston_theory_issues: tuple[str, ...] = ()
    negative_weight_mach: float | None = None
    convergence: Convergence | None = None

    @property
    def instability(self) -> str:
        """ "coalescence", "divergence", "buckled" or "stable" (:func:`hsvcs.analysis.flutter.
        classify_root`; single-mode roots are never the reported point)."""
        return self.result.instability

    @property
    def outside_theory(self) -> tuple[SkippedRoot, ...]:
        """The single-mode aerodynamic-damping instabilities below the reported point: each
        above :attr:`negative_weight_mach`, where the piston-theory weight is negative on the
        rear face, i.e. outside the theory's range (docs/model.md, "Classification")."""
        return self.result.skipped

    @property
    def converged(self) -> bool | None:
        """None without a convergence estimate (``flutter_boundary(convergence=True)``)."""
        return None if self.convergence is None else self.convergence.converged

    @property
    def kind(self) -> str:
        return self.result.kind

    @property
    def mach(self) -> float | None:
        return self.result.mach

    @property
    def frequency_hz(self) -> float | None:
        return self.result.frequency_hz

    @property
    def participation(self) -> np.ndarray | None:
        return self.result.participation

    @property
    def dominant_modes(self) -> list[int]:
        return self.result.dominant_modes()

    @property
    def well_resolved(self) -> bool:
        return self.unresolved_share <= 0.5

    def as_dict(self) -> dict:
        """JSON-ready: t_ref_k, kind, instability, mach, frequency_hz, altitude_m,
        dominant_modes (1-based), well_resolved, piston_theory_valid, outside_theory
        (single-mode instabilities below, each mach, frequency_hz, mode, ...),
        negative_weight_mach, convergence (or None) and converged."""
        weight = self.negative_weight_mach
        return {
            "t_ref_k": self.t_ref_k,
            "kind": self.kind,
            "instability": self.instability,
            "mach": self.mach,
            "frequency_hz": self.frequency_hz,
            "altitude_m": self.altitude_m,
            "dominant_modes": [k + 1 for k in self.dominant_modes],
            "well_resolved": self.well_resolved,
            "piston_theory_valid": not self.piston_theory_issues,
            "outside_theory": [
                {**r.as_dict(), "negative_weight": weight is not None and r.mach > weight}
                for r in self.outside_theory
            ],
            "negative_weight_mach": weight,
            "convergence": None if self.convergence is None else self.convergence.as_dict(),
            "converged": self.converged,
        }


@dataclass(frozen=True)
class FlutterBoundary:
    """Flutter points over many (T_ref, altitude) pairs, with array views."""

    points: tuple[FlutterPoint, ...]
    model_name: str = ""

    def __len__(self) -> int:
        return len(self.points)

    def __getitem__(self, i: int) -> FlutterPoint:
        return self.points[i]

    @property
    def t_ref_k(self) -> np.ndarray:
        return np.array([p.t_ref_k for p in self.points])

    @property
    def mach(self) -> np.ndarray:
        """Critical Mach, NaN where buckled or stable."""
        return np.array([np.nan if p.mach is None else p.mach for p in self.points])

    @property
    def frequency_hz(self) -> np.ndarray:
        return np.array([np.nan if p.frequency_hz is None else p.frequency_hz for p in self.points])

    @property
    def kind(self) -> list[str]:
        return [p.kind for p in self.points]


def _check_resolution(model: ReducedModel, point: FlutterPoint) -> None:
    if point.kind in ("flutter", "divergence") and not point.well_resolved:
        top = ", ".join(str(k + 1) for k in point.dominant_modes)
        warnings.warn(
            f"{model.config.name}: {point.kind} at M = {point.mach:.4g}, "
            f"{point.frequency_hz:.4g} Hz, T_ref = {point.t_ref_k:g} K is dominated by "
            f"poorly resolved modes ({top} of {model.n}; {100 * point.unresolved_share:.0f} % "
            f"of the participation above mode {resolved_modes(model)}): likely spurious "
            "(docs/model.md §7). Keep fewer modes (n_modes) or raise the Ritz terms.",
            PoorlyResolvedInstabilityWarning,
            stacklevel=3,
        )


def flutter_boundary(
    model: ReducedModel,
    t_ref: float | Sequence[float] | np.ndarray,
    altitude_m: float | Sequence[float] | np.ndarray = THESIS_ALTITUDE_M,
    mach_min: float = MACH_MIN,
    mach_max: float = MACH_MAX,
    n_grid: int = N_GRID,
    rtol: float = 1e-4,
    tol: float = DEFAULT_TOL,
    block: int = 8,
    chunk: int = 32,
    workers: int = 1,
    *,
    skip_single_mode: bool = True,
    convergence: bool = False,
    method: str = "fast",
    mach_guess: float | None = None,
) -> FlutterBoundary:
    """Lowest instability Mach at each T_ref [K] (and altitude [m], broadcast).

    ``method="grid"``: the p-method grid ``linspace(mach_min, mach_max, n_grid)`` is
    evaluated for all conditions at once, ``block`` Mach points at a time (stacked eig
    calls over conditions x Mach, in chunks of ``chunk`` conditions shared by ``workers``
    threads, default 1: LAPACK releases the GIL, so more threads help large batches on an
    otherwise idle machine); a condition leaves the march at its first unstable grid point,
    so the result equals the generic search on the same grid. Each first crossing is then
    refined by :func:`hsvcs.analysis.flutter.find_instability` on its bracket (brentq to
    ``rtol`` relative). ``method="fast"`` (default): see below. Conditions already unstable
    at ``mach_min`` go through the full generic search (no-flow limit, geometric grid below
    ``mach_min``). Emits :class:`PoorlyResolvedInstabilityWarning` for instabilities
    dominated by the top modes of the basis.

    ``skip_single_mode`` (default): the reported point is the first coalescence flutter
    or divergence; single-mode aerodynamic-damping instabilities below it (only possible
    above :func:`negative_weight_mach`) are listed in ``outside_theory``.
    ``convergence``: also solve the refined model (:func:`hsvcs.model.system.refined_model`)
    and attach each point's :class:`Convergence`.

    ``method``: "grid" (the reference) proves h <= 0 at every grid point below the
    bracket. "fast" (default) proves less (docs/analysis.md, "Methods"): the adaptive march
    (:func:`_adaptive_march`, about 4 points instead of 30: every step bounded by where
    any root's real part, extrapolated with its exact slope and S = 4 times its curvature,
    could reach 0), then a safeguarded Newton iteration on the critical eigenvalue
    (:func:`_continued_root`) to a sign change of max Re(lambda) in an interval of width
    ``rtol / 100`` relative (2-3 eigendecompositions), classified from the last of them;
    the march aims at the root continued from the previous conditions at the same altitude.
    With ``workers`` > 1 each thread continues a contiguous share of the conditions.
    "fast" falls back to "grid" for a condition whose march start is unstable or marginal
    (max Re >= 0), whose eigenvector basis is singular or whose root is a single-mode
    instability (whose continuation search is the reference's), and with local piston
    theory.

    ``mach_guess`` (fast): the first condition's root continued by the caller (e.g. from
    the previous row of a trajectory); it only sets where the march aims and where Newton
    starts, not the answer.
    """
    if mach_guess is not None:
        MACH_INPUT.check("mach_guess", mach_guess)
    if method not in ("fast", "grid"):
        raise RangeError(f"method = {method!r} is not known (allowed: 'fast' or 'grid')")
    T, alt = np.broadcast_arrays(
        np.atleast_1d(check_array("t_ref", t_ref, DELTA_T)),
        np.atleast_1d(check_array("altitude_m", altitude_m, ALTITUDE)),
    )
    T, alt = T.ravel(), alt.ravel()
    _check_search(mach_min, mach_max)
    COUNT.check("n_grid", n_grid)
    machs = np.linspace(mach_min, mach_max, int(n_grid))
    gamma = model.config.discretization.gamma
    tau_w = model.config.airfoil.thickness_ratio
    p, a = _atmosphere(alt)
    workers = max(1, min(COUNT.check("workers", workers), T.size))
    # local piston theory: its scalars are not the closed form of _AffineFamily (grid)
    fast_ok = method == "fast" and model.theory == "classical"
    affine = _AffineFamily.of(model) if fast_ok else None

    def evaluate(idx: np.ndarray, b: slice) -> tuple[np.ndarray, np.ndarray]:
        mb = machs[b]
        if affine is not None:  # the weighted sum of precomputed arrays
            lam = np.linalg.eigvals(affine.matrices(T[idx], mb, p[idx], a[idx]))
            return shifted_growth(lam, tol)
        q = 0.5 * gamma * p[idx, None] * mb**2
        lam = np.linalg.eigvals(model.state_matrix(mb, q, a[idx, None], T[idx, None]))
        return shifted_growth(lam, tol)

    # no flow (q = 0): the affine family's A0 + T_ref AT when there is one
    A_still = (
        model.state_matrix(1.0, 0.0, a, T)
        if affine is None
        else affine.A0 + T[:, None, None] * affine.AT
    )
    h0 = shifted_growth(np.linalg.eigvals(A_still), tol)[0]
    # NaN in h: beyond a condition's first crossing (or buckled), not evaluated
    # all conditions at once (threads help these large stacks; the small ones of a single
    # condition hold the GIL)
    if affine is None:
        h, g = march_grid(
            evaluate,
            T.size,
            machs.size,
            block=block,
            workers=workers,
            chunk=chunk,
            start=np.flatnonzero(h0 <= 0.0),
        )
    else:  # each condition in solve, its first block ending at the continued root
        h = np.full((T.size, machs.size), np.nan)
        g = np.full((T.size, machs.size), np.nan)
    Roots = list[tuple[float, float, float]]  # (T_ref, altitude, root), in order

    def march_one(i: int, guess: float | None) -> None:
        """The march of condition i (rows of h, g): the same grid points up to its first
        unstable one, in blocks: the first through the grid point at or above ``guess``
        (``block`` points without one), then 2, 4, ... up to ``block`` at a time."""
        end = block if guess is None else int(np.searchsorted(machs, guess)) + 1
        j, step = 0, block if guess is None else 2
        while j < machs.size:
            b = slice(j, min(machs.size, max(end, j + 1)))
            h[i, b], g[i, b] = (x[0] for x in evaluate(np.array([i]), b))
            if np.any(h[i, b] > 0.0):
                return
            j, end, step = b.stop, b.stop + step, min(2 * step, block)

    def adaptive(i: int, system: PlateFlutterSystem, roots: Roots) -> InstabilityResult | None:
        """The adaptive march and its Newton refinement (None: the grid's path)."""
        assert affine is not None
        m = _adaptive_march(
            affine,
            system,
            mach_min,
            mach_max,
            float(machs[1] - machs[0]),
            _predict(roots, float(T[i]), float(alt[i])),
            tol,
            n_grid,
        )
        if m is None:
            return None
        if m.bracket is None:
            return InstabilityResult(
                "stable",
                None,
                None,
                rtol=rtol,
                n_eig=m.n_eig + 1,
                grid_machs=m.machs,
                grid_growth=m.growth,
            )
        guess = m.guess if m.guess is not None else _predict(roots, float(T[i]), float(alt[i]))
        fast = _continued_root(affine, system, m.bracket, m.g, guess, rtol, tol, skip_single_mode)
        if fast is None or fast.mach is None:
            return None
        roots.append((float(T[i]), float(alt[i]), fast.mach))
        return replace(
            fast, grid_machs=m.machs, grid_growth=m.growth, n_eig=fast.n_eig + m.n_eig + 1
        )

    def solve(i: int, roots: Roots) -> FlutterPoint:
        system = PlateFlutterSystem(model, float(T[i]), float(alt[i]), float(p[i]), float(a[i]))
        quick = adaptive(i, system, roots) if affine is not None and h0[i] <= 0.0 else None
        if quick is not None:
            return _point(quick, system)
        if affine is not None and h0[i] <= 0.0:
            march_one(i, _predict(roots, float(T[i]), float(alt[i])))
        done = ~np.isnan(h[i])
        unstable = h[i] > 0.0
        if h0[i] > 0.0 or unstable[0]:  # buckled, or unstable at mach_min: full generic search
            res = find_instability(
                system, mach_min, mach_max, n_grid, rtol, tol, skip_single_mode=skip_single_mode
            )
        elif not unstable.any():
            res = InstabilityResult(
                "stable",
                None,
                None,
                rtol=rtol,
                n_eig=machs.size + 1,
                grid_machs=machs,
                grid_growth=h[i],
            )
        else:
            k = int(np.argmax(unstable))
            fast = None
            if affine is not None and g[i, k - 1] < 0.0:
                fast = _continued_root(
                    affine,
                    system,
                    (float(machs[k - 1]), float(machs[k])),
                    (float(g[i, k - 1]), float(g[i, k])),
                    _predict(roots, float(T[i]), float(alt[i])),
                    rtol,
                    tol,
                    skip_single_mode,
                )
                if fast is not None and fast.mach is not None:
                    roots.append((float(T[i]), float(alt[i]), fast.mach))
            res = fast or find_instability(
                system,
                machs[k - 1],
                machs[k],
                2,
                rtol,
                tol,
                skip_single_mode=skip_single_mode,
                continue_grid=machs[k:],
            )
            res = replace(
                res,
                grid_machs=machs[done],
                grid_growth=h[i, done],
                n_eig=res.n_eig + int(done.sum()) - 1,
            )
        return _point(res, system)

    def _point(res: InstabilityResult, system: PlateFlutterSystem) -> FlutterPoint:
        issues = (
            ()
            if res.mach is None
            else tuple(check_validity(res.mach, tau_w, model.alpha, model.theory))
        )
        pt = FlutterPoint(
            system.t_ref,
            float(system.altitude_m),
            res,
            _resolution(model, res.participation),
            issues,
            negative_weight_mach(model),
        )
        _check_resolution(model, pt)
        return pt

    def first_roots() -> Roots:  # the caller's continuation of the first condition
        return [] if mach_guess is None else [(float(T[0]), float(alt[0]), float(mach_guess))]

    if workers > 1 and T.size > 1:  # contiguous shares, each continued on its own
        with ThreadPoolExecutor(workers) as pool:

            def share(idx: np.ndarray) -> list[FlutterPoint]:
                roots = first_roots() if idx.size and idx[0] == 0 else []
                return [solve(int(i), roots) for i in idx]

            shares = pool.map(share, np.array_split(np.arange(T.size), workers))
            points = [pt for part in shares for pt in part]
    else:
        roots = first_roots()
        points = [solve(i, roots) for i in range(T.size)]
    outside = [p for p in points if p.piston_theory_issues]
    if outside:
        example = f"T_ref = {outside[0].t_ref_k:g} K: {outside[0].piston_theory_issues[0]}"
        warnings.warn(
            PistonTheoryWarning(
                f"{model.config.name}: at {len(outside)} of {len(points)} conditions the critical "
                f"Mach lies outside piston theory's range, e.g. {example} (docs/model.md §10); "
                "see piston_theory_valid",
                len(outside),
                len(points),
                example,
            ),
            stacklevel=2,
        )
    if convergence:
        fine = refined_model(model)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            fb = flutter_boundary(
                fine,
                T,
                alt,
                mach_min,
                mach_max,
                n_grid,
                rtol,
                tol,
                block,
                chunk,
                workers,
                skip_single_mode=skip_single_mode,
                method=method,
            )
        points = [
            replace(
                p,
                convergence=Convergence.compare(
                    fine, p.kind, p.mach, p.frequency_hz, q.kind, q.mach, q.frequency_hz
                ),
            )
            for p, q in zip(points, fb.points, strict=True)
        ]
    return FlutterBoundary(tuple(points), model.config.name)


@dataclass(frozen=True)
class _AffineFamily:
    """A(T_ref, M) = A0 + T_ref AT + sum_j s_j(M) Aj at an atmosphere (p_inf, a_inf): the
    state matrix of :meth:`hsvcs.model.system.ReducedModel.state_matrix` from the model's
    :class:`hsvcs.model.system.AffineStateSpace` (a weighted sum of precomputed arrays),
    with ds_j/dM for the Newton steps of :func:`_continued_root`. Per power p of piston
    theory, with q = gamma p_inf M^2 / 2: stiffness s = 2 gamma p_inf k_p M^(p+1), damping
    s / (M a_inf)."""

    A0: np.ndarray
    AT: np.ndarray
    Aj: np.ndarray
    powers: tuple[int, ...]
    k: tuple[float, ...]
    gamma: float

    @classmethod
    def of(cls, model: ReducedModel) -> _AffineFamily:
        af, N = model.affine, 2 * model.n
        return cls(
            af.AB0[:, :N],
            af.ABT[:, :N],
            af.ABj[:, :, :N],
            af.powers,
            af.k,
            model.config.discretization.gamma,
        )

    def matrices(
        self, t_ref: np.ndarray, machs: np.ndarray, p_inf: np.ndarray, a_inf: np.ndarray
    ) -> np.ndarray:
        """A for each condition (t_ref, p_inf, a_inf: (c,)) and Mach (nM,): (c, nM, N, N)."""
        M = machs[None, :]
        s = []
        for p, kp in zip(self.powers, self.k, strict=True):
            c = 2.0 * self.gamma * p_inf[:, None] * kp * M ** (p + 1)
            s += [c, c / (M * a_inf[:, None])]
        base = self.A0 + t_ref[:, None, None] * self.AT
        return base[:, None] + np.tensordot(np.stack(s, axis=-1), self.Aj, 1)

    @overload
    def scalars(self, mach: float, p_inf: float, a_inf: float) -> tuple[np.ndarray, np.ndarray]: ...
    @overload
    def scalars(
        self, mach: float, p_inf: float, a_inf: float, second: Literal[True]
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]: ...
    def scalars(self, mach: float, p_inf: float, a_inf: float, second: bool = False) -> Any:
        """(s_j(M), ds_j/dM), each (m,), and with ``second`` d^2 s_j / dM^2."""
        s, d, d2 = [], [], []
        for p, kp in zip(self.powers, self.k, strict=True):
            c = 2.0 * self.gamma * p_inf * kp * mach ** (p + 1)
            s += [c, c / (mach * a_inf)]
            d += [(p + 1) * c / mach, p * c / (mach * mach * a_inf)]
            d2 += [(p + 1) * p * c / mach**2, p * (p - 1) * c / (mach**3 * a_inf)]
        if second:
            return np.array(s), np.array(d), np.array(d2)
        return np.array(s), np.array(d)


@lru_cache(maxsize=4096)
def _atmosphere_at(altitude_m: float) -> tuple[float, float]:
    p, _, a, _ = standard_atmosphere(altitude_m)
    return float(p), float(a)


def _atmosphere(alt: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(p_inf [Pa], a_inf [m/s]) of the standard atmosphere at each altitude [m] (1-D): a
    few distinct altitudes (a sweep, a trajectory's rows one at a time) from a cache, many
    in one vectorized call (the ISA costs about 1 ms a call either way)."""
    u, inverse = np.unique(alt, return_inverse=True)
    if u.size > 8:
        p, _, a, _ = standard_atmosphere(alt)
        return np.asarray(p, dtype=float), np.asarray(a, dtype=float)
    pa = np.array([_atmosphere_at(float(h)) for h in u])
    inverse = inverse.ravel()
    return pa[inverse, 0], pa[inverse, 1]


def _predict(
    history: list[tuple[float, float, float]], t_ref: float, altitude: float
) -> float | None:
    """The root at (``t_ref``, ``altitude``) continued from the previous conditions
    ``history`` [(T_ref, altitude, root)]: linear in T_ref through the last two when they and
    this one share the altitude (a sweep in temperature), else the last root (a trajectory's
    rows); None without one."""
    if not history:
        return None
    t1, a1, m1 = history[-1]
    if len(history) == 1:
        return m1
    t0, a0, m0 = history[-2]
    if not (a0 == a1 == altitude) or t0 == t1:
        return m1
    return m1 + (m1 - m0) * (t_ref - t1) / (t1 - t0)


NEWTON_MAX = 60
"""Safeguarded Newton steps of :func:`_continued_root` before it gives up (bisection alone
needs log2(100 / rtol) ~ 20 to close a grid step)."""


def _continued_root(
    family: _AffineFamily,
    system: PlateFlutterSystem,
    bracket: tuple[float, float],
    growth: tuple[float, float],
    guess: float | None,
    rtol: float,
    tol: float,
    skip_single_mode: bool,
) -> InstabilityResult | None:
    """The crossing of g(M) = max Re(lambda) in the grid bracket (g(lo) < 0 < g(hi)) by a
    safeguarded Newton iteration on the critical eigenvalue (``method="fast"`` of
    :func:`flutter_boundary`).

    Starts at ``guess`` (continued from the previous temperatures) if it lies inside the
    bracket, else at the secant point of the grid values ``growth``. Each step: one
    eigendecomposition, the bracket shrunk to the sign of g, then Newton with
    dRe(lambda_c)/dM = Re(w_c A'(M) v_c) (w_c the row of V^-1 of the critical root), pushed
    on by a quarter of the final width so that the next point lands across the root; a step
    outside the bracket bisects instead. Ends when the bracket [lo, hi], on which g
    changes sign, is narrower than ``rtol / 100`` of lo. Its unstable end hi is reported,
    within rtol / 100 of a root (brentq's is within rtol), with the root of largest real
    part there: the root that crossed, also where max Re jumps steeply (a real root
    emerging near buckling, which brentq's wider stop can miss).
    None (the caller falls back to brentq) if a single-mode root is to be skipped or the
    iteration does not close.
    """
    lo, hi = bracket
    g_lo, g_hi = growth
    p_inf, a_inf = cast(float, system.p_inf), cast(float, system.a_inf)
    base = family.A0 + system.t_ref * family.AT
    xtol = 0.01 * rtol * lo
    x = guess if guess is not None and lo < guess < hi else lo - g_lo * (hi - lo) / (g_hi - g_lo)
    e = np.zeros(base.shape[0])
    flat = family.Aj.reshape(family.Aj.shape[0], -1)  # (m, N * N): A = base + s @ flat
    top = None  # the eigendecomposition at hi, once evaluated
    count = 0
    while count < NEWTON_MAX:
        count += 1
        s, ds = family.scalars(x, p_inf, a_inf)
        A = base + (s @ flat).reshape(base.shape)
        lam, V = np.linalg.eig(A)
        gmax = float(lam.real.max())
        if gmax > 0.0:
            hi, top = x, (A, lam, V)
        else:
            lo = x
        if hi - lo <= xtol:
            break
        c = _critical_index(lam, tol)
        e[:] = 0.0
        e[c] = 1.0
        try:
            w = np.linalg.solve(V.T, e)  # row c of V^-1
            slope = float(np.real(ds @ ((family.Aj @ V[:, c]) @ w)))  # Re w A'(M) v_c
        except np.linalg.LinAlgError:
            slope = math.nan
        xn = math.nan
        if slope > 0.0 and math.isfinite(slope):
            step = -gmax / slope
            xn = x + step + math.copysign(0.25 * xtol, step)
        x = xn if lo < xn < hi else 0.5 * (lo + hi)
    else:
        return None
    if top is None:  # every point evaluated was stable: the bracket closed onto hi
        count += 1
        A = base + (family.scalars(hi, p_inf, a_inf)[0] @ flat).reshape(base.shape)
        lam, V = np.linalg.eig(A)
    else:
        A, lam, V = top
    n = system.n_dof
    lam_c, v, part, cplx = _critical_of(A, lam, V, n, tol)
    cls = _classify_with(A, lam, lam_c, v, n, structural=system.structural_damping)
    if skip_single_mode and cls.label == "single_mode":
        return None
    return InstabilityResult(
        "flutter" if cplx else "divergence",
        float(hi),
        abs(lam_c.imag) / (2 * math.pi),
        **_root(lam_c, v, part),
        bracket=bracket,
        rtol=rtol,
        n_eig=count,
        classification=cls,
    )


MARCH_SAFETY = 4.0
"""The adaptive march (``method="fast"``, :func:`_adaptive_march`) bounds each root's real part
by its tangent plus this many times the curvature observed on the step before."""
MARCH_GROWTH = 8.0
"""... and takes no step longer than this many times the step before."""
MARCH_OVERSHOOT = 1.02
"""A step aimed at the critical root's predicted crossing goes this factor past it ..."""
MARCH_PAST = 1e-3
"""... or, aimed at the root continued from the previous conditions (:func:`_predict`), this
fraction of its Mach past it."""


@dataclass(frozen=True)
class _March:
    """Outcome of :func:`_adaptive_march`: the points evaluated (Mach, shifted growth h), the
    bracket (lo, hi) of the first sign change with (g_lo, g_hi) and the predicted crossing
    (None: stable up to mach_max), and the eigenvalue problems solved."""

    machs: np.ndarray
    growth: np.ndarray
    bracket: tuple[float, float] | None
    g: tuple[float, float]
    guess: float | None
    n_eig: int


def _slopes(
    family: _AffineFamily, base: np.ndarray, flat: np.ndarray, x: float, p: float, a: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Eigenvalues lambda_i [1/s] of A(x), their exact slopes dlambda_i/dM = (W A'(M) V)_ii
    [1/s per unit Mach] (V right eigenvectors, W = V^-1 the left ones) and second derivatives
    lambda_i'' [1/s per Mach^2] (second-order perturbation theory: large where two roots come
    close)."""
    N = base.shape[0]
    pieces = (np.array(family.scalars(x, p, a, second=True)) @ flat).reshape(3, N, N)
    lam, V = np.linalg.eig(base + pieces[0])
    # [W A' V, W A'' V] = V^-1 [A' V, A'' V] in one solve
    Y = np.linalg.solve(V, np.concatenate((pieces[1] @ V, pieces[2] @ V), axis=1))
    B = Y[:, :N]  # W A' V
    gap = lam[:, None] - lam[None, :]
    np.fill_diagonal(gap, np.inf)
    # second-order perturbation theory: lambda_i'' = (W A'' V)_ii + 2 sum_j B_ij B_ji / gap_ij
    d2 = np.diagonal(Y[:, N:]) + 2.0 * (B * B.T / gap).sum(axis=1)
    return lam, np.diagonal(B).copy(), d2


def _reach(r: np.ndarray, rp: np.ndarray, kappa: float) -> np.ndarray:
    """Distance [Mach] at which r + rp d + kappa d^2 / 2 (each r < 0) first reaches 0, inf if
    never (the stable root form of the quadratic)."""
    den = rp + np.sqrt(rp * rp - 2.0 * kappa * r)
    return np.divide(-2.0 * r, den, out=np.full(r.shape, np.inf), where=den > 0.0)


def _adaptive_march(
    family: _AffineFamily,
    system: PlateFlutterSystem,
    mach_min: float,
    mach_max: float,
    step0: float,
    predicted: float | None,
    tol: float,
    max_points: int,
) -> _March | None:
    """The march of ``method="fast"``: from ``mach_min`` up, each step as long as every root is
    predicted stable over it (weaker than the grid's guarantee; docs/analysis.md, "Methods").

    At each point the eigenvalues with their exact first and second Mach derivatives
    (:func:`_slopes`); each root's real part is bounded by r + r' d + S kappa d^2 / 2
    (S = MARCH_SAFETY; kappa the largest |Re lambda''| of any root: at this point, or observed
    over the step before, from the prediction error and the change of slope of the roots
    matched by assignment, whichever is larger), and the step ends where the first bound
    reaches 0, at most MARCH_GROWTH x the step before (``step0``, the grid spacing, before the
    first). Where the critical root's own best estimate of its crossing (S = 1, or
    ``predicted``, the root continued from the previous conditions, if nearer) is near (within
    twice its bounded step, or continued) and the other roots' bounds reach beyond it, the step
    aims past it (MARCH_OVERSHOOT, MARCH_PAST). Ends at the first point with h > 0 (the bracket
    and a guess of the root from the top, with its r' and r''), or at ``mach_max`` (stable).
    None (the caller marches the grid) if the start is unstable or marginal (max Re >= 0: the
    bound needs a margin), an eigenvector basis is singular, or ``max_points`` are spent.
    """
    p, a = cast(float, system.p_inf), cast(float, system.a_inf)
    base = family.A0 + system.t_ref * family.AT
    flat = family.Aj.reshape(family.Aj.shape[0], -1)
    xs: list[float] = []
    hs: list[float] = []
    x, d_prev = mach_min, step0
    lam = dlam = None
    g_prev, guess = math.nan, None
    while len(xs) < max_points:
        try:
            lam1, dlam1, d2lam1 = _slopes(family, base, flat, x, p, a)
        except np.linalg.LinAlgError:
            return None
        kappa = float(np.abs(d2lam1.real).max())
        if not math.isfinite(kappa):
            return None
        g1 = float(lam1.real.max())
        h1 = g1 - tol * float(np.abs(lam1).max())
        xs.append(x)
        hs.append(h1)
        if lam is not None:
            assert dlam is not None
            pred = lam + dlam * d_prev
            rows, cols = linear_sum_assignment(np.abs(pred[:, None] - lam1[None, :]))
            err = np.abs(lam1[cols].real - pred[rows].real).max()
            bend = np.abs(dlam1[cols].real - dlam[rows].real).max()
            kappa = max(kappa, 2.0 * err / d_prev**2, bend / d_prev)
        if h1 > 0.0:
            if len(xs) == 1:
                return None
            # from the top back to the crossing of its critical root (largest real part,
            # largest Im among ties): its real part r + r' e + r'' e^2 / 2 = 0, the root e < 0
            # nearest the top; Newton's -r / r' without a real one
            c = _critical_index(lam1, tol)
            r1, s1 = float(lam1[c].real), float(dlam1[c].real)
            kc = float(d2lam1[c].real)
            disc = s1 * s1 - 2.0 * kc * r1
            if s1 > 0.0 and disc >= 0.0:
                guess = x - 2.0 * r1 / (s1 + math.sqrt(disc))
            elif s1 > 0.0:
                guess = x - r1 / s1
            return _March(np.array(xs), np.array(hs), (xs[-2], x), (g_prev, g1), guess, len(xs))
        if g1 >= 0.0 or x >= mach_max:
            if g1 >= 0.0:
                return None
            break
        up = lam1.imag >= 0.0
        r, rp = lam1.real[up], dlam1.real[up]
        room = mach_max - x
        cap = min(MARCH_GROWTH * d_prev, room)
        guess = None
        safe = _reach(r, rp, MARCH_SAFETY * kappa)
        c = int(np.argmin(safe))
        cross = float(_reach(r[c : c + 1], rp[c : c + 1], kappa)[0])  # S = 1
        near, aim = cross <= 2.0 * float(safe[c]), MARCH_OVERSHOOT * cross
        if predicted is not None and x < predicted <= x + cross:  # continued from before
            near, aim, cross = True, predicted * (1.0 + MARCH_PAST) - x, predicted - x
        others = float(np.partition(safe, 1)[1]) if safe.size > 1 else math.inf
        if near and aim <= min(others, cap):
            d, guess = aim, x + cross
        else:
            d = min(float(safe[c]), cap)
        lam, dlam, g_prev, d_prev = lam1, dlam1, g1, d
        x = min(x + d, mach_max)
    else:
        return None
    return _March(np.array(xs), np.array(hs), None, (math.nan, math.nan), None, len(xs))


def _check_search(mach_min: float, mach_max: float) -> None:
    """RangeError unless 1 <= mach_min < mach_max <= 1000 (finite)."""
    MACH_INPUT.check("mach_min", mach_min)
    MACH_MAX_SEARCH.check("mach_max", mach_max)
    if not mach_max > mach_min:
        raise RangeError(f"mach_max = {mach_max!r} must exceed mach_min = {mach_min!r}")


def flutter_point(
    model: ReducedModel, t_ref: float, altitude_m: float = THESIS_ALTITUDE_M, **kwargs: Any
) -> FlutterPoint:
    """:func:`flutter_boundary` at a single T_ref [K] and altitude [m]."""
    return flutter_boundary(model, t_ref, altitude_m, **kwargs)[0]


@dataclass(frozen=True)
class CriticalTemperature:
    """Lowest T_ref [K] at which the plate goes unstable at a fixed Mach and altitude.

    kind : "flutter" | "divergence" (crossing at ``t_ref_k``), "unstable_cold"
        (already unstable at T_ref = t_min), "stable" (stable up to ``t_max``).
    """

    mach: float
    altitude_m: float
    kind: str
    t_ref_k: float | None
    frequency_hz: float | None
    t_max: float
    result: CriticalParameterResult = field(repr=False)
    convergence: Convergence | None = None

    @property
    def converged(self) -> bool | None:
        return None if self.convergence is None else self.convergence.converged

    def as_dict(self) -> dict:
        return {
            "mach": self.mach,
            "altitude_m": self.altitude_m,
            "kind": self.kind,
            "t_ref_k": self.t_ref_k,
            "frequency_hz": self.frequency_hz,
            "t_max_k": self.t_max,
            "convergence": None if self.convergence is None else self.convergence.as_dict(),
            "converged": self.converged,
        }


def critical_t_ref(
    model: ReducedModel,
    mach: float,
    altitude_m: float = THESIS_ALTITUDE_M,
    t_min: float = 0.0,
    t_max: float | None = None,
    n_grid: int = 41,
    rtol: float = 1e-4,
    tol: float = DEFAULT_TOL,
    *,
    convergence: bool = False,
) -> CriticalTemperature:
    """Critical T_ref [K] at Mach ``mach`` and altitude [m] (docs/model.md §9 reversed).

    Brackets on ``linspace(t_min, t_max, n_grid)`` and refines with brentq
    (:func:`hsvcs.analysis.flutter.critical_parameter`). ``t_max`` defaults to 1.5 x
    the model's buckling T_ref (500 K when the profile cannot buckle it).
    ``convergence``: attach the :class:`Convergence` of the critical T_ref and frequency
    (the refined model searched over the same range).
    """
    mach = MACH_INPUT.check("mach", mach)
    altitude_m = ALTITUDE.check("altitude_m", altitude_m)
    t_min = DELTA_T.check("t_min", t_min)
    if t_max is None:
        tb = model.buckling_t_ref
        t_max = 500.0 if tb is None else 1.5 * tb
    t_max = DELTA_T.check("t_max", t_max)
    if not t_max > t_min:
        raise RangeError(f"t_max = {t_max:g} K must exceed t_min = {t_min:g} K")
    warn_validity(mach, model.config.airfoil.thickness_ratio, model.alpha, model.theory)
    system = PlateFlutterSystem(model, 0.0, altitude_m)
    q, a = float(system.q_inf(mach)), cast(float, system.a_inf)
    res = critical_parameter(
        lambda T: model.state_matrix(mach, q, a, T), t_min, t_max, n_grid, rtol, tol, n_dof=model.n
    )
    kind = {"unstable_at_min": "unstable_cold"}.get(res.kind, res.kind)
    conv = None
    if convergence:
        fine = refined_model(model)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            r = critical_t_ref(fine, mach, altitude_m, t_min, t_max, n_grid, rtol, tol)
        conv = Convergence.compare(
            fine, kind, res.value, res.frequency_hz, r.kind, r.t_ref_k, r.frequency_hz
        )
    return CriticalTemperature(
        float(mach), float(altitude_m), kind, res.value, res.frequency_hz, float(t_max), res, conv
    )


@dataclass(frozen=True)
class TrajectoryMargin:
    """Flutter margin along a trajectory; arrays of the trajectory's length.

    mach_flutter : M_flutter(T_ref, altitude) [-]; 0 where buckled (unstable at
        any Mach), NaN where stable up to the search's mach_max.
    margin : M_flutter / M - 1 [-]; negative = unstable at the flight point;
        -1 where buckled, +inf where stable up to mach_max.
    """

    time_s: np.ndarray
    mach: np.ndarray
    altitude_m: np.ndarray
    t_ref_k: np.ndarray
    kind: list[str]
    mach_flutter: np.ndarray
    frequency_hz: np.ndarray
    margin: np.ndarray
    mach_max: float
    convergence: Convergence | None = None  # the point whose flutter Mach changes most


def flutter_margin(kind: str, mach_flutter: float | None, mach: float) -> float:
    """Flutter margin ``M_flutter / M - 1`` [-]: -1 when buckled (unstable at any
    Mach), +inf when stable up to the search's top, negative when unstable at M."""
    if kind == "buckled":
        return -1.0
    if mach_flutter is None or not math.isfinite(mach_flutter):
        return math.inf
    return mach_flutter / mach - 1.0


def check_times(what: str, time_s: np.ndarray) -> np.ndarray:
    """``time_s`` [s] as a float array; RangeError naming the first sample before its
    predecessor (a trajectory's times must not decrease)."""
    t = check_array(what, time_s, Range(unit="s")).ravel()
    back = np.flatnonzero(np.diff(t) < 0)
    if back.size:
        i = int(back[0]) + 1
        raise RangeError(
            f"{what}[{i}] = {t[i]:g} s is before {what}[{i - 1}] = {t[i - 1]:g} s "
            "(allowed: non-decreasing times)"
        )
    return t


def trajectory_margin(
    model: ReducedModel,
    time_s: np.ndarray,
    mach: np.ndarray,
    altitude_m: np.ndarray,
    t_ref_k: np.ndarray,
    mach_max: float = MACH_MAX,
    alpha_rad: np.ndarray | None = None,
    **kwargs,
) -> TrajectoryMargin:
    """Flutter margin ``M_flutter(T_ref, altitude) / M - 1`` at every trajectory point.

    Times must not decrease (:func:`check_times`). Repeated (T_ref, altitude) pairs are
    solved once. The Mach search runs to
    at least 1.5 x the largest flight Mach, so a point flown above ``mach_max``
    cannot hide an instability. ``kwargs`` go to :func:`flutter_boundary`; with
    ``convergence=True`` the result's ``convergence`` is that of the point whose flutter
    Mach changes most under refinement.

    ``alpha_rad`` [rad, nose up] (per point; local piston theory only, the classical theory
    does not depend on it): each point's edge flow at its own mean incidence, in place of
    ``model.alpha``; the points of one alpha are solved together, as
    ``model.at_incidence(alpha)`` would solve the whole trajectory.
    """
    if alpha_rad is not None:
        check_array("alpha_rad", alpha_rad, ALPHA)  # checked with either theory
    if alpha_rad is not None and model.theory == "local":
        return _margin_per_alpha(
            model, time_s, mach, altitude_m, t_ref_k, mach_max, alpha_rad, kwargs
        )
    t = check_times("time_s", time_s)
    M, h, T = (
        check_array(name, v, rng).ravel()
        for name, v, rng in (
            ("mach", mach, MACH_INPUT),
            ("altitude_m", altitude_m, ALTITUDE),
            ("t_ref_k", t_ref_k, DELTA_T),
        )
    )
    if not (t.size == M.size == h.size == T.size):
        raise RangeError("time_s, mach, altitude_m and t_ref_k must have the same length")
    if t.size == 0:
        raise RangeError("the trajectory is empty")
    mach_max = max(MACH_MAX_SEARCH.check("mach_max", mach_max), 1.5 * float(M.max()))
    pairs, first, inverse = np.unique(
        np.column_stack([T, h]), axis=0, return_index=True, return_inverse=True
    )
    # in trajectory order, so that each condition continues from the row before (speed only)
    order = np.argsort(first, kind="stable")
    pairs, inverse = pairs[order], np.argsort(order)[inverse.ravel()]
    fb = flutter_boundary(model, pairs[:, 0], pairs[:, 1], mach_max=mach_max, **kwargs)
    conv = None
    estimates = [p.convergence for p in fb.points if p.convergence is not None]
    if estimates:
        conv = max(estimates, key=lambda c: (c.value_change, c.frequency_change))
    kinds = [fb[int(j)].kind for j in inverse]
    mf = fb.mach[inverse]
    margin = np.array([flutter_margin(k, m, mi) for k, m, mi in zip(kinds, mf, M, strict=True)])
    mf[np.array([k == "buckled" for k in kinds])] = 0.0
    return TrajectoryMargin(t, M, h, T, kinds, mf, fb.frequency_hz[inverse], margin, mach_max, conv)


def _margin_per_alpha(
    model: ReducedModel,
    time_s: np.ndarray,
    mach: np.ndarray,
    altitude_m: np.ndarray,
    t_ref_k: np.ndarray,
    mach_max: float,
    alpha_rad: np.ndarray,
    kwargs: dict[str, Any],
) -> TrajectoryMargin:
    """:func:`trajectory_margin` with a mean incidence per point: one call per distinct
    alpha on its points (same Mach search top for all), merged in trajectory order."""
    t = check_times("time_s", time_s)
    a = check_array("alpha_rad", alpha_rad, ALPHA).ravel()
    M = check_array("mach", mach, MACH_INPUT).ravel()
    if a.size != t.size:
        raise RangeError("alpha_rad must have the length of time_s")
    if M.size == 0:
        raise RangeError("the trajectory is empty")
    top = max(MACH_MAX_SEARCH.check("mach_max", mach_max), 1.5 * float(M.max()))
    cols = [np.asarray(v, dtype=float).ravel() for v in (time_s, mach, altitude_m, t_ref_k)]
    parts = []
    for alpha in np.unique(a):
        rows = np.flatnonzero(a == alpha)
        at = model.at_incidence(float(alpha))
        ti, mi, hi, tr = (c[rows] for c in cols)
        parts.append((rows, trajectory_margin(at, ti, mi, hi, tr, top, **kwargs)))
    kind: list[str] = [""] * t.size
    out = {f: np.empty(t.size) for f in ("mach_flutter", "frequency_hz", "margin")}
    for rows, r in parts:
        for f, v in out.items():
            v[rows] = getattr(r, f)
        for j, k in zip(rows, r.kind, strict=True):
            kind[int(j)] = k
    estimates = [r.convergence for _, r in parts if r.convergence is not None]
    conv = max(estimates, key=lambda c: (c.value_change, c.frequency_change)) if estimates else None
    mf, freq, margin = out["mach_flutter"], out["frequency_hz"], out["margin"]
    return TrajectoryMargin(t, M, cols[2], cols[3], kind, mf, freq, margin, top, conv)


def plate_loci(
    model: ReducedModel,
    t_ref: float,
    machs: np.ndarray,
    altitude_m: float = THESIS_ALTITUDE_M,
    n_branches: int | None = None,
) -> Loci:
    """Eigenvalue loci against Mach at T_ref [K] and altitude [m]: one root of each
    conjugate pair (:meth:`hsvcs.analysis.flutter.Loci.upper_half`, n = model.n branches), tracked.

    ``n_branches``: keep only the ``n_branches`` branches with the lowest mean frequency
    (None or 0: all), in that order.
    """
    machs = check_array("machs", machs, MACH_INPUT)
    lc = loci(
        PlateFlutterSystem(
            model, DELTA_T.check("t_ref", t_ref), ALTITUDE.check("altitude_m", altitude_m)
        ),
        machs,
    )
    up = lc.upper_half()
    order = np.argsort(np.abs(up.eigenvalues.imag).mean(axis=0), kind="stable")
    if n_branches:
        order = order[:n_branches]
    return Loci(up.machs, up.eigenvalues[:, order])
