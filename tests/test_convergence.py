"""Convergence you can see (issue 18): n_modes = "auto", the terms + 2 estimate on every
flutter, critical-temperature and margin result, and ``hsvcs converge``."""

from __future__ import annotations

import csv
import json
import warnings

import numpy as np
import pytest

from hsvcs.analysis.boundary import critical_t_ref, flutter_point, trajectory_margin
from hsvcs.cli.commands import main
from hsvcs.model.config import from_mapping, load_config
from hsvcs.model.surface import build_surface, with_terms
from hsvcs.model.system import auto_modes, reduce

DESIGN = {"planform": {"taper": 0.5, "sweep": 0.3, "plate_thickness": 0.05}}


def _quiet(fn, *a, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # piston-theory range; ill-conditioned terms-9 stress
        return fn(*a, **kw)


def test_a_users_file_gets_auto_and_thesis_files_keep_15():
    assert from_mapping(DESIGN).discretization.n_modes == "auto"
    assert load_config("square").discretization.n_modes == 15


@pytest.mark.parametrize("cfg", [from_mapping(DESIGN), load_config("taper_075_sweep_5")])
def test_default_answer_converged_from_terms_5_to_9(cfg):
    """The done-when of issue 18: with n_modes = "auto" the default answer changes by
    less than 1 % from terms 5 to 9, is a coalescence, and its estimate says converged;
    the single-mode roots of the full basis are listed apart, never the answer."""
    cfg = cfg.with_overrides(n_modes="auto")
    pts = {}
    for terms in (5, 7, 9):
        m = _quiet(reduce, _quiet(build_surface, with_terms(cfg, terms).with_overrides()))
        pts[terms] = _quiet(flutter_point, m, 0.0, convergence=(terms == 5))
        full = _quiet(flutter_point, reduce(m.surface, 0), 0.0)
        assert full.instability == "coalescence"
        # the full basis and the few auto modes: the same coalescence (auto keeps 3 modes at
        # terms 5 and truncates the coupling of the others: 1.1 % on taper_075_sweep_5)
        assert full.mach == pytest.approx(pts[terms].mach, rel=0.02)
        for r in full.outside_theory:  # each moves away under refinement: listed apart
            assert r.classification.label == "single_mode" and r.mach < full.mach
    ref = pts[9]
    for p in pts.values():
        assert p.instability == "coalescence" and p.dominant_modes[:2] in ([1, 0], [0, 1])
        assert abs(p.mach / ref.mach - 1) < 0.01
        assert abs(p.frequency_hz / ref.frequency_hz - 1) < 0.02
    c = pts[5].convergence
    assert c is not None and c.converged and c.terms == 7
    assert c.value_change == pytest.approx(abs(pts[5].mach / pts[7].mach - 1), rel=1e-12)


def test_auto_modes_are_those_converged_to_half_a_percent():
    s = build_surface(from_mapping(DESIGN))
    n = auto_modes(s)
    fine = build_surface(with_terms(s.config, 7))
    f5, f7 = s.frequencies_hz()[: n + 1], fine.frequencies_hz()[: n + 1]
    change = np.abs(f5 / f7 - 1)
    assert np.all(change[:n] < 0.005) and change[n] >= 0.005


def test_estimate_flags_the_unconverged_near_buckling_answer():
    """docs/model.md §4: near buckling the default 25-term basis is not converged; the
    estimate says so for critical T_ref and the flutter Mach at 300 degF."""
    m = reduce(build_surface(load_config("square")))
    hot = _quiet(flutter_point, m, 166.67, convergence=True)
    assert hot.converged is False
    crit = _quiet(critical_t_ref, m, 12.0, convergence=True)
    assert crit.convergence is not None and crit.convergence.terms == 7
    res = _quiet(
        trajectory_margin,
        m,
        [0.0, 1.0],
        [10.0, 12.0],
        [25908.0] * 2,
        [0.0, 166.67],
        convergence=True,
    )
    assert res.convergence is not None and not res.convergence.converged


def test_cli_json_and_text_marks(capsys, tmp_path):
    toml = tmp_path / "my_design.toml"
    toml.write_text("[planform]\ntaper = 0.5\nsweep = 0.3\nplate_thickness = 0.05\n")
    assert main(["flutter", str(toml), "--t-ref", "0", "100", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)["results"]
    assert out[0]["converged"] is True and out[0]["convergence"]["terms"] == 7
    assert out[1]["converged"] is False
    assert main(["flutter", str(toml), "--t-ref", "0", "100"]) == 0
    cap = capsys.readouterr()
    assert "structural damping: zeta = 0" in cap.out and "NOT CONVERGED" in cap.out
    assert cap.err.count("not converged") == 1 and "--terms 7" in cap.err
    assert main(["flutter", "square", "--damping-ratio", "0.01", "--json"]) == 0
    (r,) = json.loads(capsys.readouterr().out)["results"]
    assert r["mach"] == pytest.approx(74.0, abs=0.5)  # issue 18's check (test_damping)


def test_converge_command_table(capsys, tmp_path):
    out = tmp_path / "c.csv"
    assert (
        main(["converge", "square", "--terms-max", "6", "--modes", "15", "auto", "--out", str(out)])
        == 0
    )
    text = capsys.readouterr().out
    assert "57.76 at" in text and "auto" in text
    rows = list(csv.DictReader(out.open()))
    assert len(rows) == 4 and {r["terms"] for r in rows} == {"5", "6"}
    r0 = next(r for r in rows if r["terms"] == "5" and r["n_modes_setting"] == "15")
    assert float(r0["mach"]) == pytest.approx(57.8, abs=0.05)  # thesis 57.8 (README)
