"""``hsvcs study heating``: computed heating beside the prescribed ramp (hsvcs.analysis.studies).

The expectations come from outside the study's code: the computed case must agree with
``hsvcs margin --heating aerodynamic`` on the trajectory the study wrote, the prescribed
case with ``hsvcs margin`` and with :mod:`hsvcs.analysis.fig15`'s critical time, and the field must
behave as a plate heated at a held condition does (heats monotonically, leading edge
hottest, both cases identical while the plate is still cold). Reduced runs (rows every
0.5 s); the full study is marked slow.
"""

from __future__ import annotations

import csv
import dataclasses
import math

import numpy as np
import pytest

from hsvcs.analysis.fig15 import _critical_time
from hsvcs.analysis.manoeuvre import Manoeuvre, thesis_fig15
from hsvcs.analysis.studies import (
    HEATING_PLATES,
    HeatingScenario,
    heating_scenarios,
    run_heating_study,
)
from hsvcs.cli import main

FIG15 = HeatingScenario("fig15", "Fig. 15 scenario", thesis_fig15(), row_step=0.5)
# Mach 15 at 10 km for 6 s: the cold square plate is stable (its flutter Mach there is about
# 16) and the computed heating drives it unstable within the run
HOT = HeatingScenario(
    "hot",
    "hot low flight",
    Manoeuvre(
        duration=6.0,
        mach_start=15.0,
        mach_end=15.0,
        altitude_start=10000.0,
        altitude_end=10000.0,
        t_ref_end=50.0,
    ),
    row_step=0.25,
)


def _rows(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    return run_heating_study(tmp_path_factory.mktemp("heating"), [FIG15], progress=False)


@pytest.fixture(scope="module")
def hot(tmp_path_factory):
    return run_heating_study(
        tmp_path_factory.mktemp("hot"), [HOT], plates=("square",), progress=False
    )


def _cli_margin(tmp_path, plate, trajectory, *extra):
    out = tmp_path / f"margin_{plate}_{len(extra)}.csv"
    assert main(["margin", plate, str(trajectory), "--out", str(out), *extra]) == 0
    rows = _rows(out)
    t = np.array([float(r["time_s"]) for r in rows])
    margin = np.array([float(r["margin"]) for r in rows])
    return t, margin, [r["kind"] for r in rows]


def test_default_scenarios_are_fig15_and_the_ssp_ascent():
    from hsvcs.analysis.manoeuvre import ascent

    fig15, asc = heating_scenarios()
    assert fig15.manoeuvre == thesis_fig15() and asc.manoeuvre == ascent()
    assert HEATING_PLATES == ("square", "taper_075_sweep_5")
    # the ascent's Mach, altitude and T_ref are those of examples/trajectory_ascent.csv
    from pathlib import Path

    sample = Path(__file__).resolve().parents[1] / "examples" / "trajectory_ascent.csv"
    for r in _rows(sample):
        s = asc.at(float(r["time_s"]))
        for col in ("mach", "altitude_m", "t_ref_k"):
            assert float(s[col]) == pytest.approx(float(r[col]), rel=1e-6, abs=1e-9), col


def test_study_writes_its_files_and_report(study):
    names = {p.name for p in study.files}
    assert {
        "heating_trajectory_fig15.csv",
        "heating_fig15_square.csv",
        "heating_fig15_taper_075_sweep_5.csv",
        "heating_fig15.png",
        "heating_summary.csv",
    } <= names
    for p in study.files:
        assert p.stat().st_size > 0
    assert (study.out / "heating_fig15.png").read_bytes()[:4] == b"\x89PNG"
    report = study.report.read_text()
    for p in study.files:
        assert f"`{p.name}`" in report
    for text in ("prescribed", "computed", "t_ref_equivalent", "hsvcs study heating"):
        assert text in report
    summary = _rows(study.out / "heating_summary.csv")
    assert {(r["plate"], r["heating"]) for r in summary} == {
        (p, h) for p in HEATING_PLATES for h in ("prescribed", "computed")
    }


@pytest.mark.parametrize("plate", HEATING_PLATES)
def test_prescribed_case_reproduces_the_fig15_module(study, plate):
    """The study's prescribed onset (margin along the rows, refined in time) is the time
    at which hsvcs.analysis.fig15's ramp reaches the critical T_ref (critical_t_ref at Mach 12)."""
    case = study.case("fig15", plate)
    tc = _critical_time(plate, thesis_fig15())
    if tc is None:
        assert case.prescribed_onset.time_s is None
    else:
        assert case.prescribed_onset.time_s == pytest.approx(tc, abs=5e-3)
        assert case.prescribed_onset.kind == "flutter"


@pytest.mark.parametrize("plate", HEATING_PLATES)
def test_both_cases_agree_with_hsvcs_margin_on_the_written_trajectory(study, plate, tmp_path):
    case = study.case("fig15", plate)
    traj = study.out / "heating_trajectory_fig15.csv"
    t, margin, _ = _cli_margin(tmp_path, plate, traj, "--heating", "aerodynamic")
    np.testing.assert_array_equal(t, case.rows["time_s"])
    np.testing.assert_allclose(margin, case.computed.margin, rtol=1e-7)  # the CLI writes 8 digits
    bad = np.flatnonzero(margin < 0)
    expect = None if not bad.size else float(t[bad[0]])
    assert case.computed_onset.time_s == expect
    # prescribed: the first unstable row of `hsvcs margin` brackets the refined time
    t, margin, _ = _cli_margin(tmp_path, plate, traj)
    np.testing.assert_allclose(margin, case.prescribed.margin, rtol=1e-7)  # the CLI writes 8 digits
    bad = np.flatnonzero(margin < 0)
    if not bad.size:
        assert case.prescribed_onset.time_s is None
    else:
        j = int(bad[0])
        assert t[j - 1] < case.prescribed_onset.time_s <= t[j]


def test_computed_onset_is_the_first_unstable_row_of_hsvcs_margin(hot, tmp_path):
    """A case that loses stability under computed heating: the onset is the first row
    where `hsvcs margin --heating aerodynamic` gives margin < 0, with its kind; the heating
    goes on and the plate buckles later (K + KT loses definiteness)."""
    case = hot.case("hot", "square")
    t, margin, kind = _cli_margin(
        tmp_path, "square", hot.out / "heating_trajectory_hot.csv", "--heating", "aerodynamic"
    )
    assert margin[0] > 0  # stable cold
    j = int(np.flatnonzero(margin < 0)[0])
    assert case.computed_onset.time_s == t[j] and case.computed_onset.kind == kind[j]
    assert case.computed_onset.row == j
    assert "buckled" in kind[j:]
    first_buckled = kind.index("buckled")
    assert np.all(margin[first_buckled:] == -1.0)
    summary = {r["heating"]: r for r in _rows(hot.out / "heating_summary.csv")}
    assert float(summary["computed"]["onset_time_s"]) == t[j]


@pytest.mark.parametrize("plate", HEATING_PLATES)
def test_held_condition_physics(study, plate):
    """At the Fig. 15 condition (constant Mach and altitude) the wall only heats, the
    leading edge (laminar x^-1/2 peak of the heat flux) is the hottest point, the heating
    lowers the flutter Mach, and both cases start from the same cold plate."""
    case = study.case("fig15", plate)
    o, t0 = case.computed.outputs, case.t0
    assert o["t_wall_max_k"][0] == pytest.approx(t0)
    for k in ("t_wall_mean_k", "t_wall_max_k", "t_leading_edge_k", "t_ref_equivalent_k"):
        assert np.all(np.diff(o[k]) > 0), k
    np.testing.assert_array_equal(o["t_leading_edge_k"][1:], o["t_wall_max_k"][1:])
    assert np.all(np.diff(case.computed.flutter_mach) < 0)
    assert case.computed.flutter_mach[0] == pytest.approx(case.prescribed.mach_flutter[0], rel=1e-6)
    rows = {
        r["heating"]: r for r in _rows(study.out / "heating_summary.csv") if r["plate"] == plate
    }
    # prescribed wall: T_0 + T_ref tau, tau = 1.35 (2 eta - 1)^2 peaks at both edges (1.35)
    # and has the chord mean 1.35 / 3 = 0.45
    t_top = float(rows["prescribed"]["t_ref_k"])
    assert t_top == pytest.approx(300.0 * 5.0 / 9.0)  # 300 degF of T_ref
    assert float(rows["prescribed"]["t_leading_edge_k"]) == pytest.approx(t0 + 1.35 * t_top)
    assert float(rows["prescribed"]["t_wall_mean_k"]) == pytest.approx(t0 + 0.45 * t_top)
    assert float(rows["computed"]["t_ref_k"]) == pytest.approx(o["t_ref_equivalent_k"].max())


def test_cli_study_heating(tmp_path, capsys, monkeypatch):
    short = dataclasses.replace(FIG15, manoeuvre=dataclasses.replace(thesis_fig15(), duration=2.0))
    monkeypatch.setattr("hsvcs.analysis.studies.heating_scenarios", lambda: (short,))
    assert main(["study", "heating", "--out", str(tmp_path), "--no-progress"]) == 0
    text = capsys.readouterr().out
    assert "fig15 square: prescribed" in text and "computed" in text
    assert (tmp_path / "report.md").is_file() and (tmp_path / "heating_fig15.png").is_file()


@pytest.mark.parametrize("opt", [["--fmu", "x.fmu"], ["--n-temps", "5"], ["--altitude", "2e4"]])
def test_cli_study_heating_rejects_thesis_options(tmp_path, capsys, opt):
    try:
        rc = main(["study", "heating", "--out", str(tmp_path), *opt])
    except SystemExit as exc:
        rc = exc.code
    err = capsys.readouterr().err
    assert rc == 2 and opt[0] in err and "thesis" in err


@pytest.mark.slow
def test_full_heating_study(tmp_path):
    """The full study (rows every 0.1 s, both scenarios and plates): every onset is the
    first unstable row of `hsvcs margin` on the written trajectory."""
    res = run_heating_study(tmp_path, progress=False)
    assert len(res.cases) == 4
    for case in res.cases:
        traj = tmp_path / f"heating_trajectory_{case.scenario.name}.csv"
        t, margin, _ = _cli_margin(tmp_path, case.plate, traj, "--heating", "aerodynamic")
        bad = np.flatnonzero(margin < 0)
        assert case.computed_onset.time_s == (None if not bad.size else float(t[bad[0]]))
        if case.scenario.name == "fig15":
            tc = _critical_time(case.plate, thesis_fig15())
            got = case.prescribed_onset.time_s
            assert (got is None) == (tc is None)
            assert tc is None or math.isclose(got, tc, abs_tol=5e-3)
