"""The held-input stepper of the FMUs (docs/fmu.md, "Stepper").

Over a communication step of length ``h`` [s] the inputs are held (zero-order
hold), so the exact state after the step is

    x(h) = [Phi | Gamma] z,   z = [x; u],   [Phi | Gamma] = top rows of expm(h [[A, B], [0, 0]]),

with ``[A | B] = AB0 + T ABT + sum_j s_j ABj`` affine in the temperature rise
``T`` [K] and the piston-theory scalars ``s_j`` of (mach, q_inf, a_inf)
(:class:`hsvcs.model.system.AffineStateSpace`). The step matrix is evaluated in one
of two ways, chosen by the FMU state alone (whether the flight condition of
this step equals the one held over the previous step):

- *exact*: one ``expm`` of the balanced augmented matrix (``q`` scaled by the
  cold modal frequencies, the inputs by their column norms: an exact
  similarity that keeps the norm near ``omega_max h``), cached per
  (h, T, condition);
- *held condition*: quintic Lagrange interpolation in T on the grid
  ``T_k = k dT`` of exact step matrices at that condition (six nodes around T).
  The step matrix is an entire function of T; ``dT`` (per h) is the largest
  ``4 K / 2^i`` whose interpolation error at check points is below ``tol``
  (1e-12 of each row's largest entry), so the two ways agree to that level.
  A heating ramp at a held condition then costs two small products per step.

With ``thermal_pieces`` (the FMU's aerodynamic heating, :mod:`hsvcs.fmu.heating`) the
temperature term is ``sum_j c_j ABT_j`` over the coefficients c_j of a computed field
instead of ``T ABT``: the steps are then exact, cached per (h, c, condition).

Both are pure functions of their arguments (caches hold values, always computed
the same way), so a restored FMU state continues bit for bit.

This module does not depend on FMI.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from collections.abc import Sequence

import numpy as np
import scipy.linalg

from ..model.system import AffineStateSpace

__all__ = ["STEP_KEY_BITS", "HeldInputStepper", "quintic_weights", "step_key"]

#: quintic stencil: nodes k-2 .. k+3 around T = (k + f) dT, 0 <= f < 1
STENCIL = (-2, -1, 0, 1, 2, 3)

#: significant bits of the step length h that a held condition's step matrices are formed
#: and cached for (:func:`step_key`)
STEP_KEY_BITS = 32


def step_key(h: float) -> float:
    """The step length [s] a held condition's step matrices are formed for: ``h`` rounded
    to :data:`STEP_KEY_BITS` significant bits (half to even), so ``|h - step_key(h)| <=
    2**-32 h``. :meth:`HeldInputStepper.step` takes the rest ``d = h - step_key(h)`` as a
    first-order step, ``x += d (A x + B u)``, whose error ``(d |A|)^2 / 2`` (below 1e-13
    for ``|A| h <= 1e3``) is far below the T grid's 1e-12 tolerance.

    Hosts compute ``h = t_next - t`` from a time grid (fmpy: ``start + (n + 1) dt - t``),
    so a nominally constant h varies in its last bits from step to step; without the key
    every such step would miss the cached T grid and its nodes and recompute them (40x
    the step's cost, measured in fmpy). The key depends on h alone, so a restored FMU
    state continues bit for bit."""
    m, e = math.frexp(h)
    try:
        return math.ldexp(round(math.ldexp(m, STEP_KEY_BITS)), e - STEP_KEY_BITS)
    except OverflowError:  # h within 2**-33 of the largest double rounds up: keep h
        return h


def quintic_weights(f: float) -> list[float]:
    """Lagrange weights of the nodes k-2 .. k+3 at T = (k + f) dT, 0 <= f < 1."""
    w = np.empty(len(STENCIL))
    _fill_quintic_weights(w, f)
    return w.tolist()


def _fill_quintic_weights(w: np.ndarray, f: float) -> None:
    """The weights of :func:`quintic_weights`, written into ``w`` (the step's fast path)."""
    a, b, c, d, e, g = f + 2.0, f + 1.0, f, f - 1.0, f - 2.0, f - 3.0
    ab, eg = a * b, e * g
    abc, deg = ab * c, d * eg
    w[0] = -b * c * deg / 120.0
    w[1] = a * c * deg / 24.0
    w[2] = -ab * d * eg / 12.0
    w[3] = ab * c * eg / 12.0
    w[4] = -abc * d * g / 24.0
    w[5] = abc * d * e / 120.0


def _row_error(approx: np.ndarray, exact: np.ndarray) -> float:
    """max over rows of |approx - exact| / max |exact row|."""
    scale = np.abs(exact).max(axis=1)
    scale[scale == 0.0] = 1.0
    return float((np.abs(approx - exact).max(axis=1) / scale).max())


class StepMatrixOverflow(FloatingPointError):
    """The exact step matrix of (h, T, s) is not finite (inputs or h far too large)."""


class HeldInputStepper:
    """Advance ``x`` over held-input steps (module docstring).

    ``ss``: the model's affine state space; ``s_ref``: the scalars of a
    representative flight condition (balancing and calibration);
    ``t_checks`` [K]: temperatures at which the T grid is calibrated (e.g. 0 and
    0.9 T_buckling); ``tol``: interpolation error budget per step;
    ``thermal_pieces`` (k, ns, nc): replaces ``ss.ABT``, and the temperature argument
    ``T`` of the methods is then a tuple of k coefficients (exact steps only if k > 1).
    """

    def __init__(
        self,
        ss: AffineStateSpace,
        s_ref: Sequence[float],
        *,
        t_checks: Sequence[float] = (0.0,),
        tol: float = 1e-12,
        dt0: float = 4.0,
        max_halvings: int = 6,
        max_nodes: int = 64,
        thermal_pieces: np.ndarray | None = None,
    ) -> None:
        self.ss = ss
        self.ns, self.nc = ss.AB0.shape
        n = self.ns // 2
        self.s_ref = [float(v) for v in s_ref]
        self.t_checks = tuple(float(t) for t in t_checks)
        self.tol, self.dt0, self.max_halvings = float(tol), float(dt0), int(max_halvings)
        self.max_nodes = int(max_nodes)
        # balancing similarity S: q_i scaled by omega_i, inputs by their column 1-norms
        omega = np.sqrt(np.maximum(np.diag(-ss.AB0[n:, :n]), 1e-300))
        B = (ss.AB0 + np.tensordot(np.asarray(self.s_ref), ss.ABj, 1))[:, self.ns :]
        col = np.abs(B).sum(axis=0)
        self._S = np.concatenate([omega, np.ones(n), np.where(col > 0.0, col, 1.0)])
        # the affine pieces, balanced and stacked: rows (1, T, s_1 .. s_m)
        Si, Sj = self._S[: self.ns, None], self._S[None, :]
        thermal = [ss.ABT] if thermal_pieces is None else list(thermal_pieces)
        self.n_thermal = len(thermal)
        pieces = [ss.AB0, *thermal, *ss.ABj]
        self._pieces = np.ascontiguousarray(
            np.stack([Si * p / Sj for p in pieces]).reshape(len(pieces), -1)
        )
        self._unscale = np.ascontiguousarray(Sj / Si)  # E = S^-1 Et S on the top rows
        self._coef = np.empty(len(pieces))
        self._c_s = self._coef[1 + self.n_thermal :]  # the scalars' part
        self._M = np.zeros((self.nc, self.nc))
        self._dt: dict[float, float | None] = {}
        self._nodes: OrderedDict[tuple, np.ndarray] = OrderedDict()  # (h, s, k) -> (ns, nc)
        self._stencils: OrderedDict[tuple, np.ndarray] = OrderedDict()  # (h, s, k) -> (6, ns nc)
        self._last: tuple[tuple, np.ndarray] | None = None  # ((h, T, s), exact E)
        self._last_held: tuple[tuple, np.ndarray] | None = None  # interpolated E
        # step_key's rest: [A | B] at T = 0 of the held condition, and buffers
        self._ab: tuple[tuple, np.ndarray] | None = None
        self._zr = np.empty(self.nc)
        self._r = (np.empty(self.ns), np.empty(self.ns))
        self._w = np.empty(len(STENCIL))
        self._Y = np.empty(len(STENCIL) * self.ns)
        self._Yn = self._Y.reshape(len(STENCIL), self.ns)
        self.n_expm = 0  # exact discretizations computed (tests and benchmarks)

    # -- exact step matrices ------------------------------------------------------
    def exact(self, h: float, T: float | tuple[float, ...], s: Sequence[float]) -> np.ndarray:
        """Exact step matrix [Phi | Gamma] (ns, nc) at (T, s) for step h [s]; raises
        :class:`StepMatrixOverflow` if it is not finite (numpy's overflow warnings are
        not shown: the caller says which input caused it)."""
        c = self._coef
        with np.errstate(over="ignore", invalid="ignore"):
            c[0] = h
            if self.n_thermal == 1:
                c[1] = h * T  # type: ignore[operator]
            else:
                c[1 : 1 + self.n_thermal] = T
                c[1 : 1 + self.n_thermal] *= h
            cs = self._c_s
            cs[:] = s
            cs *= h
            self._M[: self.ns] = np.dot(c, self._pieces).reshape(self.ns, self.nc)
            finite = bool(np.isfinite(self._M).all())
            E = scipy.linalg.expm(self._M)[: self.ns] * self._unscale if finite else self._M
        self.n_expm += 1
        if not finite or not np.isfinite(E).all():
            raise StepMatrixOverflow(f"the step matrix at delta_T = {T!r} K, h = {h!r} s overflows")
        return E

    # -- T grid (a pure function of the model and h) ---------------------------------
    def grid_spacing(self, h: float) -> float | None:
        """Spacing dT [K] of the T grid for step h [s] (None: exact steps only)."""
        if h in self._dt:
            return self._dt[h]
        dt: float | None = None
        if self.n_thermal > 1:  # a computed field: exact steps only
            self._dt[h] = None
            return None
        cand = self.dt0
        for _ in range(self.max_halvings + 1):
            err = 0.0
            for tc in self.t_checks:
                k = math.floor(tc / cand)
                w = quintic_weights(0.5)
                nodes = np.stack([self.exact(h, (k + o) * cand, self.s_ref) for o in STENCIL])
                approx = np.tensordot(np.array(w), nodes, 1)
                err = max(err, _row_error(approx, self.exact(h, (k + 0.5) * cand, self.s_ref)))
            if err <= self.tol:
                dt = cand
                break
            cand *= 0.5
        self._dt[h] = dt
        return dt

    def _stencil(self, h: float, s: tuple[float, ...], k: int, dt: float) -> np.ndarray:
        """The six nodes k-2 .. k+3 of condition s stacked by rows: (6 ns, nc)."""
        key = (h, s, k)
        st = self._stencils.get(key)
        if st is None:
            rows = []
            for o in STENCIL:
                nk = (h, s, k + o)
                nd = self._nodes.get(nk)
                if nd is None:
                    nd = self._nodes[nk] = self.exact(h, (k + o) * dt, s)
                    while len(self._nodes) > self.max_nodes:
                        self._nodes.popitem(last=False)
                rows.append(nd)
            st = self._stencils[key] = np.ascontiguousarray(np.concatenate(rows, axis=0))
            while len(self._stencils) > 4:
                self._stencils.popitem(last=False)
        return st

    # -- the step -------------------------------------------------------------------
    def _exact_last(
        self, h: float, T: float | tuple[float, ...], s: tuple[float, ...]
    ) -> np.ndarray:
        key = (h, T, s)
        last = self._last
        if last is not None and last[0] == key:
            return last[1]
        E = self.exact(h, T, s)
        self._last = (key, E)
        return E

    def step(
        self,
        z: np.ndarray,
        h: float,
        T: float | tuple[float, ...],
        s: tuple[float, ...],
        held: bool,
        out: np.ndarray | None = None,
        held_t: bool = False,
    ) -> np.ndarray:
        """State after a step h [s] from ``z = [x; u]`` (u held) at temperature rise T [K]
        and piston scalars ``s`` (:meth:`AffineStateSpace.scalars`); ``held``: the condition
        s was also held over the previous step, ``held_t``: so was T (then the interpolated
        matrix is formed once and reused). ``out``: (ns,) result buffer. A held condition
        with a prescribed T steps by the matrices of :func:`step_key` (h) and the rest of h
        to first order."""
        if not held or isinstance(T, tuple):  # moving, or a computed field: exact steps
            return np.dot(self._exact_last(h, T, s), z, out=out)
        hk = step_key(h)
        dt = self._dt[hk] if hk in self._dt else self.grid_spacing(hk)
        if dt is None:
            x = np.dot(self._exact_last(hk, T, s), z, out=out)
        elif held_t:  # the whole step's matrix, the rest of h included
            key = (h, T, s, True)
            last = self._last_held
            if last is None or last[0] != key:
                last = self._last_held = (key, self.matrix(h, T, s, True))
            return np.dot(last[1], z, out=out)
        else:
            t = T / dt
            k = math.floor(t)
            _fill_quintic_weights(self._w, t - k)
            np.dot(self._stencil(hk, s, k, dt), z, out=self._Y)
            x = np.dot(self._w, self._Yn, out=out)
        if hk != h:  # the rest d of h to first order: x += d (A x + B u)
            zr = self._zr
            zr[: self.ns] = x
            zr[self.ns :] = z[self.ns :]
            r, rt = self._r
            np.dot(self._held_system(s), zr, out=r)
            np.dot(self.ss.ABT, zr, out=rt)
            rt *= T
            r += rt
            r *= h - hk
            x += r
        return x

    def _held_system(self, s: tuple[float, ...]) -> np.ndarray:
        """[A | B] at T = 0 and the condition s (unbalanced; kept while s holds), so that
        [A | B](T, s) = this + T ABT."""
        if self._ab is None or self._ab[0] != s:
            ss = self.ss
            self._ab = (s, ss.AB0 + np.tensordot(np.asarray(s), ss.ABj, 1))
        return self._ab[1]

    def matrix(self, h: float, T: float, s: tuple[float, ...], held: bool) -> np.ndarray:
        """The step matrix of (h, T, s, held): exact, or interpolated in T (formed
        explicitly; :meth:`step` applies it as products of the nodes unless T is held too,
        equal up to rounding; held: the matrix E of :func:`step_key` (h) and the rest d of h
        to first order, ``(I + d A) E + d [0 | B]``)."""
        if not held:
            return self.exact(h, T, s)
        hk = step_key(h)
        dt = self.grid_spacing(hk)
        if dt is None:
            E = self.exact(hk, T, s)
        else:
            k = math.floor(T / dt)
            w = np.array(quintic_weights(T / dt - k))
            E = np.tensordot(
                w, self._stencil(hk, s, k, dt).reshape(len(STENCIL), self.ns, self.nc), 1
            )
        if hk != h:
            ab, d = self._held_system(s) + T * self.ss.ABT, h - hk
            E = E + d * (ab[:, : self.ns] @ E)
            E[:, self.ns :] += d * ab[:, self.ns :]
        return E
