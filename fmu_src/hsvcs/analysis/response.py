"""Time response of the linear aeroelastic system over communication steps.

The frozen system of docs/model.md §7/§8 in first-order form,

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

from collections import OrderedDict
from collections.abc import Hashable
from typing import Literal

import numpy as np
import scipy.linalg

Hold = Literal["zoh", "foh"]

__all__ = ["StepIntegrator", "discretize", "Hold"]


def discretize(
    A: np.ndarray, B: np.ndarray, h: float, hold: Hold = "zoh"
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
        M[:ns, ns : ns + ni] = B * h
        # d(u)/d(tau) = v with tau = t / h dimensionless, v = u1 - u0
        M[ns : ns + ni, ns + ni :] = np.eye(ni)
        E = scipy.linalg.expm(M)
        Phi = E[:ns, :ns].copy()
        G0 = E[:ns, ns : ns + ni]  # = int_0^h e^{A s} ds B
        G1 = E[:ns, ns + ni :]  # = int_0^h e^{A s} B (h - s)/h ds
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
        self._cache: OrderedDict[tuple[float, str], tuple[np.ndarray, np.ndarray, np.ndarray]] = (
            OrderedDict()
        )
        self.n_discretizations = 0  # expm evaluations so far (for tests/benchmarks)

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
            if (
                self._A is not None
                and self._B is not None
                and self._A.shape == A.shape
                and self._B.shape == B.shape
                and np.array_equal(self._A, A)
                and np.array_equal(self._B, B)
            ):
                return False
            key = ("content", hash(A.tobytes()), hash(B.tobytes()))
        self._A, self._B, self._key = A, B, key
        self._cache.clear()
        return True

    def matrices(self, h: float, hold: Hold = "zoh") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Cached ``(Phi, Bu0, Bu1)`` of the current system for step ``h`` [s]."""
        if self._A is None or self._B is None:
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

    def step(
        self, x: np.ndarray, u0: np.ndarray, h: float, u1: np.ndarray | None = None
    ) -> np.ndarray:
        """State after a step ``h`` [s] from ``x``; ZOH on ``u0`` if ``u1`` is None, else FOH."""
        if u1 is None:
            Phi, Bu0, _ = self.matrices(h, "zoh")
            return Phi @ x + Bu0 @ u0
        Phi, Bu0, Bu1 = self.matrices(h, "foh")
        return Phi @ x + Bu0 @ u0 + Bu1 @ u1
