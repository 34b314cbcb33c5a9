"""Tolerances of the tests' floating-point comparisons, derived rather than picked (issue 17).

A comparison of two *different* computations of one quantity is bounded by the rounding of
each path times the conditioning of the problem, so that it holds on any IEEE-754 machine
(x86-64 or arm64, any BLAS kernel, any numpy/scipy release): the last bits of a dot product
or a LAPACK solve depend on the kernel's blocking and on FMA, never their first ~13 digits
times the condition number. A comparison of the outputs of one and the same code path is
exact instead (``==`` / ``np.array_equal``), and says so in a comment.

- :func:`rounding` -- ``k`` floating-point operations in sequence, each of relative rounding
  at most eps/2 (plus FMA contraction, also within eps/2): relative error <= k eps (the
  first-order bound of a chain of ``k`` roundings, with a factor 2 of margin).
- :func:`solved` -- a backward-stable linear solve (LU, Cholesky) or eigenvalue problem:
  relative forward error <= eps cond(A), the first-order bound with the dimension factor of
  the worst case dropped (it is pessimistic by orders of magnitude in practice; the tests
  that use it state the amplification they observe).
- :func:`summed` -- a sum or dot product of ``n`` terms: abs error <= n eps sum |terms|.
- :func:`eigenvalue` -- an eigenvalue of a diagonalizable ``A`` by a backward-stable QR
  algorithm (LAPACK geev): abs error <= n eps ||A||_2 cond_2(V) (Bauer-Fike, backward error
  n eps ||A||, ``V`` the eigenvectors).
- :func:`exponential` -- ``scipy.linalg.expm(X)`` (Pade 13 after ``s`` squarings): normwise
  relative error <= (2^s + 13) eps, each squaring doubling the error of the one before.
"""

from __future__ import annotations

import numpy as np

EPS = float(np.finfo(float).eps)  # 2.22e-16: unit roundoff u = eps / 2


def rounding(k: int) -> float:
    """Relative bound of ``k`` roundings in sequence: ``k eps``."""
    return k * EPS


def solved(A: np.ndarray, factor: float = 1.0) -> float:
    """Relative forward-error bound ``factor eps cond_2(A)`` of a backward-stable solve with
    ``A``; ``factor`` counts the independent solves (or other amplification) compared."""
    return factor * EPS * float(np.linalg.cond(np.asarray(A, dtype=np.result_type(A, float))))


def summed(terms: np.ndarray) -> float:
    """Absolute bound ``n eps sum |terms|`` of a sum (or dot product) of ``n`` terms, the
    worst-case recursive-summation bound (pairwise/blocked BLAS summation is tighter)."""
    t = np.abs(np.asarray(terms, dtype=float))
    return t.size * EPS * float(t.sum())


def eigenvalue(A: np.ndarray) -> float:
    """Absolute error bound ``n eps ||A||_2 cond_2(V)`` of every eigenvalue of the
    diagonalizable ``n x n`` matrix ``A`` computed by a backward-stable QR algorithm
    (Bauer-Fike with the backward error ``n eps ||A||_2``; ``V`` its eigenvectors)."""
    A = np.asarray(A, dtype=float)
    V = np.linalg.eig(A)[1]
    return A.shape[0] * EPS * float(np.linalg.norm(A, 2)) * float(np.linalg.cond(V))


def exponential(X: np.ndarray) -> float:
    """Normwise relative bound ``(2^s + 13) eps`` of ``scipy.linalg.expm(X)``: the Pade 13
    approximant (backward error below eps for ``||X / 2^s||_1 <= theta_13 = 5.37``, 13
    roundings of its evaluation) squared ``s = max(0, ceil(log2(||X||_1 / theta_13)))``
    times, each squaring doubling the relative error (Higham 2005, first order)."""
    norm = float(np.linalg.norm(np.asarray(X, dtype=float), 1))
    s = max(0, int(np.ceil(np.log2(norm / 5.371920351148152)))) if norm > 0 else 0
    return (2.0**s + 13) * EPS
