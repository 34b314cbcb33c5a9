"""Generic p-method on systems with analytical stability boundaries."""

import math

import numpy as np
import pytest

from hsvcs.analysis.flutter import (
    CallableSystem,
    StateSpaceFamily,
    critical_parameter,
    find_instability,
    growth_rate,
    loci,
    stability_exponents,
)
from tolerance import eigenvalue, rounding, solved


class Oscillators:
    """Uncoupled oscillators q_i'' + c_i(M) q_i' + k_i(M) q_i = 0.

    c_i(M) = c0_i - c1_i M, k_i(M) = k0_i - k1_i M (unit masses).
    Roots: (-c +/- sqrt(c^2 - 4k)) / 2. A damping zero at M = c0/c1 with
    k > 0 is flutter at omega = sqrt(k); a stiffness zero at M = k0/k1 with
    c > 0 is divergence.
    """

    def __init__(self, c0, c1, k0, k1):
        self.c0, self.c1, self.k0, self.k1 = map(np.asarray, (c0, c1, k0, k1))
        self.n_dof = len(self.c0)

    def _A(self, c, k):
        n = self.n_dof
        A = np.zeros(c.shape[:-1] + (2 * n, 2 * n))
        idx = np.arange(n)
        A[..., idx, n + idx] = 1.0
        A[..., n + idx, idx] = -k
        A[..., n + idx, n + idx] = -c
        return A

    def state_matrices(self, machs):
        M = np.asarray(machs, dtype=float)[:, None]
        return self._A(self.c0 - self.c1 * M, self.k0 - self.k1 * M)

    def no_flow_matrix(self):
        """Undamped structure: roots on the imaginary axis (k0 > 0)."""
        return self._A(np.zeros(self.n_dof)[None], self.k0[None])[0]


def test_protocol_and_stacked_eigs():
    sys_ = Oscillators([0.2, 1.0], [0.0, 0.1], [1.0, 4.0], [0.0, 0.0])
    assert isinstance(sys_, StateSpaceFamily)
    machs = np.linspace(0.5, 5, 7)
    lam = stability_exponents(sys_, machs)
    assert lam.shape == (7, 4)
    A = sys_.state_matrices(machs)
    for i, M in enumerate(machs):
        c, k = 1.0 - 0.1 * M, 4.0
        ref = (-c + np.sqrt(complex(c * c - 4 * k))) / 2
        # geev's rounding (Bauer-Fike) plus the closed form's (a few roundings of |ref|)
        assert np.min(np.abs(lam[i] - ref)) <= eigenvalue(A[i]) + rounding(8) * abs(ref)
        assert np.all(np.diff(lam[i].real) <= 0.0)  # sorted by decreasing real part (exact)


def test_flutter_with_branch_switch():
    # branch 1: Re = -0.1 at all M; branch 2: Re = -(1 - 0.3 M)/1 -> overtakes
    # branch 1 at M = 3, crosses zero at M = 1/0.3; frequency then sqrt(4)/(2 pi)
    sys_ = Oscillators([0.2, 2.0], [0.0, 0.6], [1.0, 4.0], [0.0, 0.0])
    r = find_instability(sys_, 0.5, 10.0, n_grid=10, rtol=1e-10)
    assert r.kind == "flutter"
    # here and below: brentq guarantees |dM| <= rtol M (1e-10); 10x that for the rounding
    # of the growth rate near the root (eps ||A|| / |dg/dM| ~ 1e-15 M)
    assert r.mach == pytest.approx(1 / 0.3, rel=1e-9)
    assert r.frequency_hz == pytest.approx(2 / (2 * math.pi), rel=1e-9)
    assert r.eigenvalue.imag > 0
    # decoupled oscillators: the other block's share is eigenvector rounding, eps cond(V)
    A = sys_.state_matrices([r.mach])[0]
    np.testing.assert_allclose(r.participation, [0.0, 1.0], atol=solved(np.linalg.eig(A)[1]))
    assert r.dominant_modes() == [1]
    assert abs(r.growth_rate) < 1e-8
    g = growth_rate(sys_, [r.mach * (1 - 1e-6), r.mach * (1 + 1e-6)])
    assert g[0] < 0 < g[1]


def test_default_rtol():
    sys_ = Oscillators([2.0], [0.6], [4.0], [0.0])
    r = find_instability(sys_, 0.5, 10.0)
    assert abs(r.mach - 1 / 0.3) <= 1e-4 * (1 / 0.3)


def test_divergence():
    sys_ = Oscillators([0.5, 0.5], [0.0, 0.0], [1.0, 9.0], [0.0, 1.5])  # k2 = 0 at M = 6
    r = find_instability(sys_, 1.0, 20.0, rtol=1e-10)
    assert r.kind == "divergence"
    assert r.mach == pytest.approx(6.0, rel=1e-9)
    assert r.frequency_hz == 0.0
    assert r.dominant_modes() == [1]


def test_buckled_and_undamped_no_flow_is_not_buckled():
    ok = Oscillators([0.1] * 3, [0.0] * 3, [1.0, 1e4, 1e8], [0.0] * 3)
    r = find_instability(ok, 1.0, 5.0)
    assert r.kind == "stable" and r.mach is None
    bad = Oscillators([0.1, 0.1], [0.0, 0.0], [1.0, -0.25], [0.0, 0.0])
    r = find_instability(bad, 1.0, 5.0)
    assert r.kind == "buckled" and r.mach is None
    assert r.eigenvalue == pytest.approx(0.5)  # sqrt(0.25), no-flow system
    # without no_flow_matrix the tiny-Mach system is used
    fn = CallableSystem(bad.state_matrices)
    assert find_instability(fn, 1.0, 5.0).kind == "buckled"


def test_unstable_at_mach_min_searches_below():
    sys_ = Oscillators([2.0], [0.6], [4.0], [0.0])
    r = find_instability(sys_, 5.0, 10.0, rtol=1e-10)
    assert r.kind == "flutter" and r.below_mach_min
    assert r.mach == pytest.approx(1 / 0.3, rel=1e-9)


def test_plain_callable_and_validation():
    sys_ = Oscillators([2.0], [0.6], [4.0], [0.0])
    r = find_instability(sys_.state_matrices, 0.5, 10.0, rtol=1e-8)
    assert r.mach == pytest.approx(1 / 0.3, rel=1e-8)
    with pytest.raises(ValueError, match="mach_max"):
        find_instability(sys_, 5.0, 1.0)
    with pytest.raises(ValueError, match="mach_min"):
        find_instability(sys_, 0.0, 1.0)
    with pytest.raises(ValueError, match="shape"):
        find_instability(lambda m: np.zeros((2, 2)), 1.0, 2.0)


def test_critical_parameter():
    # parameter p lowers the stiffness k = 4 - 2 p at fixed damping 0.3:
    # divergence at p = 2; flutter variant: damping 0.3 - 0.1 p -> p = 3
    def div(p):
        return Oscillators([0.3], [0.0], [4.0], [0.0])._A(
            np.full((p.size, 1), 0.3), (4 - 2 * p)[:, None]
        )

    r = critical_parameter(div, 0.0, 5.0, rtol=1e-10)
    assert r.kind == "divergence" and r.value == pytest.approx(2.0, rel=1e-9)

    def flu(p):
        return Oscillators([0.3], [0.0], [4.0], [0.0])._A(
            (0.3 - 0.1 * p)[:, None], np.full((p.size, 1), 4.0)
        )

    r = critical_parameter(flu, -1.0, 5.0, rtol=1e-10)
    assert r.kind == "flutter" and r.value == pytest.approx(3.0, rel=1e-9)
    assert r.frequency_hz == pytest.approx(2 / (2 * math.pi), rel=1e-9)
    scalar = lambda p: flu(np.array([p]))[0]
    r2 = critical_parameter(scalar, -1.0, 5.0, rtol=1e-10, vectorized=False)
    assert r2.value == pytest.approx(3.0, rel=1e-9)
    assert critical_parameter(flu, -1.0, 2.0).kind == "stable"
    assert critical_parameter(flu, 4.0, 5.0).kind == "unstable_at_min"


def test_loci_tracks_branches_through_frequency_crossing(tmp_path):
    # branch a: omega = 1, Re = -0.1; branch b: omega = 0.5 + M/4 crosses it at
    # M = 2 with Re = -0.3. Sorting by frequency would swap them; tracking must not.
    class Crossing(Oscillators):
        def state_matrices(self, machs):
            M = np.asarray(machs, float)[:, None]
            w = np.concatenate([np.ones_like(M), 0.5 + M / 4], axis=1)
            c = np.array([[0.2, 0.6]]) * np.ones_like(M)
            return self._A(c, w**2 + c**2 / 4)  # roots -c/2 +/- i w

    sys_ = Crossing([0, 0], [0, 0], [1, 1], [0, 0])
    machs = np.linspace(0.0, 4.0, 41)
    L = loci(sys_, machs)
    assert L.real.shape == (41, 4)
    tol = max(eigenvalue(A) for A in sys_.state_matrices(machs))  # geev's rounding
    for j in range(4):
        assert np.ptp(L.real[:, j]) <= 2 * tol  # each tracked branch keeps its damping
    up = L.upper_branches()
    assert len(up) == 2
    reals = sorted(L.real[0, up])
    assert reals == pytest.approx([-0.3, -0.1])
    jb = [j for j in up if abs(L.real[0, j] + 0.3) <= tol][0]
    np.testing.assert_allclose(
        L.frequency_hz[:, jb],
        (0.5 + machs / 4) / (2 * math.pi),
        rtol=rounding(4),
        atol=tol / (2 * math.pi),
    )
    from hsvcs.analysis.plots import plot_loci

    png = plot_loci(L, tmp_path / "loci.png", title="test")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
