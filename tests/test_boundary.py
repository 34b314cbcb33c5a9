"""Flutter boundary of the plate (docs/model.md §7, §9): convergence, consistency between
paths, buckling, the thesis' trends (docs/model.md §2, §12), trajectory margin, CLI."""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys
import warnings
from functools import cache

import numpy as np
import pytest

from hsvcs.analysis.boundary import (
    PlateFlutterSystem,
    PoorlyResolvedInstabilityWarning,
    critical_t_ref,
    flutter_boundary,
    flutter_point,
    plate_loci,
    trajectory_margin,
)
from hsvcs.analysis.flutter import find_instability, growth_rate
from hsvcs.analysis.trajectory import margin_csv
from hsvcs.cli import main
from hsvcs.model.system import ReducedModel, load_model

T_HOT = 300 / 1.8  # 300 degF of T_ref [K], the top of the thesis' figures
GEOMETRIES = ("square", "taper_085", "taper_075", "taper_075_sweep_5")


@cache
def model(name: str = "square", n_modes: int | None = None) -> ReducedModel:
    return load_model(name, n_modes=n_modes)


@cache
def boundary(name: str):
    """Flutter Mach at 0-300 degF (16 temperatures), default n_modes, 85,000 ft."""
    return flutter_boundary(model(name), np.linspace(0.0, T_HOT, 16))


# --- convergence (docs/model.md §7) ---------------------------------------------------


@pytest.mark.parametrize("t", [0.0, 150.0])
def test_default_modes_within_one_percent_of_full_ritz_basis(t):
    full = flutter_point(model("square", 0), t)
    red = flutter_point(model("square"), t)
    assert full.kind == red.kind == "flutter" and full.well_resolved
    assert red.mach == pytest.approx(full.mach, rel=0.01)
    assert red.frequency_hz == pytest.approx(full.frequency_hz, rel=0.01)


# --- consistency between paths ------------------------------------------------------


@pytest.mark.parametrize(
    "name,t", [("square", 0.0), ("square", 150.0), ("taper_075_sweep_5", 100.0)]
)
def test_growth_rate_changes_sign_at_reported_flutter_mach(name, t):
    m = model(name)
    p = flutter_point(m, t)
    assert p.kind == "flutter"
    g_lo, g0, g_hi = growth_rate(PlateFlutterSystem(m, t), p.mach * np.array([0.999, 1.0, 1.001]))
    assert g_lo < 0.0 < g_hi
    assert abs(g0) < 0.2 * min(-g_lo, g_hi)  # zero to the root finder's tolerance (1e-4 M)
    assert p.result.growth_rate == pytest.approx(g0, abs=0.2 * min(-g_lo, g_hi))


@pytest.mark.parametrize("name", GEOMETRIES)
def test_flutter_frequency_between_bending_and_torsion_of_heated_plate(name):
    for p in boundary(name).points[::5]:
        f1, f2 = model(name).surface.frequencies_hz(p.t_ref_k)[:2]  # full Ritz basis, vacuum
        assert f1 < p.frequency_hz < f2, (p.t_ref_k, f1, p.frequency_hz, f2)
        assert set(p.dominant_modes[:2]) == {0, 1}  # first bending and first torsion coalesce
        assert p.well_resolved


def test_vectorized_boundary_equals_generic_scalar_search():
    m = model("taper_085")
    fb = flutter_boundary(m, [0.0, 80.0, 160.0], method="grid")
    for p in fb.points:
        ref = find_instability(PlateFlutterSystem(m, p.t_ref_k), 2.0, 100.0, 64)
        assert p.kind == ref.kind
        # the vectorized grid is the scalar search's grid: one brentq on one bracket of one
        # function, the same code path (exact); method="fast": tests/test_flutter_speed.py
        assert p.mach == ref.mach
        assert p.frequency_hz == ref.frequency_hz


@pytest.mark.parametrize("t", [60.0, 140.0])
def test_critical_temperature_inverts_flutter_mach(t):
    m = model("square")
    p = flutter_point(m, t)
    c = critical_t_ref(m, p.mach)
    assert c.kind == "flutter"
    assert c.t_ref_k == pytest.approx(t, rel=2e-3)
    assert c.frequency_hz == pytest.approx(p.frequency_hz, rel=2e-3)


def test_critical_temperature_at_mach_12_matches_spec_calibration():
    """docs/model.md §5: with the default profile the square plate's flutter Mach at
    85,000 ft falls to 12 at T_ref = 285 degF (n_modes = 15 gives about 283)."""
    c = critical_t_ref(model("square"), 12.0)
    assert c.kind == "flutter"
    assert 1.8 * c.t_ref_k == pytest.approx(285.0, abs=5.0)
    assert flutter_point(model("square"), c.t_ref_k).mach == pytest.approx(12.0, rel=1e-3)


def test_critical_temperature_cold_and_stable_cases():
    m = model("square")
    cold = flutter_point(m, 0.0).mach
    assert critical_t_ref(m, 1.2 * cold).kind == "unstable_cold"  # above the cold flutter Mach
    assert critical_t_ref(m, 12.0, t_max=100.0).kind == "stable"


# --- buckling ------------------------------------------------------------------------


@pytest.mark.parametrize("n_modes", [None, 0])
def test_above_buckling_temperature_result_is_buckled(n_modes):
    m = model("square", n_modes)
    tb = m.buckling_t_ref
    assert tb == pytest.approx(m.surface.buckling_t_ref, rel=0.01)
    for t in (1.001 * tb, 1.1 * tb, 1.5 * tb):
        p = flutter_point(m, t)
        assert p.kind == "buckled" and p.mach is None


# --- resolution check (docs/model.md §7) ----------------------------------------------


def test_spurious_top_mode_instability_of_full_basis_is_flagged():
    """docs/model.md §7: tapered plates with the full 25-term basis show a spurious
    kHz instability below the physical flutter; it must be flagged (without the
    classification of issue 18, it is the first root to cross)."""
    with pytest.warns(PoorlyResolvedInstabilityWarning, match="poorly resolved"):
        # method="grid": the brentq that also refines the skipped root below (exact)
        p = flutter_point(model("taper_075", 0), 0.0, skip_single_mode=False, method="grid")
    assert not p.well_resolved and p.frequency_hz > 1000.0
    assert min(p.dominant_modes) >= 12
    assert p.instability == "single_mode"
    with warnings.catch_warnings():
        warnings.simplefilter("error", PoorlyResolvedInstabilityWarning)
        assert flutter_point(model("taper_075"), 0.0).well_resolved
        # by default it is listed apart and the coalescence of the 15-mode model is reported
        full = flutter_point(model("taper_075", 0), 0.0)
    assert full.instability == "coalescence" and full.well_resolved
    assert [r.mach for r in full.outside_theory][0] == pytest.approx(p.mach, rel=1e-12)


# --- thesis trends (docs/model.md §2, §5, §12) ------------------------------------------


@pytest.mark.parametrize("name", GEOMETRIES)
def test_flutter_mach_falls_with_temperature(name):
    b = boundary(name)
    assert b.kind == ["flutter"] * len(b)
    assert np.all(np.diff(b.mach) < 0)


def test_taper_raises_flutter_mach_at_every_temperature():
    sq, r85, r75 = (boundary(n).mach for n in ("square", "taper_085", "taper_075"))
    assert np.all(r75 > r85) and np.all(r85 > sq)


def test_sweep_trend_swept_below_unswept_cold_above_hot():
    """docs/model.md §2, §5: the r = 0.75, theta = 5 deg plate starts slightly below the
    unswept r = 0.75 plate, the gap closes with heating and it ends above."""
    swept, flat = boundary("taper_075_sweep_5").mach, boundary("taper_075").mach
    gap = flat - swept
    assert 0.0 < gap[0] < 0.1 * flat[0]
    assert np.all(np.diff(gap) < 0)
    assert swept[-1] > flat[-1]


def test_square_plate_flutter_mach_range():
    """docs/model.md §12: the thesis reports about 5-45 over 0-300 degF; at 85,000 ft this
    model's cold plates flutter well above the thesis' starting values near 40 (a known
    open difference), and heating brings the flutter Mach down into the thesis' range."""
    b = boundary("square")
    assert b.mach[0] > 45.0
    assert b.mach[-1] < 45.0 and b.mach[-1] < 0.25 * b.mach[0]


# --- loci ----------------------------------------------------------------------------


def test_loci_cross_zero_at_flutter_mach():
    m = model("square")
    p = flutter_point(m, 100.0)
    lc = plate_loci(m, 100.0, np.linspace(0.9, 1.1, 21) * p.mach, n_branches=4)
    assert lc.eigenvalues.shape == (21, 4)  # one root of each pair, 4 branches
    assert np.all(lc.eigenvalues.imag >= 0)
    g = lc.real.max(axis=1)
    assert g[0] < 0 < g[-1]
    assert np.interp(0.0, g, lc.machs) == pytest.approx(p.mach, rel=5e-3)


# --- trajectory margin ---------------------------------------------------------------


def _ramp(tmp_path, n=41):
    """Mach 12 at 85,000 ft, heating 0-300 degF over 20 s (thesis Fig. 14-15 run)."""
    path = tmp_path / "traj.csv"
    t = np.linspace(0.0, 20.0, n)
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["time_s", "mach", "altitude_m", "t_ref_k", "note"])
        for ti in t:
            w.writerow([ti, 12.0, 25908.0, T_HOT * ti / 20.0, "x"])
    return path


def test_trajectory_margin_csv(tmp_path):
    m = model("square")
    res = margin_csv(m, _ramp(tmp_path), tmp_path / "out.csv")
    with (tmp_path / "out.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 41 and {"margin", "kind", "mach_flutter", "t_ref_degf"} <= set(rows[0])
    for i in (0, 20, 40):
        ref = flutter_point(m, res.t_ref_k[i]).mach
        # both are flutter_boundary on the same bracket, each within rtol / 100 of its root
        # (method="fast", started from different continuations): 2 rtol / 100 of M / 12
        assert abs(res.margin[i] - (ref / 12.0 - 1.0)) <= 2 * 0.01 * 1e-4 * ref / 12.0
        assert float(rows[i]["margin"]) == pytest.approx(res.margin[i], rel=1e-6)
    assert np.all(np.diff(res.margin) < 0)
    # the margin turns negative where the critical T_ref at Mach 12 is passed (~19 s)
    tc = critical_t_ref(m, 12.0).t_ref_k
    first = int(np.argmax(res.margin < 0))
    assert res.t_ref_k[first - 1] < tc <= res.t_ref_k[first]
    assert 18.0 < res.time_s[first] < 20.0


def test_trajectory_margin_buckled_and_stable_rows():
    m = model("square")
    tb = m.buckling_t_ref
    res = trajectory_margin(
        m, [0, 1], [12.0, 12.0], [25908.0, 25908.0], [0.0, 1.2 * tb], mach_max=20.0
    )
    assert res.kind == ["stable", "buckled"]
    assert res.margin[0] == math.inf and res.margin[1] == -1.0
    with pytest.raises(ValueError, match=r"mach = 0\.0 is outside the allowed range \[1, inf\)"):
        trajectory_margin(m, [0], [0.0], [25908.0], [0.0])


# --- CLI -----------------------------------------------------------------------------


def test_cli_flutter_json_shape():
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "hsvcs.cli",
            "flutter",
            "square",
            "--t-ref",
            "0",
            "150",
            "--t-ref",
            "400",
            "--json",
        ],
        capture_output=True,
        text=True,
        check=True,
    )
    data = json.loads(out.stdout)
    assert list(data) == ["results"]
    r = data["results"]
    assert [x["t_ref_k"] for x in r] == [0.0, 150.0, 400.0]
    for x in r:
        assert {"t_ref_k", "kind", "mach", "frequency_hz"} <= set(x)
        assert x["kind"] in ("flutter", "divergence", "buckled", "stable")
    # the CLI reports what the Python API computes (same p-method, same tolerance)
    ref = flutter_point(load_model("square"), 0.0).mach
    assert r[0]["kind"] == "flutter" and r[0]["mach"] == pytest.approx(ref, rel=1e-4)
    assert r[2]["kind"] == "buckled" and r[2]["mach"] is None


def test_cli_flutter_altitude_and_mach_max(capsys):
    assert main(["flutter", "square", "--mach-max", "30", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["results"][0]["kind"] == "stable"
    assert main(["flutter", "square", "--json"]) == 0
    high = json.loads(capsys.readouterr().out)["results"][0]["mach"]
    assert main(["flutter", "square", "--altitude", "21000", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["results"][0]["mach"] < high  # denser air


def test_cli_margin_loci_statespace_critical(tmp_path, capsys):
    def run(line: str) -> int:
        return main(line.split())

    traj = _ramp(tmp_path, 5)
    assert run(f"margin square {traj} --out {tmp_path / 'm.csv'}") == 0
    assert (tmp_path / "m.csv").exists()
    assert run(f"loci square --t-ref 100 --n-mach 30 --out {tmp_path}") == 0
    assert (tmp_path / "loci_square_100K.csv").exists()
    assert (tmp_path / "loci_square_100K.png").exists()
    assert run(f"statespace square --mach 12 --t-ref 50 --out {tmp_path / 'ss.npz'}") == 0
    with np.load(tmp_path / "ss.npz") as z:
        assert z["A"].shape == (30, 30) and z["B"].shape == (30, 5)
    ss2 = tmp_path / "ss2.npz"
    assert run(f"statespace square --mach 12 --q-inf 9000 --a-inf 301.7 --out {ss2}") == 0
    # --q-inf without --a-inf: a one-line error, nothing written
    assert run(f"statespace square --mach 12 --q-inf 9000 --out {tmp_path / 'ss3.npz'}") == 2
    assert not (tmp_path / "ss3.npz").exists()
    assert "--q-inf and --a-inf go together" in capsys.readouterr().err
    assert run("critical square --mach 12 --json") == 0
    out = capsys.readouterr().out.strip().splitlines()[-1]
    assert json.loads(out)["results"][0]["kind"] == "flutter"


def test_piston_theory_range_is_flagged():
    # docs/model.md §10: warn where M tau_w is not small; the flag follows M_f tau_w > 1
    from hsvcs.model.aero import MACH_THICKNESS_MAX, PistonTheoryWarning

    m = model("square")
    tau = m.config.airfoil.thickness_ratio
    with pytest.warns(PistonTheoryWarning):
        fb = flutter_boundary(m, [0.0, T_HOT])
    for p in fb.points:
        assert bool(p.piston_theory_issues) == (p.mach * tau > MACH_THICKNESS_MAX)
        assert p.as_dict()["piston_theory_valid"] == (not p.piston_theory_issues)
    assert fb[0].piston_theory_issues and not fb[1].piston_theory_issues
