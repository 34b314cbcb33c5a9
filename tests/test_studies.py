"""The thesis study: files, report, Table 3 against the thesis, Fig. 10-11 trends, Fig. 15 hook
(Fig. 15 itself, hsvcs.analysis.fig15, is tested in test_fig15.py)."""

from __future__ import annotations

import csv
from dataclasses import replace

import numpy as np
import pytest

from hsvcs.analysis.studies import (
    FIGURES,
    THESIS_GEOMETRIES,
    THESIS_TABLE3,
    Artifact,
    run_thesis_study,
    thesis_config,
)
from hsvcs.cli import main
from hsvcs.model.config import load_config

EXPECTED = [
    "table3_frequencies.csv",
    "fig10_frequencies_square.csv",
    "fig10_frequencies_square.png",
    "fig11_frequencies_taper_075_sweep_5.csv",
    "fig11_frequencies_taper_075_sweep_5.png",
    "fig12_flutter_mach.csv",
    "fig12_flutter_mach.png",
    "fig13_flutter_mach.csv",
    "fig13_flutter_mach.png",
    "thesis_comparison.csv",
    "convergence_square.csv",
    "fig15_tip_displacement.csv",
    "fig15_tip_displacement.png",
    "report.md",
]


@pytest.fixture(scope="module")
def study(tmp_path_factory, fig15_result):
    out = tmp_path_factory.mktemp("study")

    def fig15_run(fmu, manoeuvre, n_modes):  # the session's Fig. 15 simulation (same scenario)
        assert manoeuvre == fig15_result.manoeuvre and n_modes is None
        return fig15_result

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr("hsvcs.analysis.fig15.run", fig15_run)
        return run_thesis_study(out, n_temps=7, progress=False)


def _rows(path):
    with path.open() as fh:
        return list(csv.DictReader(fh))


@pytest.mark.parametrize("name", list(THESIS_GEOMETRIES))
def test_study_geometries_are_the_model_files(name):
    assert thesis_config(name) == replace(load_config(name), name=name)


def test_study_writes_every_file_and_report_lists_them(study):
    for f in EXPECTED:
        assert (study.out / f).stat().st_size > 0, f
    report = (study.out / "report.md").read_text()
    for f in EXPECTED[:-1]:
        assert f"`{f}`" in report
    for text in (
        "1.35 (2 eta - 1)^2",
        "85,000 ft",
        "piston theory",
        "N = 5",
        "n_modes = 15",
        "Fig. 15",
        "taper_075_sweep_5",
        "p-method crossing",
    ):
        assert text in report


def test_csvs_carry_kelvin_and_degf_over_0_to_300_degf(study):
    for f in ("fig10_frequencies_square.csv", "fig12_flutter_mach.csv", "fig13_flutter_mach.csv"):
        rows = _rows(study.out / f)
        k = np.array([float(r["t_ref_k"]) for r in rows])
        F = np.array([float(r["t_ref_degf"]) for r in rows])
        np.testing.assert_allclose(F, 1.8 * k, rtol=1e-6)
        assert F[0] == 0.0 and F[-1] == pytest.approx(300.0)
    fig13 = _rows(study.out / "fig13_flutter_mach.csv")[0]
    assert {"mach_square", "mach_taper_085", "mach_taper_075_sweep_5", "kind_square"} <= set(fig13)


def test_table3_against_thesis(study):
    """Square plate: the thesis' own 25-term model (same basis span); r = 0.5, theta = 10:
    NASTRAN within 1% with a converged basis (docs/model.md §2), 25 terms within 2.5%."""
    rows = _rows(study.out / "table3_frequencies.csv")
    for k, r in enumerate(rows):
        assert float(r["square_hsvcs_hz"]) == pytest.approx(
            THESIS_TABLE3["square_model"][k], rel=1e-3
        )
        nastran = THESIS_TABLE3["r050_nastran"][k]
        assert float(r["r050_sweep10_hsvcs_n8_hz"]) == pytest.approx(nastran, rel=0.01)
        assert float(r["r050_sweep10_hsvcs_hz"]) == pytest.approx(nastran, rel=0.025)


def test_frequency_trends_figs_10_11(study):
    """Thesis: frequencies fall with T_ref and the first two approach each other,
    less so for the tapered swept plate."""
    gaps = []
    for f in ("fig10_frequencies_square.csv", "fig11_frequencies_taper_075_sweep_5.csv"):
        f12 = np.array([[float(r["f1_hz"]), float(r["f2_hz"])] for r in _rows(study.out / f)])
        assert np.all(np.diff(f12, axis=0) < 0)
        gap = f12[:, 1] - f12[:, 0]
        assert np.all(np.diff(gap) < 0)
        gaps.append(gap[-1] / gap[0])
    assert gaps[1] > gaps[0]


def test_comparison_reports_altitude_for_mach_40(study):
    rows = {r["quantity"]: r for r in _rows(study.out / "thesis_comparison.csv")}
    h = float(rows["altitude [m] where cold square M_f = 40"]["hsvcs"])
    assert 15e3 < h < 25908.0  # lower (denser) than 85,000 ft
    conv = _rows(study.out / "convergence_square.csv")
    # issue 3: the default modes are within 1% of the full Ritz basis at 0 and 150 K;
    # docs/model.md §7: near buckling (300 degF) cold modes converge more slowly
    assert all(abs(float(r["diff_pct"])) < 1.0 for r in conv if float(r["t_ref_k"]) <= 150.0)
    assert all(abs(float(r["diff_pct"])) < 3.0 for r in conv)
    # docs/model.md §4: refining the 25-term basis lowers the hot flutter Mach (Ritz softening
    # of the heated plate) and barely moves the cold one
    basis = _rows(study.out / "basis_convergence_square.csv")
    hot = [float(r[list(r)[3]]) for r in basis]
    cold = [float(r[list(r)[1]]) for r in basis]
    assert hot[0] > hot[1] > hot[2]
    assert max(cold) / min(cold) - 1 < 0.01


def test_study_steps_run_in_order_and_end_with_fig15(tmp_path):
    """Fig. 15 is the study's last step; run_thesis_study runs the steps it is given, in order."""
    assert FIGURES[-1].__name__ == "fig15"
    seen = []

    def step(name):
        def fn(ctx):
            seen.append(name)
            p = ctx.path(f"{name}.csv")
            p.write_text("a\n1\n")
            return Artifact(f"step {name}", (p,), (f"from {name}",))

        fn.__name__ = name
        return fn

    run_thesis_study(tmp_path, n_temps=2, progress=False, steps=[step("b"), step("a")])
    assert seen == ["b", "a"]
    report = (tmp_path / "report.md").read_text()
    assert report.index("### step b") < report.index("### step a")
    assert "`b.csv`" in report and "from a" in report


def test_cli_study(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr("hsvcs.analysis.studies.FIGURES", FIGURES[:2])  # quick: no Fig. 15
    assert main(["study", "thesis", "--out", str(tmp_path), "--n-temps", "3", "--no-progress"]) == 0
    assert (tmp_path / "report.md").exists() and (
        tmp_path / "fig10_frequencies_square.png"
    ).exists()
    assert "report.md" in capsys.readouterr().out


@pytest.mark.slow
def test_full_thesis_study(tmp_path, fmu_path):
    ctx = run_thesis_study(tmp_path, progress=False, fmu=fmu_path)
    assert ctx.t_ref_k.size == 31
    for f in EXPECTED:
        assert (tmp_path / f).exists()
