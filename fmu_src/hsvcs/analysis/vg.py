"""Aeroelastic branches tracked by eigenvector correlation: V-g and V-f data.

Every root of the p-method's state matrix A(p) (p = Mach at an altitude, or the dynamic
pressure at a Mach) is followed over p by the modal assurance criterion (MAC) between the
state eigenvectors of consecutive steps, not by sorting eigenvalues:

    MAC(u, v) = |u^H v|^2 / (|u|^2 |v|^2),

and the assignment between steps maximizes the summed MAC (Hungarian algorithm). A step is
*ambiguous* when an assigned MAC is below ``mac_min`` or swapping two branches' assignments
would lose less than ``margin`` of summed MAC. The step is then halved; if both halves
assign as the whole step did (branches that stay alike, such as the two of a coalesced
pair), both are kept, else each half is resolved in turn (up to ``max_halvings`` times),
so the branches are followed through veering and coalescence; a step still ambiguous at
the finest step is flagged (``ambiguous``).

Of each conjugate pair one root is kept: the ``n_dof`` roots with the largest imaginary part
(real roots, larger real part first, fill in), as in :meth:`hsvcs.analysis.flutter.Loci.upper_half`.

Each branch is labelled by the cold mode it starts from: the tracking begins at the cold
plate without flow (T_ref = 0, q = 0), whose state eigenvectors are the cold modes
themselves (modal coordinates, M = I), continues at no flow to the heated plate
(T_ref: 0 -> t_ref), then along the straight path from the heated plate without flow to
A(p_first) (homotopy s: 0 -> 1), and finally over p. The matrices are the model's own
(:meth:`hsvcs.model.system.ReducedModel.state_matrix`, the same as the p-method of
:mod:`hsvcs.analysis.boundary`), so any term the state space carries (structural damping
among them) is in the branches.

V-g convention (NASTRAN): g = 2 Re(lambda) / |Im(lambda)| [-], negative = damped; a branch
with modal damping ratio zeta at zero airspeed has g = -2 zeta / sqrt(1 - zeta^2). Real
roots have g = +-inf. A branch's *flutter crossing* is where Re(lambda) rises through 0
(to the tolerance of :mod:`hsvcs.analysis.flutter`), refined by brentq on that branch's real
part (the branch followed by MAC inside the bracket): the crossing of the first branch to
go unstable is the p-method's root.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, cast

import numpy as np
from scipy.optimize import linear_sum_assignment

from ..model.atmosphere import THESIS_ALTITUDE_M
from ..model.limits import ALTITUDE, DELTA_T, MACH_INPUT, Q_INF, RangeError, check_array
from ..model.system import ReducedModel
from .boundary import PlateFlutterSystem
from .envelope import FixedMachSystem
from .flutter import DEFAULT_TOL, EigenvalueViews, _brent

__all__ = [
    "G_LINE",
    "MAC_MIN",
    "MAC_MARGIN",
    "BranchCrossing",
    "VgResult",
    "mac_matrix",
    "track_stages",
    "vg_family",
    "vg_mach",
    "vg_q",
    "unstable_branch",
    "write_vg",
]

G_LINE = 0.03
"""Structural damping g that V-g readers compare against (NASTRAN users read 0.02-0.03)."""
MAC_MIN = 0.8
"""Smallest MAC accepted between a branch's eigenvectors at consecutive steps."""
MAC_MARGIN = 0.1
"""Least summed MAC that swapping two branches' assignments must lose for a step to be clear."""
MAX_HALVINGS = 10
"""Most halvings of an ambiguous step."""

StackFn = Callable[[np.ndarray], np.ndarray]


def _upper(lam: np.ndarray, V: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """One root per conjugate pair: the n roots with the largest Im (real roots, larger real
    part first, fill in), with their unit eigenvectors. lam (nP, N), V (nP, N, N)."""
    order = np.lexsort((-lam.real, -lam.imag), axis=-1)[:, :n]
    return np.take_along_axis(lam, order, -1), np.take_along_axis(V, order[:, None, :], -1)


def _eig(stack_fn: StackFn, p: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    A = np.asarray(stack_fn(np.atleast_1d(np.asarray(p, dtype=float))), dtype=float)
    if not np.all(np.isfinite(A)):
        raise ValueError("the state matrices have non-finite entries")
    lam, V = np.linalg.eig(A)
    return _upper(lam, V, n)


def mac_matrix(U: np.ndarray, V: np.ndarray) -> np.ndarray:
    """MAC between the columns of U (N, a) and V (N, b): (a, b), each in [0, 1]."""
    num = np.abs(U.conj().T @ V) ** 2
    den = np.outer(np.sum(np.abs(U) ** 2, axis=0), np.sum(np.abs(V) ** 2, axis=0))
    return num / np.where(den > 0, den, 1.0)


def _assign(
    V0: np.ndarray, V1: np.ndarray, mac_min: float, margin: float
) -> tuple[np.ndarray, bool]:
    """Columns of V1 in the order of V0's branches (largest summed MAC), and whether the
    assignment is clear: every assigned MAC >= mac_min, and swapping any two assignments
    loses at least ``margin`` of summed MAC."""
    mac = mac_matrix(V0, V1)
    rows, perm = linear_sum_assignment(-mac)  # rows = 0..n-1 (square)
    P = mac[:, perm]
    d = np.diag(P)
    gain = d[:, None] + d[None, :] - P - P.T
    np.fill_diagonal(gain, np.inf)
    clear = bool(np.all(d >= mac_min) and gain.min() >= margin)
    return perm, clear


@dataclass
class _Path:
    p: list[float] = field(default_factory=list)
    lam: list[np.ndarray] = field(default_factory=list)
    V: list[np.ndarray] = field(default_factory=list)
    ambiguous: list[bool] = field(default_factory=list)
    n_eig: int = 0


def _follow(
    stack_fn: StackFn,
    grid: np.ndarray,
    n: int,
    V_start: np.ndarray | None,
    mac_min: float,
    margin: float,
    max_halvings: int,
) -> _Path:
    """Track the n upper roots of stack_fn over ``grid`` (ordered as V_start's columns if
    given), halving ambiguous steps."""
    lam_g, V_g = _eig(stack_fn, grid, n)
    out = _Path(n_eig=grid.size)
    if V_start is not None:
        perm, clear = _assign(V_start, V_g[0], mac_min, margin)
        lam0, V0 = lam_g[0][perm], V_g[0][:, perm]
    else:
        lam0, V0, clear = lam_g[0], V_g[0], True
    out.p.append(float(grid[0]))
    out.lam.append(lam0)
    out.V.append(V0)
    out.ambiguous.append(not clear)

    def keep(p1: float, lam1: np.ndarray, V1: np.ndarray, perm: np.ndarray, amb: bool) -> None:
        out.p.append(p1)
        out.lam.append(lam1[perm])
        out.V.append(V1[:, perm])
        out.ambiguous.append(amb)

    def advance(p0: float, V0: np.ndarray, p1: float, lam1, V1, depth: int) -> None:
        perm, clear = _assign(V0, V1, mac_min, margin)
        if clear or depth >= max_halvings:
            keep(p1, lam1, V1, perm, not clear)
            return
        pm = 0.5 * (p0 + p1)
        lm, Vm = _eig(stack_fn, np.array([pm]), n)
        out.n_eig += 1
        perm_a, _ = _assign(V0, Vm[0], mac_min, margin)
        perm_b, _ = _assign(Vm[0][:, perm_a], V1, mac_min, margin)
        if np.array_equal(perm_b, perm):
            # the two half steps agree with the whole step (branches that stay alike,
            # e.g. the two of a coalesced pair): accept both
            keep(pm, lm[0], Vm[0], perm_a, False)
            keep(p1, lam1, V1, perm, False)
            return
        advance(p0, V0, pm, lm[0], Vm[0], depth + 1)
        advance(pm, out.V[-1], p1, lam1, V1, depth + 1)

    for k in range(1, grid.size):
        advance(float(grid[k - 1]), out.V[-1], float(grid[k]), lam_g[k], V_g[k], 0)
    return out


def track_stages(
    stages: Sequence[tuple[StackFn, np.ndarray]],
    n_dof: int,
    mac_min: float = MAC_MIN,
    margin: float = MAC_MARGIN,
    max_halvings: int = MAX_HALVINGS,
) -> tuple[_Path, np.ndarray, int]:
    """Follow the n_dof upper roots through consecutive stages (stack function, grid); each
    stage starts where the previous one ended. Returns the last stage's path, the cold-mode
    label of every branch (the displacement coordinate that dominates its eigenvector at the
    first point of the first stage, assigned one to one) and the eigenvalue problems solved."""
    if not stages:
        raise ValueError("track_stages needs at least one stage")
    V: np.ndarray | None = None
    labels = np.arange(n_dof)
    n_eig = 0
    path = _Path()
    for i, (fn, grid) in enumerate(stages):
        grid = np.atleast_1d(np.asarray(grid, dtype=float))
        path = _follow(fn, grid, n_dof, V, mac_min, margin, max_halvings)
        n_eig += path.n_eig
        if i == 0:
            q = np.abs(path.V[0][:n_dof]) ** 2
            rows, cols = linear_sum_assignment(-q)  # rows: coordinate, cols: branch
            labels = np.empty(n_dof, dtype=int)
            labels[cols] = rows
        V = path.V[-1]
    return path, labels, n_eig


@dataclass(frozen=True)
class BranchCrossing:
    """Where one branch's Re(lambda) rises through 0.

    branch : column of :attr:`VgResult.eigenvalues`; cold_mode : the cold mode it starts
    from (0-based); value : the parameter there (Mach, or q_inf [Pa]); eigenvalue [1/s];
    frequency_hz : |Im| / 2 pi [Hz] (0: a real root, divergence)."""

    branch: int
    cold_mode: int
    value: float
    eigenvalue: complex
    frequency_hz: float

    def as_dict(self) -> dict:
        return {
            "cold_mode": self.cold_mode + 1,
            "value": self.value,
            "frequency_hz": self.frequency_hz,
            "kind": "flutter" if self.frequency_hz > 0 else "divergence",
        }


@dataclass(frozen=True)
class VgResult(EigenvalueViews):
    """Tracked branches over a parameter (Mach or dynamic pressure).

    parameter : "mach" or "q_inf"; unit : "" or "Pa"; values (nP,) the parameter at every
    tracked point (the grid with the points of refined steps inserted); eigenvalues
    (nP, n) [1/s], column j = branch j, sorted by cold mode; cold_modes (n,) 0-based;
    crossings : every branch's Re = 0 crossings, by value; unstable_at_start : cold modes
    of branches already unstable at the first point; ambiguous (nP,) : steps whose MAC
    assignment stayed ambiguous at the finest step; context : what the matrices were
    taken at (t_ref_k, altitude_m or mach).
    """

    parameter: str
    unit: str
    values: np.ndarray
    eigenvalues: np.ndarray
    cold_modes: np.ndarray
    crossings: tuple[BranchCrossing, ...]
    unstable_at_start: tuple[int, ...]
    ambiguous: np.ndarray
    n_eig: int
    context: dict[str, Any] = field(default_factory=dict)
    end_vectors: np.ndarray | None = field(default=None, repr=False)

    @property
    def damping_g(self) -> np.ndarray:
        """g = 2 Re / |Im| [-] (V-g convention; +-inf for real roots), (nP, n)."""
        re, im = self.eigenvalues.real, np.abs(self.eigenvalues.imag)
        with np.errstate(divide="ignore", invalid="ignore"):
            g = np.where(im > 0, 2 * re / np.where(im > 0, im, 1.0), np.copysign(np.inf, re))
        return g

    @property
    def first_crossing(self) -> BranchCrossing | None:
        return self.crossings[0] if self.crossings else None

    def column(self, cold_mode: int) -> int:
        """Column of the branch that starts from ``cold_mode`` (0-based)."""
        hit = np.flatnonzero(self.cold_modes == cold_mode)
        if hit.size == 0:
            raise KeyError(f"no branch starts from cold mode {cold_mode + 1}")
        return int(hit[0])

    def as_dict(self) -> dict:
        """JSON-ready summary (values per branch: see :func:`write_vg`'s CSV)."""
        first = self.first_crossing
        return {
            "parameter": self.parameter,
            "unit": self.unit,
            **self.context,
            "n_points": int(self.values.size),
            "n_ambiguous_steps": int(self.ambiguous.sum()),
            "first_crossing": None if first is None else first.as_dict(),
            "unstable_at_start": [k + 1 for k in self.unstable_at_start],
            "branches": [
                {
                    "cold_mode": int(k) + 1,
                    "frequency_hz_start": float(self.frequency_hz[0, j]),
                    "crossings": [c.as_dict() for c in self.crossings if c.branch == j],
                }
                for j, k in enumerate(self.cold_modes)
            ],
        }


def _threshold(lam: np.ndarray, tol: float) -> float:
    return tol * float(np.abs(lam).max())


def _refine(
    stack_fn: StackFn,
    n: int,
    V_lo: np.ndarray,
    lo: float,
    hi: float,
    shift: float,
    rtol: float,
) -> tuple[float, complex, int]:
    """Re = shift crossing of the branch with eigenvector V_lo at ``lo`` on [lo, hi] (the
    branch followed by MAC with V_lo), its eigenvalue there and the eig calls made."""
    count = 0

    def follow(x: float) -> complex:
        nonlocal count
        count += 1
        lx, Vx = _eig(stack_fn, np.array([x]), n)
        return complex(lx[0, int(np.argmax(mac_matrix(V_lo, Vx[0])[0]))])

    def re(x: float) -> float:
        return follow(x).real - shift

    if re(lo) > 0 or re(hi) <= 0:  # not followed cleanly inside the bracket: keep the grid
        root = hi
    else:
        root = _brent(re, lo, hi, rtol)
    return float(root), follow(root), count


def _crossings(
    stack_fn: StackFn,
    path: _Path,
    n: int,
    cold_modes: np.ndarray,
    tol: float,
    rtol: float,
) -> tuple[list[BranchCrossing], list[int], int]:
    p = np.array(path.p)
    lam = np.array(path.lam)
    thr = np.array([_threshold(row, tol) for row in lam])
    above = lam.real > thr[:, None]
    start = [int(cold_modes[j]) for j in np.flatnonzero(above[0])]
    out: list[BranchCrossing] = []
    n_eig = 0
    for j in range(n):
        for k in np.flatnonzero(~above[:-1, j] & above[1:, j]) + 1:
            lo, hi = float(p[k - 1]), float(p[k])
            shift = float(thr[k - 1]) if lam[k - 1, j].real >= 0 else 0.0
            V_lo = path.V[k - 1][:, j : j + 1]
            root, ev, count = _refine(stack_fn, n, V_lo, lo, hi, shift, rtol)
            n_eig += count
            hz = abs(ev.imag) / (2 * math.pi)
            out.append(BranchCrossing(j, int(cold_modes[j]), root, ev, hz))
    out.sort(key=lambda c: c.value)
    return out, start, n_eig


def _result(
    stages: list[tuple[StackFn, np.ndarray]],
    n: int,
    parameter: str,
    unit: str,
    context: dict[str, Any],
    tol: float,
    rtol: float,
) -> VgResult:
    path, labels, n_eig = track_stages(stages, n)
    fn = stages[-1][0]
    order = np.argsort(labels, kind="stable")
    path = _Path(
        path.p,
        [row[order] for row in path.lam],
        [Vk[:, order] for Vk in path.V],
        path.ambiguous,
        path.n_eig,
    )
    labels = labels[order]
    crossings, start, n_cross = _crossings(fn, path, n, labels, tol, rtol)
    return VgResult(
        parameter,
        unit,
        np.array(path.p),
        np.array(path.lam),
        labels,
        tuple(crossings),
        tuple(start),
        np.array(path.ambiguous, dtype=bool),
        n_eig + n_cross,
        context,
        path.V[-1],
    )


def _homotopy(A0: np.ndarray, fn: StackFn, p0: float) -> StackFn:
    A1 = np.asarray(fn(np.array([p0])), dtype=float)[0]

    def stack(s: np.ndarray) -> np.ndarray:
        s = np.asarray(s, dtype=float)[:, None, None]
        return (1.0 - s) * A0 + s * A1

    return stack


N_LEAD = 9
"""Grid points of each lead-in stage (cold -> heated at no flow, no flow -> first point)."""


def vg_family(
    system: Any,
    values: np.ndarray,
    tol: float = DEFAULT_TOL,
    rtol: float = 1e-10,
    parameter: str = "mach",
    unit: str = "",
) -> VgResult:
    """Branches of any StateSpaceFamily (``state_matrices``, ``n_dof``, ``no_flow_matrix``)
    over ``values`` of its parameter, labelled at the system without flow."""
    values = np.atleast_1d(np.asarray(values, dtype=float))
    fn = cast(StackFn, system.state_matrices)
    A0 = np.asarray(system.no_flow_matrix(), dtype=float)
    lead = (_homotopy(A0, fn, float(values[0])), np.linspace(0.0, 1.0, N_LEAD))
    return _result([lead, (fn, values)], int(system.n_dof), parameter, unit, {}, tol, rtol)


def _plate_stages(
    model: ReducedModel, t_ref: float, a_cold: float, fn: StackFn, p0: float, n_lead: int = N_LEAD
) -> list[tuple[StackFn, np.ndarray]]:
    """Cold no-flow -> heated no-flow -> A(p0) lead-in stages (``n_lead`` points each)."""

    def heat(t: np.ndarray) -> np.ndarray:
        return model.state_matrix(1.0, 0.0, a_cold, np.asarray(t, dtype=float))

    A_hot = heat(np.array([t_ref]))[0]
    temps = np.linspace(0.0, t_ref, n_lead) if t_ref != 0.0 else np.array([0.0])
    return [(heat, temps), (_homotopy(A_hot, fn, p0), np.linspace(0.0, 1.0, n_lead))]


def _check_grid(name: str, values: Any, rng: Any) -> np.ndarray:
    v = check_array(name, values, rng).ravel()
    if v.size < 2 or np.any(np.diff(v) <= 0):
        raise RangeError(f"{name} must hold at least 2 increasing values, got {v.size} values")
    return v


def vg_mach(
    model: ReducedModel,
    t_ref: float,
    machs: np.ndarray,
    altitude_m: float = THESIS_ALTITUDE_M,
    tol: float = DEFAULT_TOL,
    rtol: float = 1e-10,
) -> VgResult:
    """Branches over Mach at a constant altitude [m] and T_ref [K] (q = gamma p M^2 / 2,
    the matrices of :class:`hsvcs.analysis.boundary.PlateFlutterSystem`)."""
    machs = _check_grid("machs", machs, MACH_INPUT)
    system = PlateFlutterSystem(
        model, DELTA_T.check("t_ref", t_ref), ALTITUDE.check("altitude_m", altitude_m)
    )
    fn = system.state_matrices
    stages = _plate_stages(model, system.t_ref, cast(float, system.a_inf), fn, float(machs[0]))
    ctx = {"t_ref_k": system.t_ref, "altitude_m": system.altitude_m, "model": model.config.name}
    return _result([*stages, (fn, machs)], model.n, "mach", "", ctx, tol, rtol)


def vg_q(
    model: ReducedModel,
    t_ref: float,
    mach: float,
    q_inf: np.ndarray,
    tol: float = DEFAULT_TOL,
    rtol: float = 1e-10,
) -> VgResult:
    """Branches over the dynamic pressure q_inf [Pa] at a constant Mach and T_ref [K], each
    q at the altitude of the standard atmosphere where gamma p M^2 / 2 = q (its a_inf;
    clipped to the atmosphere's range: :class:`hsvcs.analysis.envelope.FixedMachSystem`)."""
    q_inf = _check_grid("q_inf", q_inf, Q_INF)
    system = FixedMachSystem(model, DELTA_T.check("t_ref", t_ref), MACH_INPUT.check("mach", mach))
    fn = system.state_matrices
    stages = _plate_stages(model, system.t_ref, float(system.a_of(0.0)), fn, float(q_inf[0]))
    ctx = {"t_ref_k": system.t_ref, "mach": system.mach, "model": model.config.name}
    return _result([*stages, (fn, q_inf)], model.n, "q_inf", "Pa", ctx, tol, rtol)


def unstable_branch(
    model: ReducedModel,
    t_ref: float,
    mach: float,
    eigenvector: np.ndarray,
    altitude_m: float = THESIS_ALTITUDE_M,
    mach_min: float = 2.0,
    n_grid: int = 9,
    n_lead: int = 3,
) -> int:
    """The cold mode (0-based) of the tracked branch whose state eigenvector at ``mach``
    matches ``eigenvector`` best (MAC): the branch a p-method root lies on.

    The tracking of :func:`vg_mach` (MAC, ambiguous steps halved up to MAX_HALVINGS times)
    on a coarse grid, ``n_grid`` Machs and ``n_lead`` points per lead-in stage (the
    halvings refine where branches come close; the labels equal those of 33 and 9 points
    on the thesis plates and the issue's design: tests/test_flutter_speed.py), without the
    crossings' refinement."""
    top = float(mach)
    machs = _check_grid(
        "machs", np.linspace(min(float(mach_min), 0.5 * top), top, n_grid), MACH_INPUT
    )
    system = PlateFlutterSystem(
        model, DELTA_T.check("t_ref", t_ref), ALTITUDE.check("altitude_m", altitude_m)
    )
    fn = system.state_matrices
    stages = _plate_stages(
        model, system.t_ref, cast(float, system.a_inf), fn, float(machs[0]), n_lead
    )
    # the tracking of vg_mach without its crossings' refinement (not needed for the label)
    path, labels, _ = track_stages([*stages, (fn, machs)], model.n)
    mac = mac_matrix(np.asarray(eigenvector).reshape(-1, 1), path.V[-1])[0]
    return int(labels[int(np.argmax(mac))])


def write_vg(result: VgResult, out_dir: Any, stem: str) -> list[Any]:
    """Per-branch CSV (parameter, frequency_hz, damping_g, real_per_s) and a JSON summary
    under ``out_dir`` (files ``{stem}_mode{k:02d}.csv``, ``{stem}.json``); returns the paths."""
    import json
    from pathlib import Path

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    col = "mach" if result.parameter == "mach" else "q_inf_pa"
    files: list[Any] = []
    g, f, re = result.damping_g, result.frequency_hz, result.real
    for j, k in enumerate(result.cold_modes):
        path = out / f"{stem}_mode{int(k) + 1:02d}.csv"
        np.savetxt(
            path,
            np.column_stack([result.values, f[:, j], g[:, j], re[:, j]]),
            delimiter=",",
            header=f"{col},frequency_hz,damping_g,real_per_s",
            comments="",
            fmt="%.10g",
        )
        files.append(path)
    js = out / f"{stem}.json"
    js.write_text(json.dumps(result.as_dict(), indent=1) + "\n")
    files.append(js)
    return files
