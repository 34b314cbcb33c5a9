"""Time response of the linear aeroelastic system over communication steps.

The frozen system of SPEC §6/§7 in first-order form,

    x' = A x + B u,     x = [q; q_dot] (2n),   u = rigid inputs (INPUT_NAMES order),

is advanced over a step ``h`` [s] by *exact* discretization: with the inputs
held (zero-order hold, ZOH) or varying linearly from ``u0`` to ``u1`` over the
step (first-order hold, FOH) the solution is

    x(h) = Phi x0 + G0 u0 + G1 (u1 - u0) / h,

where ``Phi``, ``G0``, ``G1`` are blocks of ``expm(M h)`` of the augmented
matrix ``M = [[A, B, 0], [0, 0, I], [0, 0, 0]]`` (ZOH needs only
``[[A, B], [0, 0]]``). This is exact for any ``h`` (no stability or accuracy
limit on the step, 1e-5 s .. 0.1 s and beyond) up to round-off of ``expm``;
the only approximation in a co-simulation is the hold of the inputs.

The discretized matrices are cached per (system, h, hold): a step that
changes neither the system nor ``h`` costs two small matrix-vector products.

This module does not depend on FMI or pythonfmu.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from typing import Hashable, Literal

import numpy as np
import scipy.linalg

Hold = Literal["zoh", "foh"]

__all__ = ["StepIntegrator", "AffineStepIntegrator", "discretize", "Hold"]


def discretize(A: np.ndarray, B: np.ndarray, h: float, hold: Hold = "zoh"
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exact discretization of ``x' = A x + B u`` over a step ``h`` [s].

    Returns ``(Phi, Bu0, Bu1)`` such that ``x(h) = Phi x0 + Bu0 u0 + Bu1 u1``
    (for ZOH ``Bu1`` is zero and ``u1`` is ignored; for FOH the input varies
    linearly from ``u0`` at the start to ``u1`` at the end of the step).
    """
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    ns, ni = A.shape[0], B.shape[1]
    if not (h > 0.0 and np.isfinite(h)):
        raise ValueError(f"step h = {h!r} s must be finite and > 0")
    # Scale the input columns to unit 1-norm (exact: Gamma is linear in B).
    # Inputs of very different magnitude (U * dQ/dalpha ~ 1e5 against ~30)
    # otherwise make scipy's expm up to 60x slower, at no gain in accuracy.
    s = np.abs(B).sum(axis=0)
    s[s == 0.0] = 1.0
    B = B / s
    if hold == "zoh":
        M = np.zeros((ns + ni, ns + ni))
        M[:ns, :ns] = A * h
        M[:ns, ns:] = B * h
        E = scipy.linalg.expm(M)
        Phi = E[:ns, :ns].copy()
        Bu0 = E[:ns, ns:] * s
        Bu1 = np.zeros_like(Bu0)
    elif hold == "foh":
        n = ns + 2 * ni
        M = np.zeros((n, n))
        M[:ns, :ns] = A * h
        M[:ns, ns:ns + ni] = B * h
        # d(u)/d(tau) = v with tau = t / h dimensionless, v = u1 - u0
        M[ns:ns + ni, ns + ni:] = np.eye(ni)
        E = scipy.linalg.expm(M)
        Phi = E[:ns, :ns].copy()
        G0 = E[:ns, ns:ns + ni]        # = int_0^h e^{A s} ds B
        G1 = E[:ns, ns + ni:]          # = int_0^h e^{A s} B (h - s)/h ds
        Bu0 = (G0 - G1) * s
        Bu1 = G1 * s
    else:
        raise ValueError(f"hold = {hold!r}: expected 'zoh' or 'foh'")
    return Phi, Bu0, Bu1


class StepIntegrator:
    """Advance ``x' = A x + B u`` over communication steps, exactly.

    Usage::

        integ = StepIntegrator()
        integ.set_system(A, B, key=(mach, q_inf, a_inf, delta_T))
        x = integ.step(x, u0, h)             # ZOH
        x = integ.step(x, u0, h, u1=u1)      # FOH from u0 to u1

    ``key`` identifies the system (any hashable). Without a key, the system
    is identified by its matrix contents, so calling ``set_system`` again with
    equal matrices keeps the cache. Discretizations for up to ``max_cache``
    (h, hold) pairs of the current system are kept; changing the system
    drops them.
    """

    def __init__(self, max_cache: int = 8) -> None:
        self.max_cache = int(max_cache)
        self._A: np.ndarray | None = None
        self._B: np.ndarray | None = None
        self._key: Hashable | None = None
        self._cache: OrderedDict[tuple[float, str], tuple[np.ndarray, ...]] = OrderedDict()
        self.n_discretizations = 0   # expm evaluations so far (for tests/benchmarks)

    @property
    def key(self) -> Hashable | None:
        """Identity of the current system (as given to :meth:`set_system`)."""
        return self._key

    @property
    def has_system(self) -> bool:
        return self._A is not None

    def set_system(self, A: np.ndarray, B: np.ndarray, key: Hashable | None = None) -> bool:
        """Install the system matrices; returns True if the system changed.

        ``A``: (ns, ns) [1/s], ``B``: (ns, ni). If ``key`` is given and equals
        the current key, nothing is done (the caller guarantees equal keys mean
        equal matrices).
        """
        if key is not None and self._A is not None and key == self._key:
            return False
        A = np.array(A, dtype=float)
        B = np.array(B, dtype=float)
        if A.ndim != 2 or A.shape[0] != A.shape[1] or B.ndim != 2 or B.shape[0] != A.shape[0]:
            raise ValueError(f"incompatible shapes A {A.shape}, B {B.shape}")
        if key is None:
            if (self._A is not None and self._A.shape == A.shape and self._B.shape == B.shape
                    and np.array_equal(self._A, A) and np.array_equal(self._B, B)):
                return False
            key = ("content", hash(A.tobytes()), hash(B.tobytes()))
        self._A, self._B, self._key = A, B, key
        self._cache.clear()
        return True

    def matrices(self, h: float, hold: Hold = "zoh") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Cached ``(Phi, Bu0, Bu1)`` of the current system for step ``h`` [s]."""
        if self._A is None:
            raise RuntimeError("StepIntegrator: no system set")
        ck = (float(h), hold)
        m = self._cache.get(ck)
        if m is None:
            m = discretize(self._A, self._B, h, hold)
            self.n_discretizations += 1
            self._cache[ck] = m
            while len(self._cache) > self.max_cache:
                self._cache.popitem(last=False)
        return m

    def step(self, x: np.ndarray, u0: np.ndarray, h: float,
             u1: np.ndarray | None = None) -> np.ndarray:
        """State after a step ``h`` [s] from ``x``; ZOH on ``u0`` if ``u1`` is None, else FOH."""
        if u1 is None:
            Phi, Bu0, _ = self.matrices(h, "zoh")
            return Phi @ x + Bu0 @ u0
        Phi, Bu0, Bu1 = self.matrices(h, "foh")
        return Phi @ x + Bu0 @ u0 + Bu1 @ u1


class AffineStepIntegrator:
    """Exact-discretization stepping of ``x' = (A0 + p A1) x + B u`` for a
    scalar parameter ``p`` that changes from step to step (the heating
    ``T_ref``: SPEC §4 makes the stiffness affine in it), with ZOH inputs.

    A step with ``p`` equal to the previous step's value uses the exact
    discretization at ``p`` (cached). While ``p`` changes every step (a heating
    ramp) a fresh ``expm`` per step would dominate the cost, so the
    discretized matrices ``[Phi | Gamma](p)`` -- entire functions of ``p`` --
    are interpolated by quintic Lagrange polynomials (6 nodes) on a uniform
    grid ``p_k = k dp`` (each node an exact discretization, computed once). The
    grid spacing is chosen per step size ``h`` by a deterministic check
    against exact discretizations at the points ``p_checks``: the largest
    ``dp = dp0 / 2^j`` whose row-wise relative error is below ``tol``
    (default 1e-12, i.e. at round-off level against the 1e-6 accuracy the
    response needs). If no ``dp >= dp0 / 2^max_halvings`` passes, or ``p``
    moves by more than a quarter grid cell in one step (then a node per step
    would cost more than the exact step), the step is exact.

    Results are a deterministic function of (x, u, h, p, p_prev), so a state
    restored into another instance reproduces the same trajectory.
    """

    def __init__(self, A0: np.ndarray, A1: np.ndarray, B: np.ndarray, *, tol: float = 1e-12,
                 dp0: float = 4.0, max_halvings: int = 7, p_checks: tuple[float, ...] = (0.0,),
                 max_nodes: int = 64, interpolate: bool = True) -> None:
        self.A0 = np.array(A0, dtype=float)
        self.A1 = np.array(A1, dtype=float)
        self.B = np.array(B, dtype=float)
        self.ns, self.ni = self.B.shape
        self.tol, self.dp0, self.max_halvings = float(tol), float(dp0), int(max_halvings)
        self.p_checks = tuple(float(p) for p in p_checks)
        self.max_nodes = int(max_nodes)
        self.interpolate = bool(interpolate)
        self._exact: OrderedDict[tuple[float, float], np.ndarray] = OrderedDict()
        self._grid: dict[float, float | None] = {}        # h -> dp (None: exact only)
        self._nodes: OrderedDict[tuple[float, int], np.ndarray] = OrderedDict()
        self._stack: np.ndarray | None = None
        m = len(self._OFFSETS)
        self._w = np.zeros(m)
        self._Y = np.zeros(m * self.ns)
        self._Yn = self._Y.reshape(m, self.ns)
        self._last_h, self._last_dp = math.nan, None     # fast path of step()
        self._stack_k, self._stack_h = None, math.nan
        self.n_discretizations = 0

    def A(self, p: float) -> np.ndarray:
        """State matrix at ``p``."""
        return self.A0 + p * self.A1

    def _disc(self, p: float, h: float) -> np.ndarray:
        Phi, G, _ = discretize(self.A(p), self.B, h, "zoh")
        self.n_discretizations += 1
        m = np.ascontiguousarray(np.hstack([Phi, G]))
        if not np.isfinite(m).all():
            raise FloatingPointError(f"discretization at p = {p!r}, h = {h!r} s overflows")
        return m

    def exact(self, p: float, h: float) -> np.ndarray:
        """``[Phi | Gamma]`` at ``p`` for step ``h`` (exact, cached)."""
        key = (float(h), float(p))
        m = self._exact.get(key)
        if m is None:
            m = self._disc(p, h)
            self._exact[key] = m
            while len(self._exact) > 4:
                self._exact.popitem(last=False)
        return m

    def _node(self, h: float, dp: float, k: int) -> np.ndarray:
        key = (h, k)
        m = self._nodes.get(key)
        if m is None:
            m = self._disc(k * dp, h)
            self._nodes[key] = m
            while len(self._nodes) > self.max_nodes:
                self._nodes.popitem(last=False)
        return m

    _OFFSETS = (-2, -1, 0, 1, 2, 3)     # nodes k-2 .. k+3 around p = (k + s) dp, 0 <= s < 1

    @staticmethod
    def _fill_weights(w: np.ndarray, s: float) -> None:
        """Quintic Lagrange weights of nodes k-2 .. k+3 at p = (k + s) dp, into ``w``."""
        a, b, c, d, e, f = s + 2.0, s + 1.0, s, s - 1.0, s - 2.0, s - 3.0
        ab, ef = a * b, e * f
        abc, def_ = ab * c, d * ef
        w[0] = -b * c * def_ / 120.0
        w[1] = a * c * def_ / 24.0
        w[2] = -ab * d * ef / 12.0
        w[3] = ab * c * ef / 12.0
        w[4] = -abc * d * f / 24.0
        w[5] = abc * d * e / 120.0

    @classmethod
    def _weights(cls, s: float) -> np.ndarray:
        w = np.zeros(len(cls._OFFSETS))
        cls._fill_weights(w, s)
        return w

    def _row_error(self, approx: np.ndarray, exact: np.ndarray) -> float:
        err = 0.0
        for blk in (slice(0, self.ns), slice(self.ns, self.ns + self.ni)):
            E, D = exact[:, blk], approx[:, blk] - exact[:, blk]
            scale = np.abs(E).max(axis=1)
            scale[scale == 0.0] = 1.0
            err = max(err, float((np.abs(D).max(axis=1) / scale).max()))
        return err

    def grid_spacing(self, h: float) -> float | None:
        """Interpolation grid spacing dp for step ``h`` (None: exact steps only)."""
        h = float(h)
        if h in self._grid:
            return self._grid[h]
        dp: float | None = None
        if self.interpolate:
            cand = self.dp0
            for _ in range(self.max_halvings + 1):
                ok = True
                for pc in self.p_checks:
                    k = int(math.floor(pc / cand))
                    p = (k + 0.5) * cand
                    nodes = [self._disc((k + j) * cand, h) for j in self._OFFSETS]
                    approx = np.tensordot(self._weights(0.5), np.stack(nodes), axes=1)
                    if self._row_error(approx, self._disc(p, h)) > self.tol:
                        ok = False
                        break
                if ok:
                    dp = cand
                    break
                cand *= 0.5
        self._grid[h] = dp
        return dp

    def step(self, z: np.ndarray, h: float, p: float, p_prev: float | None = None,
             out: np.ndarray | None = None) -> np.ndarray:
        """State after a step ``h`` [s] from ``z = [x; u]`` (u held) at parameter ``p``.

        ``p_prev``: parameter of the previous step (selects exact or
        interpolated matrices); ``out``: optional result buffer (ns,).
        """
        if p == p_prev:
            m = self._exact.get((h, p))
            return np.dot(self.exact(p, h) if m is None else m, z, out=out)
        if h == self._last_h:
            dp = self._last_dp
        else:
            dp = self.grid_spacing(h)
            self._last_h, self._last_dp = h, dp
        if dp is None or (p_prev is not None and abs(p - p_prev) > 0.25 * dp):
            return np.dot(self.exact(p, h), z, out=out)   # >= ~4 steps per node or exact
        t = p / dp
        k = math.floor(t)
        if k != self._stack_k or h != self._stack_h:
            self._stack = np.ascontiguousarray(np.concatenate(
                [self._node(h, dp, k + j) for j in self._OFFSETS], axis=0))
            self._stack_k, self._stack_h = k, h
        self._fill_weights(self._w, t - k)
        # np.dot with preallocated outputs: ~2x faster than @ on arrays this small
        np.dot(self._stack, z, out=self._Y)
        return np.dot(self._w, self._Yn, out=out)
