"""Generic p-method stability analysis of a linear system family A(M).

The system is the first-order form x' = A(M) x of a structure in Ritz or
modal coordinates, x = [q; q_t] (docs/model.md §9):

    A(M) = [[0, I], [-Mass^-1 (K + K_T + K_A(M)), -Mass^-1 C_A(M)]]

Eigenvalues lambda = g + i omega [1/s]; a root is unstable when g > 0. The
frequency of a root is |omega| / (2 pi) [Hz]. Nothing here knows about plates
or airfoils: any object implementing `StateSpaceFamily` plugs in.

Protocol (what a model must provide)
------------------------------------
* ``n_dof: int`` -- number of displacement coordinates q; the state has
  2 n_dof entries, displacements first.
* ``state_matrices(machs: ndarray (nM,)) -> ndarray (nM, 2 n_dof, 2 n_dof)``,
  real, vectorized over Mach, at whatever fixed altitude / temperature the
  model holds.
* optional ``no_flow_matrix() -> ndarray (2 n_dof, 2 n_dof)``: the system
  without aerodynamics (used to detect static instability with no flow,
  i.e. buckling). Without it, `state_matrices` at a tiny Mach is used.

Tolerance convention: a matrix counts as unstable when
``max Re(lambda) > tol * max|lambda|`` (largest magnitude over all roots of
the same matrix, default tol = 1e-9), so that the undamped roots of a
structure with no flow, which lie on the imaginary axis up to round-off,
count as stable, and round-off cannot fake a crossing on the Mach grid. The
crossing itself is refined on the plain growth rate g(M) = max Re(lambda),
so at the reported point g = 0 to the root-finder tolerance, g < 0 just
below and g > 0 just above.

Classification (:func:`classify_root`)
--------------------------------------
Every critical root is labelled "divergence" (real root), "single_mode" (a
complex root whose eigenvector is dominated, participation >= DOMINANCE, by one
coordinate whose own damping, the diagonal entry of Mass^-1 C, is lost: negative or
below DAMPING_FLOOR of the median; a one-degree-of-freedom negative-damping
instability) or "coalescence" (any other complex root: two or more modes merge).
``find_instability(..., skip_single_mode=True)`` reports the first coalescence or
divergence and lists the single-mode crossings below it apart
(``InstabilityResult.skipped``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field, replace
from typing import Any, Literal, Protocol, runtime_checkable

import numpy as np
from scipy.optimize import brentq, linear_sum_assignment

__all__ = [
    "StateSpaceFamily",
    "CallableSystem",
    "InstabilityResult",
    "RootClass",
    "SkippedRoot",
    "classify_root",
    "CriticalParameterResult",
    "CriticalRoot",
    "Loci",
    "EigenvalueViews",
    "stability_exponents",
    "growth_rate",
    "find_instability",
    "critical_parameter",
    "loci",
    "march_grid",
]

_EPS = np.finfo(float).eps
DEFAULT_TOL = 1e-9
"""Relative tolerance on Re(lambda) (times max|lambda|) for 'unstable'."""


@runtime_checkable
class StateSpaceFamily(Protocol):
    """A family of real first-order state matrices A(M), x = [q; q_t]."""

    n_dof: int

    def state_matrices(self, machs: np.ndarray) -> np.ndarray:
        """A(M) for each Mach: (nM,) -> (nM, 2 n_dof, 2 n_dof)."""
        ...


@dataclass(frozen=True)
class CallableSystem:
    """Adapter: a plain callable ``machs -> (nM, N, N)`` as a StateSpaceFamily.

    `n_dof` defaults to N // 2 (set it if the state is not [q; q_t]);
    `no_flow` is an optional (N, N) matrix of the system without flow.
    """

    fn: Callable[[np.ndarray], np.ndarray]
    n_dof: int | None = None
    no_flow: np.ndarray | None = None

    def state_matrices(self, machs: np.ndarray) -> np.ndarray:
        return np.asarray(self.fn(np.asarray(machs, dtype=float)))

    def no_flow_matrix(self) -> np.ndarray | None:
        return self.no_flow


def _as_system(system: Any) -> Any:
    if hasattr(system, "state_matrices"):
        return system
    if callable(system):
        return CallableSystem(system)
    raise TypeError(
        "system must provide state_matrices(machs) -> (nM, N, N) or be a callable "
        f"machs -> (nM, N, N); got {type(system).__name__}"
    )


def _stack(system: StateSpaceFamily, machs: np.ndarray) -> np.ndarray:
    A = np.asarray(system.state_matrices(np.atleast_1d(np.asarray(machs, dtype=float))))
    if A.ndim != 3 or A.shape[1] != A.shape[2] or A.shape[0] != np.size(machs):
        raise ValueError(
            f"state_matrices must return shape (nM, N, N) with nM = {np.size(machs)}, got {A.shape}"
        )
    if not np.all(np.isfinite(A)):
        raise ValueError("state_matrices returned non-finite entries")
    return A


def _n_dof(system, N: int) -> int:
    n = getattr(system, "n_dof", None)
    return N // 2 if n is None else int(n)


def stability_exponents(system, machs) -> np.ndarray:
    """Eigenvalues of A(M) for every Mach, one stacked eig call.

    Returns complex array (nM, N) [1/s], each row sorted by decreasing real
    part (ties: larger imaginary part first).
    """
    machs = np.atleast_1d(np.asarray(machs, dtype=float))
    lam = np.linalg.eigvals(_stack(_as_system(system), machs))
    order = np.lexsort((-lam.imag, -lam.real), axis=-1)
    return np.take_along_axis(lam, order, axis=-1)


def shifted_growth(lam: np.ndarray, tol: float) -> tuple[np.ndarray, np.ndarray]:
    """(max Re - tol * max|lam|, max Re) along the last axis."""
    g = lam.real.max(axis=-1)
    scale = np.abs(lam).max(axis=-1)
    return g - tol * scale, g


def growth_rate(system, machs, tol: float = 0.0) -> np.ndarray:
    """Largest real part of the roots, max Re(lambda) - tol max|lambda| [1/s]."""
    machs = np.atleast_1d(np.asarray(machs, dtype=float))
    lam = np.linalg.eigvals(_stack(_as_system(system), machs))
    return shifted_growth(lam, tol)[0]


def _critical_root(
    A: np.ndarray,
    n_dof: int,
    tol: float,
    skip: float | None = None,
    structural: np.ndarray | None = None,
):
    """Critical eigenvalue/vector of one matrix and the displacement participation
    (``skip``: a dominance; single-mode roots, :func:`classify_root`, are not candidates)."""
    lam, V = np.linalg.eig(A)
    return _critical_of(A, lam, V, n_dof, tol, skip, structural)


def _critical_of(
    A: np.ndarray,
    lam: np.ndarray,
    V: np.ndarray,
    n_dof: int,
    tol: float,
    skip: float | None = None,
    structural: np.ndarray | None = None,
):
    """:func:`_critical_root` from an eigendecomposition ``lam, V`` of ``A`` already computed."""
    scale = np.abs(lam).max()
    re = lam.real
    if skip is not None:
        single = _labels(A, lam, V, n_dof, skip, structural)[0]
        if not single.all():
            re = np.where(single, -np.inf, re)
    i = _critical_index(lam, tol, re)
    v = V[:, i]
    q = v[:n_dof]
    k = int(np.argmax(np.abs(q)))
    if abs(q[k]) > 0:
        v = v / q[k]
        q = v[:n_dof]
    w = np.abs(q) ** 2
    participation = w / w.sum() if w.sum() > 0 else w
    return complex(lam[i]), v, participation, bool(_complex_roots(lam[i], scale))


def _critical_index(lam: np.ndarray, tol: float, re: np.ndarray | None = None) -> int:
    """Index of the critical root of one matrix's roots ``lam``: among the roots tied (to
    ``tol`` x max|lambda|, at least 1e3 eps) with the largest real part (of ``re``, default
    Re lam), the one with the largest imaginary part (the Im >= 0 member of a pair)."""
    re = lam.real if re is None else re
    scale = np.abs(lam).max()
    cand = np.flatnonzero(re >= re.max() - max(tol, 1e3 * _EPS) * scale)
    return int(cand[np.argmax(lam.imag[cand])])


DOMINANCE = 0.5
"""Participation share above which one coordinate dominates a root (:func:`classify_root`)."""

DAMPING_FLOOR = 0.1
"""A coordinate's own damping counts as lost below this fraction of the median |own
damping| of all coordinates of the same matrix (:func:`classify_root`)."""

Label = Literal["coalescence", "divergence", "single_mode"]


@dataclass(frozen=True)
class RootClass:
    """Label of an unstable (or critical) root (:func:`classify_root`).

    label : "coalescence" (two or more modes merge), "divergence" (real root) or
        "single_mode" (one coordinate's own damping is negative and dominates the root).
    mode : the dominant displacement coordinate (0-based; the cold mode in modal form).
    share : its participation |q_k|^2 / sum |q_j|^2 [-].
    own_damping : that coordinate's own damping c_k = -A[n + k, n + k] = (Mass^-1 C)_kk [1/s]
        (in mass-normalized modal coordinates the modal damping C_kk: aerodynamic plus
        structural).
    """

    label: Label
    mode: int
    share: float
    own_damping: float

    def as_dict(self) -> dict:
        return {
            "class": self.label,
            "mode": self.mode + 1,
            "share": self.share,
            "own_damping_per_s": self.own_damping,
        }


def _complex_roots(lam: Any, scale: Any) -> Any:
    """Whether roots ``lam`` are complex: |Im| > sqrt(eps) ``scale`` (the largest |lambda| of
    their matrix; the one threshold of the searches and :func:`classify_root`)."""
    return np.abs(np.imag(lam)) > math.sqrt(_EPS) * np.maximum(scale, np.finfo(float).tiny)


def _labels(
    A: np.ndarray,
    lam: np.ndarray,
    V: np.ndarray,
    n_dof: int,
    dominance: float,
    structural: np.ndarray | None = None,
    scale: float | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Vectorized :func:`classify_root` over the roots (last axis) of one or a stack of
    matrices: (single_mode, complex, dominant coordinate, share, own damping). ``scale``:
    the largest |lambda| of the matrix when ``lam`` holds only some of its roots (default:
    from ``lam``)."""
    q = V[..., :n_dof, :]
    w = np.abs(q) ** 2
    tot = w.sum(axis=-2)
    share_all = w / np.where(tot > 0, tot, 1.0)[..., None, :]
    k = np.argmax(share_all, axis=-2)
    share = np.take_along_axis(share_all, k[..., None, :], axis=-2)[..., 0, :]
    diag = -np.diagonal(A, axis1=-2, axis2=-1)[..., n_dof:]
    own = np.take_along_axis(diag, k, axis=-1)
    floor = _floor(diag, structural)
    cplx = _complex_roots(lam, np.abs(lam).max(axis=-1, keepdims=True) if scale is None else scale)
    single = cplx & (share >= dominance) & (own < floor)
    return single, cplx, k, share, own


def _floor(diag: np.ndarray, structural: np.ndarray | None) -> np.ndarray:
    """DAMPING_FLOOR x the median |own damping| of the coordinates without the structural
    part (which would otherwise raise it with the stiff high modes' 2 zeta omega)."""
    flow = diag if structural is None else diag - structural
    return DAMPING_FLOOR * np.median(np.abs(flow), axis=-1, keepdims=True)


def classify_root(
    A: np.ndarray,
    eigenvalue: complex,
    eigenvector: np.ndarray,
    n_dof: int | None = None,
    dominance: float = DOMINANCE,
    structural: np.ndarray | None = None,
) -> RootClass:
    """Label the root ``eigenvalue`` (state ``eigenvector``) of the state matrix ``A``.

    * "divergence": a real root (|Im| <= sqrt(eps) max|lambda|);
    * "single_mode": complex, one displacement coordinate k holds at least ``dominance``
      of the participation and its own damping c_k = -A[n + k, n + k] is lost: negative,
      or below DAMPING_FLOOR (10 %) of the median |c_j - structural_j| of all coordinates
      (``structural``: the part of c_j that is structural damping, (n,); the root is
      that coordinate's one-degree-of-freedom negative-damping instability; the weak
      coupling of a root that is almost all one mode makes it cross a little before
      c_k reaches zero, 2 % in Mach on the plates of tests/test_classification.py);
    * "coalescence": every other complex root (two or more modes merging: the energy
      comes from the coupling, not from one mode's own damping).

    ``n_dof`` defaults to N // 2 (state [q; q_t]). Usable on any root of any
    :class:`StateSpaceFamily`, e.g. a tracked branch at one Mach.
    """
    A = np.asarray(A, dtype=float)
    return _classify_with(
        A, np.linalg.eigvals(A), eigenvalue, eigenvector, n_dof, dominance, structural
    )


def _classify_with(
    A: np.ndarray,
    lam_all: np.ndarray,
    eigenvalue: complex,
    eigenvector: np.ndarray,
    n_dof: int | None = None,
    dominance: float = DOMINANCE,
    structural: np.ndarray | None = None,
) -> RootClass:
    """:func:`classify_root` with the eigenvalues ``lam_all`` of ``A`` already computed."""
    n = A.shape[-1] // 2 if n_dof is None else int(n_dof)
    v = np.asarray(eigenvector, dtype=complex)[:, None]
    lam = np.array([complex(eigenvalue)])
    # complex: against the scale of all roots of A (as the search's critical root)
    single, cplx, k, share, own = _labels(
        A, lam, v, n, dominance, structural, scale=float(np.abs(lam_all).max())
    )
    label: Label = "single_mode" if single[0] else "coalescence" if cplx[0] else "divergence"
    return RootClass(label, int(k[0]), float(share[0]), float(own[0]))


@dataclass(frozen=True)
class SkippedRoot:
    """A single-mode instability below the reported one (``skip_single_mode=True``).

    mach : where that branch crosses Re = 0 (refined like the reported root);
    frequency_hz, eigenvalue : its root there; classification : its :class:`RootClass`.
    """

    mach: float
    frequency_hz: float
    eigenvalue: complex
    classification: RootClass

    def as_dict(self) -> dict:
        return {
            "mach": self.mach,
            "frequency_hz": self.frequency_hz,
            **self.classification.as_dict(),
        }


@dataclass(frozen=True)
class _Crossing:
    value: float | None
    eigenvalue: complex | None
    eigenvector: np.ndarray | None
    participation: np.ndarray | None
    is_complex: bool
    bracket: tuple[float, float] | None
    unstable_at_start: bool
    n_eig: int
    grid: np.ndarray
    grid_growth: np.ndarray


def _chunks(n: int, size: int) -> Iterator[slice]:
    for i in range(0, n, size):
        yield slice(i, min(n, i + size))


GrowthFn = Callable[[np.ndarray, slice], tuple[np.ndarray, np.ndarray]]
"""evaluate(conditions, grid_slice) -> (h, g), each (len(conditions), slice length):
the shifted growth rate max Re - tol max|lambda| and the plain max Re [1/s]."""


def march_grid(
    evaluate: GrowthFn,
    n_conditions: int,
    n_grid: int,
    block: int | None = None,
    workers: int = 1,
    chunk: int = 32,
    start: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """The p-method's grid march, shared by the scalar and the batched searches.

    Evaluates ``evaluate`` for the active conditions ``block`` grid points at a time
    (default the whole grid in one call); a condition leaves the march after the block
    holding its first unstable point (h > 0). ``start``: the conditions that march
    (default all); ``workers`` threads share the conditions in chunks of ``chunk``
    (LAPACK releases the GIL). Returns (h, g), (n_conditions, n_grid), NaN where not
    evaluated.
    """
    H = np.full((n_conditions, n_grid), np.nan)
    G = np.full((n_conditions, n_grid), np.nan)
    active = np.arange(n_conditions) if start is None else np.asarray(start, dtype=int)
    pool = ThreadPoolExecutor(workers) if workers > 1 else None

    def fill(idx: np.ndarray, b: slice) -> None:
        H[idx, b], G[idx, b] = evaluate(idx, b)

    try:
        for b in _chunks(n_grid, block or n_grid):
            if active.size == 0:
                break
            size = max(1, min(chunk, -(-active.size // workers)))
            parts = [active[c] for c in _chunks(active.size, size)]
            if pool is not None:
                list(pool.map(fill, parts, [b] * len(parts)))
            else:
                for x in parts:
                    fill(x, b)
            active = active[~np.any(H[active, b] > 0.0, axis=1)]
    finally:
        if pool is not None:
            pool.shutdown()
    return H, G


def _first_crossing(
    stack_fn: Callable[[np.ndarray], np.ndarray],
    grid: np.ndarray,
    n_dof_fn: Callable[[int], int],
    rtol: float,
    tol: float,
) -> _Crossing:
    """First stable->unstable crossing of h(p) on `grid` (:func:`march_grid`, one block),
    refined by brentq."""

    def evaluate(idx: np.ndarray, b: slice) -> tuple[np.ndarray, np.ndarray]:
        h, g = shifted_growth(np.linalg.eigvals(stack_fn(grid[b])), tol)
        return h[None], g[None]

    H, G = march_grid(evaluate, 1, grid.size)
    h = H[0]
    n_eig = len(grid)
    unstable = h > 0.0
    if unstable[0]:
        A0 = stack_fn(grid[:1])[0]
        lam0, v, part, cplx = _critical_root(A0, n_dof_fn(A0.shape[-1]), tol)
        return _Crossing(float(grid[0]), lam0, v, part, cplx, None, True, n_eig, grid, h)
    if not unstable.any():
        return _Crossing(None, None, None, None, False, None, False, n_eig, grid, h)
    k = int(np.argmax(unstable))
    lo, hi = float(grid[k - 1]), float(grid[k])
    g_lo = float(G[0, k - 1])
    # refine on the plain growth rate g = max Re(lambda) (root: g = 0 exactly);
    # only if the last stable grid point is marginal (0 <= g <= tol*scale) use
    # the shifted h, which changes sign on [lo, hi] by construction
    shift = tol if g_lo >= 0.0 else 0.0
    count = [0]

    def hfun(p: float) -> float:
        count[0] += 1
        lam_p = np.linalg.eigvals(stack_fn(np.array([p]))[0])
        return float(shifted_growth(lam_p, shift)[0])

    root = _brent(hfun, lo, hi, rtol)
    A_c = stack_fn(np.array([root]))[0]
    lam_c, v, part, cplx = _critical_root(A_c, n_dof_fn(A_c.shape[-1]), tol)
    return _Crossing(
        float(root), lam_c, v, part, cplx, (lo, hi), False, n_eig + count[0] + 1, grid, h
    )


MAX_SKIPPED = 12
"""At most this many single-mode branches are refined and listed (lowest Mach first)."""


def _brent(fun: Callable[[float], float], lo: float, hi: float, rtol: float) -> float:
    """brentq on [lo, hi] to |dx| <= rtol * |root|: it stops when the bracket is narrower
    than xtol + rtol*|x|, so with both halves of rtol the final error is below rtol * |root|."""
    ref = max(abs(lo), abs(hi))
    return float(
        brentq(
            fun,
            lo,
            hi,
            xtol=max(0.5 * rtol * min(abs(lo), abs(hi)), 4 * _EPS * ref),
            rtol=max(0.5 * rtol, 4 * _EPS),
            maxiter=200,
        )
    )


def _beyond_single_mode(
    stack_fn: Callable[[np.ndarray], np.ndarray],
    first: SkippedRoot,
    grid: np.ndarray,
    n_dof: int,
    rtol: float,
    tol: float,
    dominance: float,
    structural: np.ndarray | None = None,
) -> tuple[_Crossing, list[SkippedRoot]]:
    """Continue a search past the single-mode crossing ``first``: the first crossing,
    on the grid points above ``first.mach``, of the largest real part over the roots
    that are not single-mode (:func:`classify_root`), refined by brentq; and every
    single-mode branch (by its dominant coordinate) that crosses below it, refined
    likewise. Eigenvectors are needed at each point (one stacked eig call)."""
    m0 = first.mach
    pts = np.concatenate([[m0], grid[grid > m0 * (1 + 4 * _EPS)]])
    n_eig = [pts.size]

    def analyse(ms: np.ndarray):
        A = stack_fn(ms)
        lam, V = np.linalg.eig(A)
        single, cplx, k, share, _ = _labels(A, lam, V, n_dof, dominance, structural)
        return A, lam, single, cplx & (share >= dominance), k

    def filtered(ms: np.ndarray, shift: float) -> tuple[np.ndarray, np.ndarray]:
        _, lam, single, _, _ = analyse(ms)
        g = np.where(single, -np.inf, lam.real).max(axis=-1)
        return g - shift * np.abs(lam).max(axis=-1), g

    def branch(ms: np.ndarray, mode: int) -> np.ndarray:
        _, lam, _, dominated, k = analyse(ms)
        g = np.where(dominated & (k == mode), lam.real, -np.inf).max(axis=-1)
        return g - tol * np.abs(lam).max(axis=-1)

    A_all, lam_all, single_all, dominated_all, k_all = analyse(pts)
    scale = np.abs(lam_all).max(axis=-1)
    g_all = np.where(single_all, -np.inf, lam_all.real).max(axis=-1)
    h_all = g_all - tol * scale
    unstable = h_all > 0.0
    end = int(np.argmax(unstable)) if unstable.any() else pts.size
    skipped = [first]
    seen = {first.classification.mode}
    for j in range(1, min(end + 1, pts.size)):
        new = single_all[j] & (lam_all[j].real > tol * scale[j]) & (lam_all[j].imag >= 0)
        for i in np.flatnonzero(new):
            mode = int(k_all[j, i])
            if mode in seen or len(skipped) >= MAX_SKIPPED:
                continue
            seen.add(mode)
            lo, hi = float(pts[j - 1]), float(pts[j])
            b_lo = float(branch(np.array([lo]), mode)[0])
            if np.isfinite(b_lo) and b_lo < 0.0:

                def fb(x: float, mode: int = mode) -> float:
                    n_eig[0] += 1
                    v = float(branch(np.array([x]), mode)[0])
                    return v if np.isfinite(v) else -1.0

                at = _brent(fb, lo, hi, rtol)
            else:  # the branch had no dominant root at the grid point below: report the grid
                at = hi
            A_s = stack_fn(np.array([at]))[0]
            lam_s, V_s = np.linalg.eig(A_s)
            _, _, k_s, _, _ = _labels(A_s, lam_s, V_s, n_dof, dominance, structural)
            cand = np.flatnonzero((k_s == mode) & (lam_s.imag >= 0))
            if cand.size == 0:
                continue
            i_s = cand[np.argmax(lam_s.real[cand])]
            cls = classify_root(A_s, lam_s[i_s], V_s[:, i_s], n_dof, dominance, structural)
            skipped.append(SkippedRoot(at, abs(lam_s[i_s].imag) / (2 * math.pi), lam_s[i_s], cls))
    skipped.sort(key=lambda r: r.mach)
    if end == pts.size:
        return _Crossing(None, None, None, None, False, None, False, n_eig[0], pts, h_all), skipped
    if end == 0:  # another root is unstable at the single-mode crossing itself
        lam_c, v, part, cplx = _critical_root(A_all[0], n_dof, tol, dominance, structural)
        return _Crossing(m0, lam_c, v, part, cplx, (m0, m0), False, n_eig[0], pts, h_all), skipped
    lo, hi = float(pts[end - 1]), float(pts[end])
    shift = tol if g_all[end - 1] >= 0.0 else 0.0

    def hf(x: float) -> float:
        n_eig[0] += 1
        return float(filtered(np.array([x]), shift)[0][0])

    root = _brent(hf, lo, hi, rtol)
    A_r = stack_fn(np.array([root]))[0]
    lam_c, v, part, cplx = _critical_root(A_r, n_dof, tol, dominance, structural)
    return (
        _Crossing(root, lam_c, v, part, cplx, (lo, hi), False, n_eig[0] + 1, pts, h_all),
        skipped,
    )


Kind = Literal["flutter", "divergence", "buckled", "stable"]


@dataclass(frozen=True, kw_only=True)
class CriticalRoot:
    """The critical root of a stability search (shared by the result types; keywords only).

    eigenvalue : critical root [1/s] (Im >= 0 member of a pair).
    eigenvector : its state eigenvector (2 n_dof,), largest displacement component 1.
    participation : |q_i|^2 / sum |q_j|^2 over the displacement part q (sums to 1).
    growth_rate : max Re(lambda) at the critical point [1/s] (about 0 at a crossing).
    bracket : grid interval that contained the first crossing.
    rtol : relative tolerance of the root finder; n_eig : eigenvalue problems solved.
    """

    eigenvalue: complex | None = None
    eigenvector: np.ndarray | None = field(default=None, repr=False)
    participation: np.ndarray | None = None
    growth_rate: float | None = None
    bracket: tuple[float, float] | None = None
    rtol: float = 1e-4
    n_eig: int = 0


def _root(lam: complex, v: np.ndarray | None, part: np.ndarray | None) -> dict:
    """CriticalRoot keywords of a root (growth rate = its real part)."""
    return {"eigenvalue": lam, "eigenvector": v, "participation": part, "growth_rate": lam.real}


@dataclass(frozen=True)
class InstabilityResult(CriticalRoot):
    """Outcome of `find_instability` (with the :class:`CriticalRoot` fields).

    kind : "flutter" (complex pair crosses Re = 0), "divergence" (real root
        crosses), "buckled" (unstable with no flow), or "stable" (no
        instability in [mach_min, mach_max] -- a result, not an error).
    mach : critical Mach (None for "buckled" / "stable").
    frequency_hz : |Im lambda| / (2 pi) of the critical root [Hz] (0 for a
        real root; for "buckled" the no-flow unstable root).
    eigenvalue : critical root [1/s] (Im >= 0 member of a pair).
    eigenvector : its state eigenvector (2 n_dof,), scaled so that the largest
        displacement component is 1.
    participation : |q_i|^2 / sum |q_j|^2 over the displacement part q (sums
        to 1). With modal coordinates, the modes that coalesce are the large
        entries.
    growth_rate : max Re(lambda) at `mach` [1/s] (about 0 at a crossing).
    bracket : grid interval that contained the first crossing.
    below_mach_min : True if the system was already unstable at mach_min and
        the crossing was found between the no-flow limit and mach_min.
    n_eig : number of eigenvalue problems solved (grid + root finder).
    """

    kind: Kind
    mach: float | None
    frequency_hz: float | None
    below_mach_min: bool = False
    grid_machs: np.ndarray | None = field(default=None, repr=False)
    grid_growth: np.ndarray | None = field(default=None, repr=False)
    classification: RootClass | None = None
    skipped: tuple[SkippedRoot, ...] = ()

    @property
    def instability(self) -> str:
        """The critical root's label (:func:`classify_root`): "coalescence", "divergence",
        "single_mode"; or the kind ("buckled", "stable") when there is no crossing."""
        return self.kind if self.classification is None else self.classification.label

    def as_dict(self) -> dict:
        """JSON-ready summary: kind, mach, frequency_hz, eigenvalue (re, im),
        participation (list), below_mach_min, instability (the label), skipped
        (single-mode crossings below, each mach, frequency_hz, class, mode, share)."""
        lam = self.eigenvalue
        return {
            "kind": self.kind,
            "mach": self.mach,
            "frequency_hz": self.frequency_hz,
            "eigenvalue": None if lam is None else [lam.real, lam.imag],
            "participation": None
            if self.participation is None
            else [float(x) for x in self.participation],
            "below_mach_min": self.below_mach_min,
            "instability": self.instability,
            "skipped": [r.as_dict() for r in self.skipped],
        }

    def dominant_modes(self, threshold: float = 0.05) -> list[int]:
        """Indices of displacement coordinates with participation >= threshold,
        largest first."""
        if self.participation is None:
            return []
        idx = np.flatnonzero(self.participation >= threshold)
        return [int(i) for i in idx[np.argsort(-self.participation[idx])]]


def _no_flow_check(system: StateSpaceFamily, mach_tiny: float, tol: float):
    A0 = None
    if hasattr(system, "no_flow_matrix"):
        A0 = system.no_flow_matrix()
    if A0 is None:
        A0 = _stack(system, np.array([mach_tiny]))[0]
    A0 = np.asarray(A0, dtype=float)
    n_dof = _n_dof(system, A0.shape[-1])
    lam = np.linalg.eigvals(A0)
    h, _ = shifted_growth(lam, tol)
    return float(h), A0, n_dof


def find_instability(
    system,
    mach_min: float,
    mach_max: float,
    n_grid: int = 48,
    rtol: float = 1e-4,
    tol: float = DEFAULT_TOL,
    *,
    skip_single_mode: bool = False,
    continue_grid: np.ndarray | None = None,
    dominance: float = DOMINANCE,
) -> InstabilityResult:
    """Lowest Mach of instability by the p-method.

    1. No-flow check (``no_flow_matrix()`` if provided, else A at Mach
       1e-6 mach_min): unstable there -> "buckled".
    2. h(M) = max Re(lambda) - tol max|lambda| on ``linspace(mach_min,
       mach_max, n_grid)`` from one stacked eig call; if already h > 0 at
       mach_min, the search is repeated on a geometric grid from the no-flow
       limit to mach_min (``below_mach_min=True``).
    3. The first sign change is refined with brentq to |dM| <= rtol * M.
       h is continuous even when the root with the largest real part changes
       branch, so the bracket is safe. The first crossing can be missed only if
       the system goes unstable and back within one grid step: raise n_grid.
    4. Classification by the critical root: complex -> "flutter", real ->
       "divergence"; and its label (:func:`classify_root`) in ``classification``.
    5. ``skip_single_mode``: if that root is a single-mode instability, it is listed
       in ``skipped`` and the search goes on above it on the grid points of
       ``continue_grid`` (default: its own grid) ignoring single-mode roots, so the
       result is the first coalescence or divergence (or "stable"), with every
       single-mode branch that crosses below it in ``skipped``.

    `system` implements StateSpaceFamily (or is a callable machs -> stack).
    """
    system = _as_system(system)
    for name, v in (("mach_min", mach_min), ("mach_max", mach_max)):
        if not (math.isfinite(v) and v > 0):
            raise ValueError(f"{name} must be a finite Mach number > 0, got {v!r}")
    if not mach_max > mach_min:
        raise ValueError(
            f"mach_max must exceed mach_min, got mach_min={mach_min!r}, mach_max={mach_max!r}"
        )
    if int(n_grid) < 2:
        raise ValueError(f"n_grid must be >= 2, got {n_grid!r}")
    if not (4 * _EPS <= rtol < 1):
        raise ValueError(f"rtol must lie in [{4 * _EPS:.1e}, 1), got {rtol!r}")
    if tol < 0:
        raise ValueError(f"tol must be >= 0, got {tol!r}")

    mach_tiny = 1e-6 * mach_min
    h0, A0, n_dof = _no_flow_check(system, mach_tiny, tol)
    if h0 > 0.0:
        lam, v, part, _ = _critical_root(A0, n_dof, tol)
        return InstabilityResult(
            "buckled",
            None,
            abs(lam.imag) / (2 * math.pi),
            **_root(lam, v, part),
            rtol=rtol,
            n_eig=1,
        )

    stack_fn = lambda m: _stack(system, m)
    nd = lambda N: _n_dof(system, N)
    grid = np.linspace(mach_min, mach_max, int(n_grid))
    cr = _first_crossing(stack_fn, grid, nd, rtol, tol)
    below = False
    n_eig = 1 + cr.n_eig
    if cr.unstable_at_start:
        below = True
        grid2 = np.geomspace(mach_tiny, mach_min, int(n_grid))
        cr2 = _first_crossing(stack_fn, grid2, nd, rtol, tol)
        n_eig += cr2.n_eig
        if cr2.unstable_at_start:  # unstable at the tiny Mach: no-flow limit
            assert cr2.eigenvalue is not None
            return InstabilityResult(
                "buckled",
                None,
                abs(cr2.eigenvalue.imag) / (2 * math.pi),
                **_root(cr2.eigenvalue, cr2.eigenvector, cr2.participation),
                rtol=rtol,
                n_eig=n_eig,
            )
        cr = _Crossing(
            cr2.value,
            cr2.eigenvalue,
            cr2.eigenvector,
            cr2.participation,
            cr2.is_complex,
            cr2.bracket,
            False,
            cr2.n_eig,
            np.concatenate([grid2[:-1], grid]),
            np.concatenate([cr2.grid_growth[:-1], cr.grid_growth]),
        )
    if cr.value is None:
        return _stable(cr, rtol, n_eig)
    lam = cr.eigenvalue
    assert lam is not None and cr.value is not None  # a crossing was found
    structural = getattr(system, "structural_damping", None)
    cls = _classify_at(stack_fn, cr.value, lam, cr.eigenvector, nd, dominance, structural)
    skipped: tuple[SkippedRoot, ...] = ()
    if skip_single_mode and cls.label == "single_mode" and not below:
        first = SkippedRoot(cr.value, abs(lam.imag) / (2 * math.pi), lam, cls)
        more = grid if continue_grid is None else np.asarray(continue_grid, dtype=float)
        A1 = stack_fn(np.array([cr.value]))[0]
        cr2, found = _beyond_single_mode(
            stack_fn, first, more, nd(A1.shape[-1]), rtol, tol, dominance, structural
        )
        n_eig += cr2.n_eig
        top = math.inf if cr2.value is None else cr2.value
        skipped = tuple(r for r in found if r.mach <= top)
        if cr2.value is None:
            return _stable(cr, rtol, n_eig, skipped)
        cr = replace(cr2, grid=cr.grid, grid_growth=cr.grid_growth)
        lam = cr.eigenvalue
        assert lam is not None and cr.value is not None
        cls = _classify_at(stack_fn, cr.value, lam, cr.eigenvector, nd, dominance, structural)
    kind: Kind = "flutter" if cr.is_complex else "divergence"
    return InstabilityResult(
        kind,
        cr.value,
        abs(lam.imag) / (2 * math.pi),
        **_root(lam, cr.eigenvector, cr.participation),
        bracket=cr.bracket,
        below_mach_min=below,
        rtol=rtol,
        n_eig=n_eig,
        grid_machs=cr.grid,
        grid_growth=cr.grid_growth,
        classification=cls,
        skipped=skipped,
    )


def _stable(
    cr: _Crossing, rtol: float, n_eig: int, skipped: tuple[SkippedRoot, ...] = ()
) -> InstabilityResult:
    """The "stable" result on the grid of `cr` (no crossing)."""
    return InstabilityResult(
        "stable",
        None,
        None,
        rtol=rtol,
        n_eig=n_eig,
        grid_machs=cr.grid,
        grid_growth=cr.grid_growth,
        skipped=skipped,
    )


def _classify_at(
    stack_fn: Callable[[np.ndarray], np.ndarray],
    mach: float,
    lam: complex,
    v: np.ndarray | None,
    nd: Callable[[int], int],
    dominance: float,
    structural: np.ndarray | None,
) -> RootClass:
    A = stack_fn(np.array([mach]))[0]
    assert v is not None
    return classify_root(A, lam, v, nd(A.shape[-1]), dominance, structural)


@dataclass(frozen=True)
class CriticalParameterResult(CriticalRoot):
    """Outcome of `critical_parameter` (with the :class:`CriticalRoot` fields).

    kind : "flutter" | "divergence" (first crossing found), "stable" (stable
        over the whole range), "unstable_at_min" (already unstable at p_min).
    value : critical parameter (None for "stable"; p_min for "unstable_at_min").
    Other fields as in InstabilityResult.
    """

    kind: Literal["flutter", "divergence", "stable", "unstable_at_min"]
    value: float | None
    frequency_hz: float | None


def critical_parameter(
    matrices: Callable[[np.ndarray], np.ndarray],
    p_min: float,
    p_max: float,
    n_grid: int = 33,
    rtol: float = 1e-4,
    tol: float = DEFAULT_TOL,
    n_dof: int | None = None,
    vectorized: bool = True,
) -> CriticalParameterResult:
    """Lowest parameter p in [p_min, p_max] at which A(p) goes unstable.

    The reverse question, e.g. the critical temperature T_ref at fixed Mach
    and altitude. `matrices` maps a 1-D array of parameters to a stack
    (nP, N, N) (or, with ``vectorized=False``, a scalar to one (N, N) matrix).
    Bracketing on ``linspace(p_min, p_max, n_grid)``, refinement by brentq
    to |dp| <= rtol * min(|lo|, |hi|) of the bracket (at least 4 eps of its
    magnitude, so a bracket touching p = 0 still converges). `n_dof` defaults
    to N // 2 (for the participation of the displacement part).
    """
    for name, v in (("p_min", p_min), ("p_max", p_max)):
        if not math.isfinite(v):
            raise ValueError(f"{name} must be finite, got {v!r}")
    if not p_max > p_min:
        raise ValueError(f"p_max must exceed p_min, got p_min={p_min!r}, p_max={p_max!r}")
    if int(n_grid) < 2:
        raise ValueError(f"n_grid must be >= 2, got {n_grid!r}")

    def stack_fn(p: np.ndarray) -> np.ndarray:
        p = np.atleast_1d(np.asarray(p, dtype=float))
        scalar: Callable[[Any], np.ndarray] = matrices
        if vectorized:
            A = np.asarray(matrices(p), dtype=float)
        else:
            A = np.stack([np.asarray(scalar(float(x)), dtype=float) for x in p])
        if A.ndim != 3 or A.shape[0] != p.size or A.shape[1] != A.shape[2]:
            raise ValueError(
                f"matrices must return shape ({p.size}, N, N) for {p.size} parameters, "
                f"got {A.shape}"
                + (" (for a scalar -> (N, N) callable pass vectorized=False)" if vectorized else "")
            )
        return A

    grid = np.linspace(p_min, p_max, int(n_grid))

    def nd(N: int) -> int:
        return N // 2 if n_dof is None else int(n_dof)

    cr = _first_crossing(stack_fn, grid, nd, rtol, tol)
    if cr.value is None:
        return CriticalParameterResult("stable", None, None, rtol=rtol, n_eig=cr.n_eig)
    lam = cr.eigenvalue
    assert lam is not None  # a crossing was found
    if cr.unstable_at_start:
        return CriticalParameterResult(
            "unstable_at_min",
            float(p_min),
            abs(lam.imag) / (2 * math.pi),
            **_root(lam, cr.eigenvector, cr.participation),
            rtol=rtol,
            n_eig=cr.n_eig,
        )
    kind: Literal["flutter", "divergence"] = "flutter" if cr.is_complex else "divergence"
    return CriticalParameterResult(
        kind,
        cr.value,
        abs(lam.imag) / (2 * math.pi),
        **_root(lam, cr.eigenvector, cr.participation),
        bracket=cr.bracket,
        rtol=rtol,
        n_eig=cr.n_eig,
    )


class EigenvalueViews:
    """Views of an ``eigenvalues`` array [1/s] (any shape): real part, frequency,
    damping ratio, element by element."""

    eigenvalues: np.ndarray

    @property
    def real(self) -> np.ndarray:
        """Re(lambda) [1/s]."""
        return self.eigenvalues.real

    @property
    def frequency_hz(self) -> np.ndarray:
        """|Im(lambda)| / 2 pi [Hz]."""
        return np.abs(self.eigenvalues.imag) / (2 * math.pi)

    @property
    def damping_ratio(self) -> np.ndarray:
        """-Re / |lambda| (positive = damped) [-]."""
        mag = np.abs(self.eigenvalues)
        return np.divide(-self.eigenvalues.real, mag, out=np.zeros_like(mag), where=mag > 0)


@dataclass(frozen=True)
class Loci(EigenvalueViews):
    """Root loci against Mach, branches tracked across Mach.

    machs (nM,); eigenvalues (nM, N) complex [1/s], column j = branch j;
    real = Re (nM, N) [1/s]; frequency_hz = |Im| / (2 pi) (nM, N) [Hz];
    damping_ratio = -Re / |lambda| (nM, N) [-].
    """

    machs: np.ndarray
    eigenvalues: np.ndarray

    def upper_half(self) -> Loci:
        """One root of each conjugate pair per Mach: the N // 2 roots with the largest
        imaginary part (real roots, larger real part first, fill in), tracked again, so
        every branch is drawn once."""
        lam = self.eigenvalues
        order = np.lexsort((-lam.real, -lam.imag), axis=-1)[:, : lam.shape[1] // 2]
        return Loci(self.machs, _track(np.take_along_axis(lam, order, axis=1)))

    def upper_branches(self) -> np.ndarray:
        """Indices of branches with Im >= 0 somewhere along the locus that are not
        the conjugate of an earlier kept branch (one line per physical mode)."""
        keep: list[int] = []
        lam = self.eigenvalues
        for j in range(lam.shape[1]):
            if lam[:, j].imag.max() < 0:
                continue
            if any(np.allclose(lam[:, j], np.conj(lam[:, k]), rtol=1e-9, atol=0) for k in keep):
                continue
            keep.append(j)
        return np.array(keep, dtype=int)


def _track(lam: np.ndarray) -> np.ndarray:
    """Reorder columns so each follows one continuous root branch."""
    nM, N = lam.shape
    out = np.empty_like(lam)
    first = lam[0]
    order = np.lexsort((-first.real, np.abs(first.imag), first.imag < 0))
    out[0] = first[order]
    for k in range(1, nM):
        pred = out[k - 1] if k == 1 else 2 * out[k - 1] - out[k - 2]
        cost = np.abs(pred[:, None] - lam[k][None, :])
        # second-order prediction can overshoot at sharp turns: blend with the
        # plain nearest-neighbour distance
        if k > 1:
            cost = np.minimum(cost, np.abs(out[k - 1][:, None] - lam[k][None, :]))
        rows, cols = linear_sum_assignment(cost)
        out[k, rows] = lam[k, cols]
    return out


def loci(system, machs) -> Loci:
    """All roots vs Mach (one stacked eig call), tracked by nearest-neighbour
    matching (Hungarian assignment on a linearly predicted root position)."""
    machs = np.atleast_1d(np.asarray(machs, dtype=float))
    if machs.ndim != 1 or machs.size < 1:
        raise ValueError(f"machs must be a non-empty 1-D array, got shape {machs.shape}")
    lam = np.linalg.eigvals(_stack(_as_system(system), machs))
    return Loci(machs, _track(lam))
