"""``hsvcs heating`` and ``hsvcs margin --heating aerodynamic`` (docs/model.md §13)."""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest

from hsvcs.analysis.trajectory import MARGIN_COLUMNS
from hsvcs.cli import main
from hsvcs.model.atmosphere import THESIS_ALTITUDE_M, standard_atmosphere
from hsvcs.model.coupling import ThermalCoupling
from hsvcs.model.system import load_model

HEADER = "time_s,mach,altitude_m,t_ref_k,alpha_rad\n"
FIG15_ROWS = "".join(f"{t},12,{THESIS_ALTITUDE_M},0,0.02\n" for t in (0, 5, 10, 20))


def _read(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def _run(capsys, argv):
    try:
        rc = main(argv)
    except SystemExit as exc:
        rc = exc.code
    out = capsys.readouterr()
    return rc, out.out, out.err


def test_heating_command_matches_the_held_condition_field(tmp_path, capsys):
    traj = tmp_path / "t.csv"
    traj.write_text(HEADER + FIG15_ROWS)
    out, png = tmp_path / "h.csv", tmp_path / "h.png"
    rc, text, _ = _run(
        capsys, ["heating", "square", str(traj), "--out", str(out), "--plot", str(png)]
    )
    assert rc == 0 and "wrote" in text
    assert png.read_bytes()[:4] == b"\x89PNG"
    rows = _read(out)
    names = [f"t_wall_eta_{e:.6g}_k" for e in np.linspace(0, 1, 11)]
    assert names[0] == "t_wall_eta_0_k" and names[5] == "t_wall_eta_0.5_k"
    assert list(rows[0]) == [
        "time_s",
        "t_wall_max_k",
        "t_wall_mean_k",
        "t_leading_edge_k",
        "t_ref_equivalent_k",
        "buckled",
        "flutter_mach",
        "margin",
        *names,
    ]
    assert [float(r["time_s"]) for r in rows] == [0, 5, 10, 20]
    # a constant condition: the rows are the field advanced at the held condition
    c = ThermalCoupling.of(load_model("square"))
    p, _, a, _ = standard_atmosphere(THESIS_ALTITUDE_M)
    field = c.thermal.advance(c.initial_state(), 20.0, 12.0, 0.7 * float(p) * 144.0, float(a), 0.02)
    stations = c.thermal.at_eta(field, np.linspace(0, 1, 11))
    assert [float(rows[-1][n]) for n in names] == pytest.approx(stations, rel=1e-7)
    # physics: heats monotonically from the uniform start, leading edge hottest, the
    # compression-side front half hotter than the rear
    t_max = [float(r["t_wall_max_k"]) for r in rows]
    assert t_max[0] == pytest.approx(293.15) and np.all(np.diff(t_max) > 0)
    last = rows[-1]
    assert float(last["t_leading_edge_k"]) == float(last["t_wall_max_k"])
    assert float(last["t_wall_eta_0.3_k"]) > float(last["t_wall_eta_0.7_k"])
    margin = float(last["margin"])
    assert margin == pytest.approx(float(last["flutter_mach"]) / 12.0 - 1.0, rel=1e-6)


def test_margin_with_aerodynamic_heating(tmp_path, capsys):
    traj = tmp_path / "t.csv"
    traj.write_text(HEADER + FIG15_ROWS)
    h, m = tmp_path / "h.csv", tmp_path / "m.csv"
    assert main(["heating", "square", str(traj), "--out", str(h), "--stations", "3"]) == 0
    rc, text, _ = _run(
        capsys, ["margin", "square", str(traj), "--out", str(m), "--heating", "aerodynamic"]
    )
    assert rc == 0 and "aerodynamic heating" in text
    hr, mr = _read(h), _read(m)
    assert list(mr[0]) == list(MARGIN_COLUMNS)
    for a, b in zip(hr, mr, strict=True):
        assert float(a["flutter_mach"]) == pytest.approx(float(b["mach_flutter"]), rel=1e-7)
        assert float(a["t_ref_equivalent_k"]) == pytest.approx(float(b["t_ref_k"]), rel=1e-7)
    # the prescribed mode still reads t_ref_k (all zero here: the cold plate)
    assert main(["margin", "square", str(traj), "--out", str(m)]) == 0
    cold = {float(r["mach_flutter"]) for r in _read(m)}
    assert len(cold) == 1 and math.isclose(cold.pop(), float(hr[0]["flutter_mach"]), rel_tol=1e-6)


@pytest.mark.parametrize(
    ("body", "extra", "needles"),
    [
        ("0,12,25908,0,0\n5,12,25908,0,3.0\n", [], ["column 'alpha_rad', line 3", "3", "rad"]),
        ("0,12,25908,0,0\n5,0.5,25908,0,0\n", [], ["column 'mach', line 3", "0.5", "[1, inf)"]),
        ("0,12,25908,0,0\n5,12,25908,0,0\n2,12,25908,0,0\n", [], ["time_s[2] = 2", "time_s[1]"]),
        ("0,2,20000,0,0.5\n5,2,20000,0,0.5\n", [], ["rows 1 and 2", "detaches", "Mach 2"]),
        ("0,12,25908,0,0\n", ["--stations", "1"], ["--stations", "1", "[2, inf)"]),
        ("0,12,25908,0,0\n", ["--cells", "x"], ["--cells", "x"]),
        ("0,12,25908,0,0\n", ["--max-step", "0"], ["--max-step", "0", "(0, inf) s"]),
    ],
)
def test_heating_errors_are_one_line(tmp_path, capsys, body, extra, needles):
    traj = tmp_path / "t.csv"
    traj.write_text(HEADER + body)
    out = tmp_path / "h.csv"
    rc, _, err = _run(capsys, ["heating", "square", str(traj), "--out", str(out), *extra])
    lines = [ln for ln in err.splitlines() if ": error: " in ln]
    assert rc == 2 and len(lines) == 1 and "Traceback" not in err, err
    for n in needles:
        assert n in lines[0], (n, lines[0])
    assert not out.exists()


def test_heating_without_optional_columns(tmp_path, capsys):
    traj = tmp_path / "t.csv"
    traj.write_text("time_s,mach,altitude_m\n0,10,25000\n4,10,25000\n")
    out = tmp_path / "h.csv"
    assert main(["heating", "square", str(traj), "--out", str(out), "--stations", "2"]) == 0
    rows = _read(out)
    assert float(rows[1]["t_wall_eta_0_k"]) > float(rows[1]["t_wall_eta_1_k"]) > 293.15
    traj.write_text("time_s,altitude_m\n0,25000\n")
    rc, _, err = _run(capsys, ["heating", "square", str(traj), "--out", str(out)])
    assert rc == 2 and "missing column(s) mach" in err
