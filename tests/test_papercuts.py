"""Issue 16, parts 2 and 4: the renamed names of 0.1 still work (with a warning naming the
new one), and the papercuts a new user found (plots in kelvin, titles and legends that fit,
warnings that count, messages that cannot be misread, one rule for times and taper)."""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path

import numpy as np
import pytest

from hsvcs.cli import build_parser, main
from hsvcs.model import limits
from hsvcs.model.config import RANGES, ConfigError, SurfaceConfig, load_config
from hsvcs.model.limits import InputError, RangeError

TRAJ = "0,8,22000,0\n10,10,24000,50\n20,12,25908,150\n"
"""Three rows of a trajectory: time_s, mach, altitude_m, temperature rise [K]."""


def _run(capsys, argv):
    try:
        rc = main(argv)
    except SystemExit as exc:
        rc = exc.code
    out = capsys.readouterr()
    return rc, out.out, out.err


def _lines(err: str, needle: str) -> list[str]:
    return [ln for ln in err.splitlines() if needle in ln]


# -- A. the 0.1 spellings ------------------------------------------------------------------


def _subparsers(parser: argparse.ArgumentParser):
    """(prog, parser) of every (nested) sub-command."""
    for a in parser._actions:
        if isinstance(a, argparse._SubParsersAction):
            for p in dict.fromkeys(a.choices.values()):
                yield p.prog, p
                yield from _subparsers(p)


def test_every_t_ref_option_accepts_the_hidden_delta_t():
    found = []
    for prog, p in _subparsers(build_parser()):
        by_flag = {f: a for a in p._actions for f in a.option_strings}
        if "--t-ref" not in by_flag:
            assert "--delta-t" not in by_flag, prog
            continue
        new, old = by_flag["--t-ref"], by_flag.get("--delta-t")
        assert old is not None, f"{prog}: --t-ref without --delta-t"
        assert (old.dest, old.nargs, old.type) == (new.dest, new.nargs, new.type), prog
        assert old.help == argparse.SUPPRESS and "delta-t" not in p.format_help(), prog
        found.append(prog)
    assert {"hsvcs modes", "hsvcs flutter", "hsvcs loci", "hsvcs statespace"} <= set(found)
    assert "hsvcs plot modes" in found


@pytest.mark.parametrize(
    "old, new",
    [
        (["modes", "square", "--delta-t", "50", "--json"], ["modes", "square", "--t-ref", "50"]),
        (
            ["flutter", "square", "--delta-t", "0", "--delta-t", "100", "--json"],
            ["flutter", "square", "--t-ref", "0", "100"],
        ),
    ],
)
def test_delta_t_means_t_ref_and_says_so_once(capsys, old, new):
    rc, out_old, err = _run(capsys, old)
    assert rc == 0
    warned = _lines(err, "--delta-t")
    assert warned == [
        f"hsvcs {old[0]}: warning: --delta-t is deprecated and will be removed in hsvcs 0.3; "
        "use --t-ref"
    ]
    rc, out_new, err_new = _run(capsys, [*new, "--json"])
    assert rc == 0 and json.loads(out_old) == json.loads(out_new)
    assert "deprecated" not in err_new


def test_delta_t_keeps_the_range_check(capsys):
    rc, _, err = _run(capsys, ["modes", "square", "--delta-t", "nan"])
    assert rc == 2 and "--delta-t" in err and "not a finite number" in err


def _write(path: Path, header: str, body: str = TRAJ) -> Path:
    path.write_text(header + "\n" + body)
    return path


def test_delta_t_k_column_is_read_as_t_ref_k_with_a_warning(tmp_path):
    from hsvcs.analysis.trajectory import read_trajectory

    new = read_trajectory(_write(tmp_path / "new.csv", "time_s,mach,altitude_m,t_ref_k"))
    old_path = _write(tmp_path / "old.csv", "time_s,mach,altitude_m,delta_t_k")
    with pytest.warns(FutureWarning, match=r"'delta_t_k' is deprecated.*rename it to 't_ref_k'"):
        old = read_trajectory(old_path)
    assert set(old) == set(new)
    for c in new:
        np.testing.assert_array_equal(old[c], new[c])


def test_both_names_of_the_column_are_an_error(tmp_path, capsys):
    path = _write(
        tmp_path / "both.csv", "time_s,mach,altitude_m,delta_t_k,t_ref_k", "0,8,22000,0,0\n"
    )
    from hsvcs.analysis.trajectory import read_trajectory

    with pytest.raises(InputError, match="'delta_t_k' and 't_ref_k'.*keep only 't_ref_k'"):
        read_trajectory(path)
    rc, _, err = _run(capsys, ["margin", "square", str(path), "--out", str(tmp_path / "m.csv")])
    assert rc == 2 and "keep only 't_ref_k'" in err
    rc, _, err = _run(capsys, ["heating", "square", str(path), "--out", str(tmp_path / "h.csv")])
    assert rc == 2 and "keep only 't_ref_k'" in err


def test_margin_reads_an_old_trajectory_as_a_new_one(tmp_path, capsys):
    new = _write(tmp_path / "new.csv", "time_s,mach,altitude_m,t_ref_k")
    old = _write(tmp_path / "old.csv", "time_s,mach,altitude_m,delta_t_k")
    rc, _, err = _run(capsys, ["margin", "square", str(new), "--out", str(tmp_path / "n.csv")])
    assert rc == 0 and "deprecated" not in err
    rc, _, err = _run(capsys, ["margin", "square", str(old), "--out", str(tmp_path / "o.csv")])
    assert rc == 0
    assert len(_lines(err, "'delta_t_k' is deprecated")) == 1 and "'t_ref_k'" in err
    assert (tmp_path / "n.csv").read_text() == (tmp_path / "o.csv").read_text()


def test_sweep_grid_delta_t_is_read_as_t_ref(tmp_path):
    from hsvcs.analysis.sweep import load_sweep

    new = tmp_path / "new.toml"
    new.write_text("[grid]\nt_ref = [0.0, 50.0]\n")
    old = tmp_path / "old.toml"
    old.write_text("[grid]\ndelta_t = [0.0, 50.0]\n")
    with pytest.warns(FutureWarning, match=r"grid\.delta_t is deprecated.*grid\.t_ref"):
        assert load_sweep(old).axes == load_sweep(new).axes
    both = tmp_path / "both.toml"
    both.write_text("[grid]\ndelta_t = [0.0]\nt_ref = [0.0]\n")
    with pytest.raises(ConfigError, match=r"keep only grid\.t_ref"):
        load_sweep(both)


# -- B. messages ---------------------------------------------------------------------------


def test_loci_counts_every_temperature_in_the_piston_warning(tmp_path, capsys):
    """T_ref = 0 K flutters at M tau_w > 1 (outside), 150 K well inside: "1 of 2"."""
    from hsvcs.analysis.boundary import flutter_boundary
    from hsvcs.model.system import load_model

    argv = ["loci", "square", "--t-ref", "0", "150", "--n-mach", "12", "--out", str(tmp_path)]
    rc, _, err = _run(capsys, argv)
    assert rc == 0
    tau = load_config("square").airfoil.thickness_ratio
    machs = flutter_boundary(load_model("square"), [0.0, 150.0]).mach
    n_out = int(np.sum(machs * tau > limits.MACH_THICKNESS_MAX))  # the closed-form criterion
    assert n_out == 1
    (line,) = _lines(err, "piston theory")
    assert f"{n_out} of 2 results" in line


def test_critical_counts_every_mach_in_the_piston_warning(capsys):
    tau = load_config("square").airfoil.thickness_ratio
    machs = [40.0, 5.0]
    n_out = sum(m * tau > limits.MACH_THICKNESS_MAX for m in machs)  # 40 tau_w = 1.34
    rc, _, err = _run(capsys, ["critical", "square", "--mach", *map(str, machs)])
    assert rc == 0
    (line,) = _lines(err, "piston theory")
    assert f"{n_out} of 2 results" in line


def test_summed_piston_warnings_pass_other_warnings_through():
    import warnings

    from hsvcs.model.aero import PistonTheoryWarning, summed_piston_warnings

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        with summed_piston_warnings(5):
            warnings.warn(PistonTheoryWarning("a", 2, 3, "first"), stacklevel=1)
            warnings.warn(PistonTheoryWarning("b", 1, 1, "second"), stacklevel=1)
            warnings.warn("other", UserWarning, stacklevel=1)
    piston = [w.message for w in caught if isinstance(w.message, PistonTheoryWarning)]
    assert [(m.outside, m.total, m.example) for m in piston] == [(3, 5, "first")]
    assert [str(w.message) for w in caught if w.category is UserWarning] == ["other"]


def test_margin_names_the_margin_in_words(tmp_path, capsys):
    path = _write(tmp_path / "t.csv", "time_s,mach,altitude_m,t_ref_k")
    out = tmp_path / "m.csv"
    rc, text, _ = _run(capsys, ["margin", "square", str(path), "--out", str(out)])
    assert rc == 0
    assert "(flutter)" not in text and "smallest flutter margin" in text
    assert "(M_flutter / M - 1)" in text
    with out.open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    worst = min(rows, key=lambda r: float(r["margin"]))
    assert f"{float(worst['margin']):.4g} (M_flutter / M - 1)" in text
    assert f"t = {float(worst['time_s']):g} s" in text
    assert f"{worst['kind']} at Mach {float(worst['mach_flutter']):.4g}" in text


def test_margin_and_heating_reject_decreasing_times_alike(tmp_path, capsys, monkeypatch):
    # an empty runtime cache: a bad file is refused before the compiled runtime is built
    # (no build note on stderr)
    monkeypatch.setenv("HSVCS_CACHE_DIR", str(tmp_path / "cache"))
    path = _write(
        tmp_path / "t.csv",
        "time_s,mach,altitude_m,t_ref_k",
        "0,8,22000,0\n20,12,25908,150\n10,10,24000,50\n",
    )
    expected = "time_s[2] = 10 s is before time_s[1] = 20 s (allowed: non-decreasing times)"
    for cmd in ("margin", "heating"):
        rc, out, err = _run(capsys, [cmd, "square", str(path), "--out", str(tmp_path / "o.csv")])
        assert rc == 2 and err == f"hsvcs {cmd}: error: {expected}\n" and out == ""
    from hsvcs.analysis.boundary import trajectory_margin
    from hsvcs.model.system import load_model

    with pytest.raises(RangeError, match=r"time_s\[1\] = 1 s is before time_s\[0\] = 2 s"):
        trajectory_margin(load_model("square"), [2.0, 1.0], [12, 12], [25908, 25908], [0, 0])


def test_check_fmu_says_the_file_does_not_exist(tmp_path, capsys):
    missing = tmp_path / "missing.fmu"
    rc, out, err = _run(capsys, ["check-fmu", str(missing)])
    assert (rc, out) == (2, "")
    assert err == f"hsvcs check-fmu: error: FMU '{missing}' does not exist\n"


@pytest.mark.parametrize("cmd", ["margin", "heating"])
def test_semicolon_separated_csv_gets_a_hint(tmp_path, capsys, cmd):
    path = tmp_path / "t.csv"
    path.write_text("time_s;mach;altitude_m;t_ref_k\n0;8;22000;0\n")
    rc, _, err = _run(capsys, [cmd, "square", str(path), "--out", str(tmp_path / "o.csv")])
    assert rc == 2 and len(err.splitlines()) == 1
    assert "the file seems to use ';' as separator; hsvcs expects commas" in err


def test_taper_has_one_range_for_config_fmu_and_sweep():
    from hsvcs.analysis.sweep import GRID_RANGES
    from hsvcs.fmu.variables import variable_specs

    spec = {v.name: v for v in variable_specs()}["taper"]
    assert RANGES["planform.taper"] is limits.TAPER and GRID_RANGES["taper"] is limits.TAPER
    assert limits.TAPER.text() == "(0, 1]"  # r = c_tip / c_r: a tip chord, at most the root's
    assert (spec.min, spec.max, spec.min_exclusive, spec.max_exclusive) == (0.0, 1.0, True, False)
    assert "(0, 1]" in spec.description and "0 excluded" in spec.description
    for r in (0.0, 0.05, 0.5, 1.0, 1.0 + 1e-9, -0.5):  # 0.05: plate still thin enough
        allowed = 0.0 < r <= 1.0
        assert spec.range.contains(r) is allowed
        try:
            SurfaceConfig().with_overrides(taper=r)
            config_ok = True
        except ConfigError:
            config_ok = False
        assert config_ok is allowed, r


# -- B. figures ----------------------------------------------------------------------------


@pytest.fixture
def figures(monkeypatch):
    """The figures hsvcs.analysis.plots.save is asked to write, drawn (still written)."""
    from hsvcs.analysis import plots

    drawn = []
    real = plots.save

    def spy(fig, path, dpi=110):
        out = real(fig, path, dpi)
        fig.canvas.draw()  # at the figure's own dpi, which the tests measure in
        drawn.append(fig)
        return out

    monkeypatch.setattr(plots, "save", spy)
    return drawn


def _texts(fig):
    """Every text drawn: titles, labels, legend entries and the tick labels of the ticks
    inside each axis' view (matplotlib keeps, but does not draw, the others)."""
    from matplotlib.text import Text

    ticks, drawn = set(), []
    for ax in fig.findobj(lambda a: hasattr(a, "xaxis") and hasattr(a, "yaxis")):
        for axis in (ax.xaxis, ax.yaxis):
            lo, hi = sorted(axis.get_view_interval())
            for tick in axis.get_major_ticks() + axis.get_minor_ticks():
                ticks.update({id(tick.label1), id(tick.label2)})
                if lo - 1e-9 * (hi - lo) <= tick.get_loc() <= hi + 1e-9 * (hi - lo):
                    drawn += [tick.label1, tick.label2]
    drawn += [t for t in fig.findobj(Text) if id(t) not in ticks]
    return [t for t in drawn if t.get_visible() and t.get_text().strip()]


def _inside(fig, bbox) -> bool:
    f = fig.bbox
    return (
        f.x0 - 0.5 <= bbox.x0
        and bbox.x1 <= f.x1 + 0.5
        and f.y0 - 0.5 <= bbox.y0
        and (bbox.y1 <= f.y1 + 0.5)
    )


def _check_all_text_inside(fig):
    r = fig.canvas.get_renderer()
    for t in _texts(fig):
        assert _inside(fig, t.get_window_extent(r)), t.get_text()


def test_thesis_flutter_figure_fits_and_has_its_degf_axis(tmp_path, figures):
    from hsvcs.analysis import studies

    studies.run_thesis_study(tmp_path, n_temps=3, steps=[studies.fig12], progress=False)
    (fig,) = figures
    assert "Fig. 12" in fig.get_suptitle()
    _check_all_text_inside(fig)
    (ax,) = fig.axes[:1]
    assert ax.get_xlabel() == "temperature rise T_ref [K]"
    (sec,) = ax.child_axes
    assert "degF" in sec.get_xlabel()
    # a temperature difference: 1 K = 1.8 degF, no offset
    np.testing.assert_allclose(sec.get_xlim(), 1.8 * np.array(ax.get_xlim()), rtol=1e-12)


def test_other_temperature_plots_are_in_kelvin_only(tmp_path, figures):
    from hsvcs.analysis.plots import plot_flutter_mach, plot_frequencies, plot_modes
    from hsvcs.analysis.sweep import plot_summary
    from hsvcs.model.surface import build_surface

    t = np.linspace(0.0, 150.0, 4)
    plot_frequencies(t, np.ones((1, 4, 2)), ["square"], tmp_path / "f.png", "frequencies")
    plot_flutter_mach(t, [("square", 40.0 - 0.1 * t)], tmp_path / "m.png", "flutter")
    plot_modes(build_surface(load_config("square")), tmp_path / "modes.png", (0.0, 100.0), 2)
    rows = [
        {
            "taper": 1.0,
            "sweep_rad": 0.0,
            "plate_thickness_m": 0.07,
            "mach": 10.0,
            "t_ref_k": v,
            "flutter_mach": 40.0 - 0.1 * v,
            "piston_theory_valid": True,
        }
        for v in t
    ]
    plot_summary(rows, tmp_path / "s.png", "(edge)")
    assert len(figures) == 4
    for fig in figures:
        text = " ".join(x.get_text() for x in _texts(fig))
        assert "degF" not in text and "°F" not in text, text
        _check_all_text_inside(fig)
    for fig in (figures[0], figures[1], figures[3]):
        assert fig.axes[0].get_xlabel() == "temperature rise T_ref [K]"
        assert not fig.axes[0].child_axes


def test_long_titles_are_wrapped_inside_the_figure():
    from hsvcs.analysis.plots import new_figure, suptitle

    fig = new_figure((4.0, 3.0), layout="constrained")
    fig.subplots()
    title = "a rather long title " * 8 + "\nsecond line " * 2
    t = suptitle(fig, title)
    fig.canvas.draw()
    assert t.get_text().replace("\n", " ").split() == title.split()  # only re-broken
    assert t.get_text().count("\n") > title.count("\n")
    _check_all_text_inside(fig)


def test_loci_legend_is_outside_every_panel(tmp_path, figures):
    from hsvcs.analysis.boundary import flutter_point, plate_loci
    from hsvcs.analysis.plots import plot_loci
    from hsvcs.model.system import load_model

    model = load_model("square")
    lc = plate_loci(model, 150.0, np.linspace(2.0, 30.0, 15), n_branches=6)
    pt = flutter_point(model, 150.0, mach_max=30.0)
    assert pt.kind == "flutter"
    plot_loci(lc, tmp_path / "l.png", title="square: T_ref = 150 K, " * 6, instability=pt.result)
    (fig,) = figures
    r = fig.canvas.get_renderer()
    (legend,) = fig.legends
    box = legend.get_window_extent(r)
    assert len(legend.get_texts()) == 7  # six branches and the flutter point
    for ax in fig.axes:
        assert not box.overlaps(ax.get_window_extent(r))
        assert ax.get_legend() is None
    _check_all_text_inside(fig)
