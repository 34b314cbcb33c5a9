"""Parameter sweeps: file validation, rows against the thesis and independent calls, the
Dask path, the command and the summary plot."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from hsvcs.analysis.boundary import critical_t_ref, flutter_point
from hsvcs.analysis.sweep import load_sweep, plot_summary, run_dask, run_serial, write_results
from hsvcs.cli import main
from hsvcs.model.config import ConfigError
from hsvcs.model.system import load_model

SWEEP = """
config = "square"
n_frequencies = 2
[grid]
taper = [1.0, 0.75]
sweep = [0.0, -0.0872665]
t_ref = {start = 0.0, stop = 120.0, num = 3}
mach = [12.0]
"""

# thesis Table 3 (docs/model.md §12): the square plate's first two cold frequencies [Hz]
THESIS_SQUARE_F12 = (14.28, 34.62)


@pytest.fixture(scope="module")
def sweep_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("sweep") / "s.toml"
    path.write_text(SWEEP)
    return path


@pytest.fixture(scope="module")
def spec(sweep_file):
    return load_sweep(sweep_file)


@pytest.fixture(scope="module")
def serial(spec):
    return run_serial(spec, progress=False)


def _row(rows, taper, sweep, dt):
    (r,) = [r for r in rows if (r["taper"], r["sweep_rad"], r["t_ref_k"]) == (taper, sweep, dt)]
    return r


def test_grid_size_and_order(spec, serial):
    assert spec.n_points == 2 * 2 * 1 * 3 * 1 == len(serial)
    assert [r["t_ref_k"] for r in serial[:3]] == [0.0, 60.0, 120.0]
    assert {(r["taper"], r["sweep_rad"]) for r in serial} == {
        (1.0, 0.0),
        (1.0, -0.0872665),
        (0.75, 0.0),
        (0.75, -0.0872665),
    }


def test_rows_against_the_thesis(serial):
    """Cold square plate frequencies = thesis Table 3 (model column) within 0.1 %, and the
    thesis' trends: taper raises the flutter Mach at every temperature, heating lowers it."""
    cold = _row(serial, 1.0, 0.0, 0.0)
    np.testing.assert_allclose([cold["f1_hz"], cold["f2_hz"]], THESIS_SQUARE_F12, rtol=1e-3)
    for dt in (0.0, 60.0, 120.0):
        assert (
            _row(serial, 0.75, 0.0, dt)["flutter_mach"] > _row(serial, 1.0, 0.0, dt)["flutter_mach"]
        )
    sq = [_row(serial, 1.0, 0.0, dt)["flutter_mach"] for dt in (0.0, 60.0, 120.0)]
    assert sq[0] > sq[1] > sq[2]


def test_rows_against_direct_analysis(serial):
    """A row equals the analysis of the same plate built from the overrides by hand."""
    row = _row(serial, 0.75, -0.0872665, 120.0)
    model = load_model("square", taper=0.75, sweep=-0.0872665)
    fp = flutter_point(model, 120.0)
    assert row["flutter_kind"] == fp.kind == "flutter"
    # the sweep runs flutter_boundary / critical_t_ref on the same model: the same code
    # path, but continued from the row's lower temperatures (method="fast": the march and
    # the Newton start depend on them): both are the unstable end of a bracket of width
    # rtol / 100 (1e-6) around the same root, so within 1e-6 of each other
    assert row["flutter_mach"] == pytest.approx(fp.mach, rel=1e-6, abs=0)
    assert row["margin"] == row["flutter_mach"] / 12.0 - 1
    assert row["critical_t_ref_k"] == critical_t_ref(model, 12.0).t_ref_k
    assert row["piston_theory_valid"] == (fp.mach * 0.0336 <= 1.0)


def test_dask_gives_the_physical_rows(spec, serial):
    """The Dask path: every grid point once, and the same physics as above."""
    pytest.importorskip("dask.distributed")
    rows = run_dask(spec, n_workers=2, progress=False)
    assert len(rows) == spec.n_points
    cold = _row(rows, 1.0, 0.0, 0.0)
    np.testing.assert_allclose([cold["f1_hz"], cold["f2_hz"]], THESIS_SQUARE_F12, rtol=1e-3)
    for r in rows:
        assert r["margin"] == r["flutter_mach"] / r["mach"] - 1.0  # flutter_margin's formula
    assert rows == serial  # the unit of work is a geometry: same inputs, same function


def test_cmd_sweep_serial_writes_csv_and_summary(sweep_file, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["sweep", str(sweep_file), "--out", str(out), "--serial", "--no-progress"]) == 0
    with (out / "sweep.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 12
    assert {"taper", "sweep_rad", "t_ref_k", "mach", "flutter_mach", "margin", "f1_hz"} <= set(
        rows[0]
    )
    assert (out / "sweep_summary.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "12 points (4 geometries)" in capsys.readouterr().out


def test_plot_summary_marks_the_points_outside_piston_theory(serial, tmp_path, monkeypatch):
    """One curve per geometry at the first Mach; the points with M_f tau_w > 1 ringed."""
    import hsvcs.analysis.plots as plots

    drawn = {}

    def spy(ax, x, y, outside, label=True):
        drawn.setdefault("outside", []).append(np.asarray(outside, dtype=bool))
        return real(ax, x, y, outside, label)

    real = plots.mark_outside
    monkeypatch.setattr(plots, "mark_outside", spy)
    path = plot_summary(serial, tmp_path / "summary.png", "(edge)")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert len(drawn["outside"]) == 4
    expected = [r["flutter_mach"] * 0.0336 > 1.0 for r in serial]
    assert np.concatenate(drawn["outside"]).tolist() == expected


def test_write_results_csv(serial, tmp_path):
    path = write_results(serial, tmp_path)
    assert path.read_text().count("\n") == len(serial) + 1


@pytest.mark.parametrize(
    "text, key",
    [
        ("[grid]\ntaper = [1.5]\n", "grid.taper = 1.5 is outside the allowed range"),
        ("[grid]\ntaper = [0.0]\n", "grid.taper = 0.0 is outside the allowed range"),
        ("[grid]\nmach = [0.5]\n", "grid.mach"),
        ('[grid]\nmach = ["fast"]\n', "grid.mach = 'fast' is not a number"),
        ("[grid]\nwingspan = [1.0]\n", "wingspan"),
        ("speed = 3\n", "speed"),
        ("altitude_m = 1e6\n", "altitude_m"),
        ("n_frequencies = 0\n", "n_frequencies"),
        ("[grid]\nt_ref = {start = 0.0, stop = 1.0}\n", "grid.t_ref"),
    ],
)
def test_bad_sweep_files(tmp_path, text, key):
    p = tmp_path / "bad.toml"
    p.write_text(text)
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        load_sweep(p)
