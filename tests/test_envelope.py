"""Flutter at a fixed Mach and the flutter envelope (hsvcs.analysis.envelope, hsvcs envelope).

References: the standard atmosphere's pressure (ambiance) for the altitude inversion; the
Mach search of flutter_point at the reported altitude (an independent search, over Mach,
against the q search at a fixed Mach); q = gamma p M^2 / 2; hsvcs margin for the margin.
"""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from hsvcs.analysis.boundary import flutter_point
from hsvcs.analysis.envelope import (
    P_MAX_PA,
    P_MIN_PA,
    altitude_at_pressure,
    flutter_at_mach,
    flutter_envelope,
)
from hsvcs.cli import main
from hsvcs.model.atmosphere import ALTITUDE_MAX_M, ALTITUDE_MIN_M, standard_atmosphere
from hsvcs.model.system import load_model
from tolerance import rounding

RTOL = 1e-9  # both searches refine to this; compared to 1e-6


@pytest.fixture(scope="module")
def square():
    return load_model("square")


def test_altitude_at_pressure_round_trip():
    h = np.array([-5000.0, 0.0, 11000.0, 25908.0, 47000.0, 80000.0])
    p = standard_atmosphere(h)[0]
    got, inside = altitude_at_pressure(p)
    assert inside.all()
    np.testing.assert_allclose(standard_atmosphere(got)[0], p, rtol=1e-10)
    got, inside = altitude_at_pressure(np.array([2 * P_MAX_PA, 0.5 * P_MIN_PA]))
    assert not inside.any()
    np.testing.assert_array_equal(got, [ALTITUDE_MIN_M, ALTITUDE_MAX_M])


@pytest.mark.parametrize("mach, t_ref", [(40.0, 0.0), (20.0, 100.0)])
def test_flutter_q_matches_flutter_mach_at_its_altitude(square, mach, t_ref):
    r = flutter_at_mach(square, mach, t_ref, rtol=RTOL)
    assert r.kind == "flutter" and r.inside_atmosphere
    assert r.q_flutter_pa is not None and r.altitude_m is not None
    p = standard_atmosphere(r.altitude_m)[0]
    gamma = square.config.discretization.gamma
    assert abs(0.5 * gamma * p * mach**2 - r.q_flutter_pa) <= 1e-9 * r.q_flutter_pa
    pt = flutter_point(square, t_ref, r.altitude_m, rtol=RTOL)
    assert pt.kind == "flutter"
    assert abs(pt.mach - mach) <= 1e-6 * mach
    assert abs(pt.frequency_hz - r.frequency_hz) <= 1e-6 * pt.frequency_hz


def test_outside_the_atmosphere_is_said(square):
    """At Mach 2 the cold square plate needs a dynamic pressure above any the ISA reaches."""
    r = flutter_at_mach(square, 2.0, 0.0)
    assert r.kind == "flutter" and not r.inside_atmosphere
    assert r.q_flutter_pa > 0.5 * 1.4 * P_MAX_PA * 4.0
    assert "below the standard atmosphere's range" in r.where
    assert r.as_dict()["altitude_m"] is None


def test_buckled_plate(square):
    tb = square.buckling_t_ref
    assert tb is not None
    assert flutter_at_mach(square, 10.0, 1.1 * tb).kind == "buckled"


def test_envelope_points_and_monotonic(square):
    """Each envelope point is flutter_point at its (T_ref, altitude); thinner air flutters at
    a higher Mach (monotonic in altitude, cooler plate later)."""
    h = np.linspace(5000.0, 30000.0, 6)
    env = flutter_envelope(square, [0.0, 100.0], h)
    for i, t in enumerate(env.t_ref_k):
        for j, hj in enumerate(h):
            pt = flutter_point(square, float(t), float(hj))
            # the same search (flutter_boundary) on the same matrices, batched differently: the
            # fast method's march and Newton start continue from the conditions before, so each
            # reports the unstable end of a bracket of width rtol / 100 around the same root:
            # both lie in [root, root (1 + rtol / 100)] (docs/analysis.md, "Methods")
            assert env.mach[i, j] == pytest.approx(pt.mach, rel=0.01 * 1e-4)
    assert np.all(np.diff(env.mach, axis=1) > 0)
    assert np.all(env.mach[1] < env.mach[0])
    gamma = square.config.discretization.gamma
    np.testing.assert_allclose(
        env.q_pa, 0.5 * gamma * standard_atmosphere(h)[0] * env.mach**2, rtol=rounding(8)
    )


def test_cli_envelope_margin_is_hsvcs_margin(tmp_path, capsys):
    traj = tmp_path / "t.csv"
    traj.write_text(
        "time_s,mach,altitude_m,t_ref_k\n0,8,22000,0\n10,12,25908,150\n20,20,20000,160\n"
    )
    out = tmp_path / "env"
    argv = ["envelope", "square", "--t-ref", "0", "150", "--n-altitudes", "5"]
    assert main([*argv, "--trajectory", str(traj), "--out", str(out)]) == 0
    assert main(["margin", "square", str(traj), "--out", str(tmp_path / "m.csv")]) == 0
    # the same trajectory_margin call (mach_max raised to 1.5 x the top flight Mach)
    assert (out / "margin.csv").read_text() == (tmp_path / "m.csv").read_text()
    rows = list(csv.DictReader((out / "envelope.csv").open()))
    assert len(rows) == 10 and rows[0].keys() >= {"t_ref_k", "altitude_m", "mach_flutter"}
    assert (out / "envelope.png").stat().st_size > 0
    margin = list(csv.DictReader((out / "margin.csv").open()))
    assert float(margin[-1]["margin"]) < 0  # Mach 20 at 20 km on a plate heated to 160 K


def test_cli_flutter_at_mach_json(capsys):
    assert main(["flutter", "square", "--t-ref", "0", "--mach", "40", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)["results"][0]
    assert r["kind"] == "flutter" and r["inside_atmosphere"]
    pt = flutter_point(load_model("square"), 0.0, r["altitude_m"])
    assert abs(pt.mach - 40.0) <= 2e-4 * 40.0  # both at the CLI's default rtol 1e-4


def test_cli_envelope_range_checked(capsys):
    assert main(["envelope", "square", "--altitude-range", "9000", "1000", "--out", "x"]) == 2
    assert "--altitude-range" in capsys.readouterr().err


@pytest.fixture(scope="module")
def design_15(tmp_path_factory, user_design):
    """Issue 18's design with 15 modes and classical piston theory: its first instability at
    85,000 ft is a single-mode rear-face root (mode 10, about 400 Hz) below the coalescence
    flutter of modes 2 and 1."""
    extra = '\n[discretization]\nn_modes = 15\n\n[aerodynamics]\ntheory = "classical"\n'
    return user_design(tmp_path_factory.mktemp("design"), extra)


def test_flutter_at_mach_skips_single_mode_roots_as_flutter_does(design_15):
    """At the Mach that flutter_point reports at 85,000 ft (coalescence, a single-mode root
    listed apart below it), the q search at that Mach finds 85,000 ft's q again (to the
    searches' 1e-6), not the single-mode root at lower q, which it lists apart: the same
    branch (mode and frequency) as flutter_point's list."""
    from hsvcs.analysis.envelope import FixedMachSystem
    from hsvcs.analysis.flutter import find_instability

    m = load_model(design_15)
    pt = flutter_point(m, 0.0, rtol=RTOL)
    assert pt.kind == "flutter" and pt.result.instability == "coalescence"
    assert [r.classification.label for r in pt.outside_theory] == ["single_mode"]
    r = flutter_at_mach(m, pt.mach, 0.0, rtol=RTOL)
    assert r.kind == "flutter" and r.result is not None
    assert r.result.instability == "coalescence"
    gamma = m.config.discretization.gamma
    q_85k = 0.5 * gamma * standard_atmosphere(pt.altitude_m)[0] * pt.mach**2
    assert abs(r.q_flutter_pa - q_85k) <= 1e-6 * q_85k
    assert abs(r.frequency_hz - pt.frequency_hz) <= 1e-6 * pt.frequency_hz
    assert [s.classification.label for s in r.outside_theory] == ["single_mode"]
    skipped, listed = r.outside_theory[0], pt.outside_theory[0]
    assert skipped.classification.mode == listed.classification.mode
    assert abs(skipped.frequency_hz - listed.frequency_hz) <= 0.01 * listed.frequency_hz
    assert skipped.mach < r.q_flutter_pa
    # without the skip the search stops at that root: the one listed apart
    system = FixedMachSystem(m, 0.0, pt.mach)
    first = find_instability(system, r.q_min_pa, r.q_max_pa, 97, RTOL)
    assert first.instability == "single_mode"
    assert abs(first.mach - skipped.mach) <= 1e-6 * skipped.mach
    assert r.negative_weight_mach is not None and pt.mach > r.negative_weight_mach


def test_cli_flutter_at_mach_lists_single_mode_roots_apart(design_15, capsys):
    argv = ["flutter", str(design_15), "--t-ref", "0", "--mach", "52"]
    assert main([*argv, "--json"]) == 0
    r = json.loads(capsys.readouterr().out)["results"][0]
    assert r["instability"] == "coalescence" and r["frequency_hz"] < 100.0
    (s,) = r["outside_theory"]
    assert s["class"] == "single_mode" and s["q_inf_pa"] < r["q_flutter_pa"]
    assert s["frequency_hz"] > 300.0
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "listed apart, outside piston theory's range" in out
    assert f"q_inf {s['q_inf_pa']:.6g} Pa at {s['frequency_hz']:.4g} Hz, mode {s['mode']}" in out
