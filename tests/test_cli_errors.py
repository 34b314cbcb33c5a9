"""Every user mistake is one line on stderr naming the option / key / column and line,
the value and the allowed range, with exit status 2 and no traceback (hsvcs.model.limits)."""

from __future__ import annotations

import sys
import time
from pathlib import Path

import pytest

from hsvcs.cli import main
from hsvcs.model.config import ConfigError, SurfaceConfig
from hsvcs.model.limits import RangeError


def _run(capsys, argv):
    """Exit status and stderr of main(argv): argparse errors exit, run-time errors return."""
    try:
        rc = main(argv)
    except SystemExit as exc:
        rc = exc.code
    return rc, capsys.readouterr().err


def _one_error_line(err: str) -> str:
    lines = [ln for ln in err.splitlines() if ln.strip()]
    errors = [ln for ln in lines if ": error: " in ln]
    assert len(errors) == 1, err
    assert "Traceback" not in err
    return errors[0]


@pytest.mark.parametrize(
    "argv, needles",
    [
        (["critical", "square", "--mach", "0.5"], ["--mach", "0.5", "[1, inf)"]),
        (["critical", "square", "--mach", "-3"], ["--mach", "-3", "[1, inf)"]),
        (
            ["statespace", "square", "--mach", "0.5", "--out", "x.npz"],
            ["--mach", "0.5", "[1, inf)"],
        ),
        (
            [
                "statespace",
                "square",
                "--mach",
                "12",
                "--q-inf",
                "-1",
                "--a-inf",
                "300",
                "--out",
                "x.npz",
            ],
            ["--q-inf", "-1", "[0, inf) Pa"],
        ),
        (
            [
                "statespace",
                "square",
                "--mach",
                "12",
                "--q-inf",
                "9e3",
                "--a-inf",
                "0",
                "--out",
                "x.npz",
            ],
            ["--a-inf", "0", "(0, inf) m/s"],
        ),
        (["modes", "square", "--t-ref", "nan"], ["--t-ref", "nan", "not a finite number"]),
        (
            ["flutter", "square", "--t-ref", "0", "inf"],
            ["--t-ref", "inf", "not a finite number"],
        ),
        (["loci", "square", "--mach-min", "0"], ["--mach-min", "0", "[1, inf)"]),
        (["loci", "square", "--mach-min", "30", "--mach-max", "20"], ["--mach-min", "30", "20"]),
        (["flutter", "square", "--altitude", "1e6"], ["--altitude", "1e6", "[-5004, 81020] m"]),
        (["flutter", "square", "--mach-max", "abc"], ["--mach-max", "abc", "not a number"]),
        (["flutter", "square", "--n-modes", "30"], ["--n-modes", "30", "[0, 25]"]),
        (["modes", "square", "--terms", "0"], ["--terms", "0", "[1, 14] (integers)"]),
        (["modes", "square", "--count", "2.5"], ["--count", "2.5", "not an integer"]),
        (["plot", "flutter", "square", "--n-temps", "1"], ["--n-temps", "1", "[2, inf)"]),
        (["critical", "square", "--mach", "12", "--t-max", "-5"], ["--t-max", "-5", "(0, inf) K"]),
        (["modes", "no_such_plate"], ["no_such_plate", "shipped: square"]),
    ],
)
def test_cli_option_mistakes(capsys, monkeypatch, tmp_path, argv, needles):
    monkeypatch.chdir(tmp_path)  # nothing is written into the source tree
    rc, err = _run(capsys, argv)
    line = _one_error_line(err)
    assert rc == 2
    for n in needles:
        assert n in line, (n, line)


def test_cli_run_time_mistakes_exit_2(capsys, tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('[planform]\ntaper = "abc"\n')
    rc, err = _run(capsys, ["modes", str(bad)])
    line = _one_error_line(err)
    assert rc == 2 and "planform.taper" in line and "'abc' is not a number" in line
    assert "(0, 1]" in line
    rc, err = _run(capsys, ["modes", "no_such_plate"])
    assert rc == 2 and "neither a file nor a shipped configuration" in _one_error_line(err)


TRAJ_HEADER = "time_s,mach,altitude_m,t_ref_k\n"


@pytest.mark.parametrize(
    "body, needles",
    [
        ("0,12,25908,0\n1,0.5,25908,0\n", ["column 'mach'", "line 3", "0.5", "[1, inf)"]),
        (
            "0,12,25908,0\n1,inf,25908,0\n",
            ["column 'mach'", "line 3", "inf", "not a finite number"],
        ),
        ("0,12,25908,abc\n", ["column 't_ref_k'", "line 2", "'abc' is not a number"]),
        ("0,12,90000,0\n", ["column 'altitude_m'", "line 2", "90000", "[-5004, 81020] m"]),
        ("0,12,25908,\n", ["column 't_ref_k'", "line 2", "not a number"]),
    ],
)
def test_trajectory_cells(capsys, tmp_path, body, needles):
    path = tmp_path / "traj.csv"
    path.write_text(TRAJ_HEADER + body)
    rc, err = _run(capsys, ["margin", "square", str(path), "--out", str(tmp_path / "m.csv")])
    line = _one_error_line(err)
    assert rc == 2 and str(path) in line
    for n in needles:
        assert n in line, (n, line)
    assert not (tmp_path / "m.csv").exists()


def test_trajectory_file_problems(capsys, tmp_path):
    rc, err = _run(capsys, ["margin", "square", str(tmp_path / "none.csv"), "--out", "m.csv"])
    assert rc == 2 and "trajectory file" in _one_error_line(err) and "does not exist" in err
    p = tmp_path / "cols.csv"
    p.write_text("time_s,mach\n0,12\n")
    rc, err = _run(capsys, ["margin", "square", str(p), "--out", "m.csv"])
    line = _one_error_line(err)
    assert rc == 2 and "missing column(s) altitude_m, t_ref_k" in line


def test_margin_help_lists_columns_and_sample(capsys):
    with pytest.raises(SystemExit):
        main(["margin", "--help"])
    out = capsys.readouterr().out
    for col in ("time_s", "mach", "altitude_m", "t_ref_k", "examples/trajectory_ascent.csv"):
        assert col in out


def test_sample_trajectory_runs(tmp_path, capsys):
    from pathlib import Path

    sample = Path(__file__).resolve().parents[1] / "examples" / "trajectory_ascent.csv"
    assert main(["margin", "square", str(sample), "--out", str(tmp_path / "m.csv")]) == 0
    assert "wrote" in capsys.readouterr().out


def test_unreachable_scheduler_fails_fast_in_one_line(tmp_path, capsys, monkeypatch):
    pytest.importorskip("dask.distributed")
    monkeypatch.setattr("hsvcs.analysis.sweep.SCHEDULER_TIMEOUT_S", 1.0)  # default 5 s
    sweep = tmp_path / "s.toml"
    sweep.write_text('config = "square"\n[grid]\nt_ref = [0.0]\nmach = [12.0]\n')
    t0 = time.perf_counter()
    rc, err = _run(
        capsys,
        [
            "sweep",
            str(sweep),
            "--out",
            str(tmp_path / "o"),
            "--scheduler",
            "tcp://127.0.0.1:1",
            "--no-progress",
        ],
    )
    # a guard against a hang, not a performance claim: the 1 s timeout is honoured when the
    # command ends well before Dask's own connect timeout (distributed.comm.timeouts.connect,
    # 30 s), with room for importing Dask on a loaded machine
    assert time.perf_counter() - t0 < 20.0
    line = _one_error_line(err)
    assert rc == 2 and "tcp://127.0.0.1:1" in line and "no Dask scheduler answered" in line


def test_missing_dask_names_the_extra(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "dask.distributed", None)  # import fails
    sweep = tmp_path / "s.toml"
    sweep.write_text('config = "square"\n[grid]\nt_ref = [0.0]\nmach = [12.0]\n')
    rc, err = _run(capsys, ["sweep", str(sweep), "--out", str(tmp_path / "o"), "--no-progress"])
    line = _one_error_line(err)
    assert rc == 2 and "pip install 'hsvcs[sweep]'" in line and "--serial" in line


def test_piston_theory_validity_is_one_summary_line(capsys):
    """Three flutter points above M tau_w = 1 (cold plates) and one critical T_ref below
    Mach 2: one warning line for the command, counting them."""
    assert main(["flutter", "square", "--t-ref", "0", "10", "20"]) == 0
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if "piston theory" in ln]
    assert len(lines) == 1 and "3 of 3 results" in lines[0] and "docs/model.md §10" in lines[0]
    assert main(["critical", "square", "--mach", "1.5", "12"]) == 0
    lines = [ln for ln in capsys.readouterr().err.splitlines() if "piston theory" in ln]
    assert len(lines) == 1 and "mach = 1.5 < 2" in lines[0]


def test_python_api_uses_the_same_rules():
    from hsvcs.analysis.boundary import critical_t_ref, flutter_boundary
    from hsvcs.model.system import load_model

    m = load_model("square")
    with pytest.raises(RangeError, match=r"mach = 0\.5 is outside the allowed range \[1, inf\)"):
        critical_t_ref(m, 0.5)
    with pytest.raises(RangeError, match=r"t_ref\[1\] = nan is not a finite number"):
        flutter_boundary(m, [0.0, float("nan")])
    with pytest.raises(RangeError, match=r"mach_min = 0\.0 is outside"):
        flutter_boundary(m, 0.0, mach_min=0.0)
    from hsvcs.analysis.statespace import linearize

    with pytest.raises(
        RangeError, match=r"q_inf = -1\.0 is outside the allowed range \[0, inf\) Pa"
    ):
        linearize(m, 12.0, -1.0, 300.0, 0.0)
    with pytest.raises(RangeError, match=r"t_ref = nan is not a finite number"):
        linearize(m, 12.0, 1e4, 300.0, float("nan"))
    with pytest.raises(ConfigError, match="unknown override 'wingspan'; allowed: .*taper"):
        SurfaceConfig().with_overrides(wingspan=3.0)
    with pytest.raises(ConfigError, match=r"planform\.taper = 'abc' is not a number"):
        SurfaceConfig().with_overrides(taper="abc")


@pytest.mark.parametrize(
    "argv",
    [
        ["plot", "flutter", "square", "--count", "3"],
        ["plot", "frequencies", "square", "--altitude", "20000"],
    ],
)
def test_options_that_do_not_apply_are_not_offered(capsys, argv):
    rc, err = _run(capsys, argv)
    assert rc == 2 and "unrecognized arguments" in _one_error_line(err)


def test_loci_draws_the_branches_it_says(tmp_path, capsys):
    """--branches 3: three distinct branches (one per conjugate pair) in the CSV."""
    import numpy as np

    assert (
        main(
            [
                "loci",
                "square",
                "--t-ref",
                "50",
                "--n-mach",
                "12",
                "--branches",
                "3",
                "--mach-min",
                "30",
                "--mach-max",
                "60",
                "--out",
                str(tmp_path),
            ]
        )
        == 0
    )
    assert "(3 branches; flutter at Mach" in capsys.readouterr().out
    path = tmp_path / "loci_square_50K.csv"
    header = path.read_text().splitlines()[0].split(",")
    assert header == [
        "mach",
        "re_1_per_s",
        "re_2_per_s",
        "re_3_per_s",
        "frequency_1_hz",
        "frequency_2_hz",
        "frequency_3_hz",
    ]
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    f = data[:, 4:]
    assert np.all(f[0, :-1] < f[0, 1:])  # lowest-frequency first, none repeated
    assert (tmp_path / "loci_square_50K.png").read_bytes()[:4] == b"\x89PNG"


def test_study_without_an_fmu_fails_first_in_one_line(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)  # outside the checkout: no FMU, no build_fmu.py
    rc, err = _run(capsys, ["study", "thesis", "--out", str(tmp_path / "s"), "--no-progress"])
    line = _one_error_line(err)
    assert rc == 2 and "no FMU at 'models/HSVControlSurface.fmu'" in line
    assert (
        "hsvcs build-fmu --dest models/HSVControlSurface.fmu" in line
        and not (tmp_path / "s").exists()
    )


@pytest.mark.parametrize(
    "argv,fragment",
    [
        # --config bakes a design into the pythonfmu FMU too (issue 20): a missing one is named
        (
            ["--config", "no_such_design.toml"],
            "hsvcs build-fmu: error: --config 'no_such_design.toml': config "
            "'no_such_design.toml' is neither a file nor a shipped configuration",
        ),
        (["--readme", "no_such_README.md"], "--readme 'no_such_README.md': no such file"),
        (["--native", "--readme"], "--readme needs the Python FMU (not --native)"),
    ],
)
def test_build_fmu_mistakes_are_one_line_before_building(
    tmp_path, capsys, monkeypatch, argv, fragment
):
    monkeypatch.chdir(tmp_path)
    rc, err = _run(capsys, ["build-fmu", "--dest", str(tmp_path / "x.fmu"), *argv])
    assert rc == 2 and fragment in _one_error_line(err)
    assert not (tmp_path / "x.fmu").exists()


def test_build_fmu_readme_without_the_table_markers(tmp_path, capsys, monkeypatch):
    from hsvcs import build

    monkeypatch.setattr(build, "build", lambda dest: Path(dest).write_bytes(b"") or Path(dest))
    readme = tmp_path / "README.md"
    readme.write_text("# no table here\n")
    rc, err = _run(
        capsys, ["build-fmu", "--dest", str(tmp_path / "x.fmu"), "--readme", str(readme)]
    )
    assert rc == 2 and "no generated variable table" in _one_error_line(err)
    assert readme.read_text() == "# no table here\n"


def test_names_of_0_1_cli_module_still_import_with_a_warning():
    """0.1's ``hsvcs.cli`` was one module: its public names resolve from the package."""
    import hsvcs.cli
    from hsvcs.cli import commands, common

    for name, part in (("load_cli_config", common), ("cmd_modes", commands)):
        hsvcs.cli.__dict__.pop(name, None)
        with pytest.warns(DeprecationWarning, match=rf"use hsvcs\.cli\.{part.__name__[10:]}"):
            assert getattr(hsvcs.cli, name) is getattr(part, name)
    with pytest.raises(AttributeError, match="no attribute 'no_such_name'"):
        hsvcs.cli.no_such_name  # noqa: B018
