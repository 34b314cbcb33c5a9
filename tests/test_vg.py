"""V-g / V-f branches tracked by eigenvector correlation (hsvcs.analysis.vg, hsvcs vg).

References: the typical section's characteristic quartic (its damping branches are its
roots) and its closed-form flutter Mach (Routh-Hurwitz); the p-method root of
find_instability / flutter_point (an independent search: max Re over all roots, not one
tracked branch); the cold modes' frequencies from the symmetric eigenproblem (model.omega).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from hsvcs.analysis.boundary import flutter_point
from hsvcs.analysis.flutter import find_instability
from hsvcs.analysis.typical_section import (
    TypicalSection,
    characteristic_coefficients,
    closed_form_flutter_mach,
)
from hsvcs.analysis.vg import mac_matrix, unstable_branch, vg_family, vg_mach, vg_q
from hsvcs.cli import main
from hsvcs.model.limits import RangeError
from hsvcs.model.system import load_model
from tolerance import eigenvalue

CROSSING_RTOL = 1e-6  # the bound; both searches refine to 1e-10 relative


@pytest.fixture(scope="module")
def sec():
    return TypicalSection.representative()


@pytest.fixture(scope="module")
def square():
    return load_model("square")


@pytest.fixture(scope="module")
def sec_vg(sec):
    return vg_family(sec, np.linspace(2.0, 30.0, 57))


def test_typical_section_branches_are_the_quartic_roots(sec, sec_vg):
    """At every tracked Mach the two branches are the upper roots of det(Mass s^2 + C_A s +
    K + K_A) = 0, whose coefficients come from exact polynomial arithmetic."""
    coeffs = characteristic_coefficients(sec)
    A = sec.state_matrices(sec_vg.values)
    for k, M in enumerate(sec_vg.values):
        roots = np.roots([float(c(M)) for c in reversed(coeffs)])
        upper = np.sort_complex(roots[roots.imag >= 0])
        got = np.sort_complex(sec_vg.eigenvalues[k])
        # eigenvalues to Bauer-Fike; the quartic's roots (companion matrix) likewise, x 10
        tol = 10 * eigenvalue(A[k]) + 1e-12 * np.abs(roots).max()
        assert np.abs(got - upper).max() <= tol, (M, got, upper)


def test_typical_section_crossing_is_the_closed_form_flutter_mach(sec, sec_vg):
    first = sec_vg.first_crossing
    assert first is not None
    assert abs(first.value - closed_form_flutter_mach(sec)) <= CROSSING_RTOL * first.value
    pm = find_instability(sec, 2.0, 30.0, rtol=1e-10)
    assert pm.kind == "flutter"
    assert abs(first.value - pm.mach) <= CROSSING_RTOL * pm.mach
    assert abs(first.frequency_hz - pm.frequency_hz) <= 1e-6 * pm.frequency_hz


def test_typical_section_branches_are_continuous(sec, sec_vg):
    """MAC tracking on the coarse grid equals nearest-eigenvalue tracking on a grid 64 times
    finer (where each root moves far less than the roots are apart) at the coarse points."""
    fine = np.linspace(2.0, 30.0, 56 * 64 + 1)
    lam = np.linalg.eigvals(sec.state_matrices(fine))
    lam = np.array([np.sort_complex(r[r.imag >= 0]) for r in lam])
    track = [lam[0]]
    for row in lam[1:]:
        prev = track[-1]
        order = [int(np.argmin(np.abs(row - p))) for p in prev]
        assert len(set(order)) == len(order)
        track.append(row[order])
    coarse = np.array(track)[::64]
    on_grid = np.isin(sec_vg.values, fine[::64])  # refined steps insert points between
    assert on_grid.sum() == 57
    # the coarse result's columns are labelled by cold mode, the fine ones by start order
    perm = [int(np.argmin(np.abs(coarse[0] - x))) for x in sec_vg.eigenvalues[0]]
    np.testing.assert_allclose(sec_vg.eigenvalues[on_grid], coarse[:, perm], rtol=1e-9)
    assert not sec_vg.ambiguous.any()


def test_damping_g_convention(sec_vg):
    lam = sec_vg.eigenvalues
    assert np.all(lam.imag > 0)  # both branches oscillate over this range
    np.testing.assert_array_equal(sec_vg.damping_g, 2 * lam.real / np.abs(lam.imag))
    np.testing.assert_array_equal(sec_vg.frequency_hz, np.abs(lam.imag) / (2 * math.pi))


@pytest.mark.parametrize("t_ref", [0.0, 100.0])
def test_plate_crossing_equals_p_method_root(square, t_ref):
    res = vg_mach(square, t_ref, np.linspace(2.0, 100.0, 50))
    pt = flutter_point(square, t_ref, rtol=1e-10)
    first = res.first_crossing
    assert first is not None and pt.mach is not None
    assert abs(first.value - pt.mach) <= CROSSING_RTOL * pt.mach
    assert abs(first.frequency_hz - pt.frequency_hz) <= 1e-6 * pt.frequency_hz
    # the same tracking names the branch for flutter's report
    assert unstable_branch(square, t_ref, pt.mach, pt.result.eigenvector) == first.cold_mode
    # a crossing is where that branch's g changes sign on the tracked points
    j = first.branch
    below = res.values < first.value
    assert res.damping_g[below, j][-1] < 0 < res.damping_g[~below, j][0]
    assert not res.ambiguous.any()


def test_labels_are_the_cold_modes(square):
    """Started at (almost) no flow on the cold plate, the branch labelled k oscillates at
    cold mode k's frequency (model.omega: the symmetric eigenproblem K phi = w^2 M phi), and
    its eigenvector is that mode."""
    res = vg_q(square, 0.0, 10.0, np.array([1e-6, 1e-5]))
    f0 = square.omega[res.cold_modes] / (2 * math.pi)
    np.testing.assert_allclose(res.frequency_hz[0], f0, rtol=1e-9)
    np.testing.assert_array_equal(np.sort(res.cold_modes), np.arange(square.n))
    V = res.end_vectors
    assert V is not None
    n = square.n
    for j, k in enumerate(res.cold_modes):
        e = np.zeros(n)
        e[k] = 1.0
        assert mac_matrix(V[:n, j : j + 1], e[:, None])[0, 0] > 1 - 1e-9


def test_q_sweep_crossing_is_flutter_at_that_altitude(square):
    """Over q at Mach 40, the first crossing is the q whose ISA altitude has flutter Mach 40."""
    from hsvcs.analysis.envelope import FixedMachSystem

    res = vg_q(square, 0.0, 40.0, np.linspace(1e5, 1e7, 60))
    first = res.first_crossing
    assert first is not None
    h, inside = FixedMachSystem(square, 0.0, 40.0).altitude(first.value)
    assert inside[0]
    pt = flutter_point(square, 0.0, float(h[0]), rtol=1e-10)
    assert abs(pt.mach - 40.0) <= CROSSING_RTOL * 40.0


def test_grid_checked(square):
    with pytest.raises(RangeError, match="machs"):
        vg_mach(square, 0.0, np.array([5.0, 3.0]))
    with pytest.raises(RangeError, match="machs"):
        vg_mach(square, 0.0, np.array([0.5, 3.0]))
    with pytest.raises(RangeError, match="q_inf"):
        vg_q(square, 0.0, 10.0, np.array([-1.0, 3.0]))


def test_cli_vg_and_flutter_branch(tmp_path, capsys):
    out = tmp_path / "vg"
    assert main(["vg", "square", "--t-ref", "0", "--n-points", "40", "--out", str(out)]) == 0
    js = json.loads((out / "vg_square_0K.json").read_text())
    csvs = sorted(out.glob("vg_square_0K_mode*.csv"))
    assert len(csvs) == 15 and (out / "vg_square_0K.png").stat().st_size > 0
    head = csvs[0].read_text().splitlines()[0]
    assert head == "mach,frequency_hz,damping_g,real_per_s"
    capsys.readouterr()
    assert main(["flutter", "square", "--t-ref", "0", "--json"]) == 0
    fl = json.loads(capsys.readouterr().out)["results"][0]
    first = js["first_crossing"]
    assert fl["branch"] == first["cold_mode"]
    # the CLI's flutter search refines to 1e-4 relative (its default rtol)
    assert abs(first["value"] - fl["mach"]) <= 1e-4 * fl["mach"]
    data = np.loadtxt(
        out / f"vg_square_0K_mode{first['cold_mode']:02d}.csv", delimiter=",", skiprows=1
    )
    assert data[0, 2] < 0 < data[-1, 2]


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["vg", "square", "--q-range", "1", "10", "--out", "x"], "--q-range needs --mach"),
        (["vg", "square", "--mach", "10", "--out", "x"], "--mach goes with --q-range"),
        (["vg", "square", "--q-range", "10", "1", "--mach", "5", "--out", "x"], "QMAX = 1 Pa"),
        (["flutter", "square", "--mach", "10", "--altitude", "0"], "--altitude does not go"),
    ],
)
def test_cli_mistakes(capsys, argv, needle):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert needle in err and "Traceback" not in err
