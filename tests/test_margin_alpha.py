"""Per-row mean incidence in the trajectory margin (issue 19: the trajectory's ``alpha_rad``).

References are the scalar path (``model.at_incidence(alpha)``, i.e. ``--alpha``) over the
whole trajectory: a row at incidence alpha must get exactly what that run gives it.
"""

from __future__ import annotations

import csv

import numpy as np
import pytest

from hsvcs.analysis.boundary import trajectory_margin
from hsvcs.analysis.trajectory import margin_csv
from hsvcs.cli import main
from hsvcs.model.limits import InputError
from hsvcs.model.system import load_model

#: an ascent: Mach 6 -> 10 at 22-26 km, heating 0 -> 60 K
T = np.linspace(0.0, 20.0, 6)
MACH = np.linspace(6.0, 10.0, 6)
ALT = np.linspace(22000.0, 26000.0, 6)
TREF = np.linspace(0.0, 60.0, 6)
ALPHAS = np.array([0.0, 0.02, 0.02, 0.04, 0.0, 0.04])  # rad


@pytest.fixture(scope="module")
def local():
    return load_model("square", theory="local", n_modes=6)


def _fields(r, rows=slice(None)):
    return (
        [r.kind[i] for i in np.arange(r.time_s.size)[rows]],
        r.mach_flutter[rows],
        r.frequency_hz[rows],
        r.margin[rows],
    )


def _equal(a, b) -> bool:
    same = (np.array_equal(x, y, equal_nan=True) for x, y in zip(a[1:], b[1:], strict=True))
    return a[0] == b[0] and all(same)


def test_constant_alpha_column_equals_the_scalar_path(local):
    a = 0.02
    ref = trajectory_margin(local.at_incidence(a), T, MACH, ALT, TREF)
    got = trajectory_margin(local, T, MACH, ALT, TREF, alpha_rad=np.full(T.size, a))
    assert _equal(_fields(got), _fields(ref))
    assert got.mach_max == ref.mach_max


def test_per_row_alpha_equals_separate_runs(local):
    got = trajectory_margin(local, T, MACH, ALT, TREF, alpha_rad=ALPHAS)
    for a in np.unique(ALPHAS):
        rows = np.flatnonzero(ALPHAS == a)
        ref = trajectory_margin(local.at_incidence(float(a)), T, MACH, ALT, TREF)
        assert _equal(_fields(got, rows), _fields(ref, rows)), a
    # the incidence matters in local theory (the reference above is not trivially equal)
    zero = trajectory_margin(local, T, MACH, ALT, TREF)
    assert not np.array_equal(got.mach_flutter, zero.mach_flutter, equal_nan=True)


def test_classical_theory_ignores_the_column():
    m = load_model("square", n_modes=6)
    ref = trajectory_margin(m, T, MACH, ALT, TREF)
    got = trajectory_margin(m, T, MACH, ALT, TREF, alpha_rad=ALPHAS)
    assert _equal(_fields(got), _fields(ref))


def _csv(path, alphas):
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["time_s", "mach", "altitude_m", "t_ref_k", "alpha_rad"])
        w.writerows(zip(T, MACH, ALT, TREF, alphas, strict=True))
    return path


def test_margin_csv_reads_alpha_rad(local, tmp_path):
    got = margin_csv(local, _csv(tmp_path / "t.csv", ALPHAS), tmp_path / "m.csv")
    ref = trajectory_margin(local, T, MACH, ALT, TREF, alpha_rad=ALPHAS)
    assert _equal(_fields(got), _fields(ref))
    bad = ALPHAS.copy()
    bad[2] = 2.0
    with pytest.raises(InputError, match=r"column 'alpha_rad', line 4: .*2"):
        margin_csv(local, _csv(tmp_path / "bad.csv", bad), tmp_path / "m2.csv")


def test_cli_margin_with_alpha_rad(tmp_path, capsys):
    traj = _csv(tmp_path / "t.csv", ALPHAS)
    args = ["margin", "square", str(traj), "--aero", "local", "--n-modes", "6"]
    assert main([*args, "--out", str(tmp_path / "m.csv")]) == 0
    assert "wrote" in capsys.readouterr().out


def test_computed_heating_history_takes_each_rows_alpha(local):
    """``margin --heating aerodynamic``: a constant alpha_rad column gives the flutter Mach of
    the model at that incidence (the same heating), and the incidence matters."""
    from hsvcs.analysis.heating_history import heating_history
    from hsvcs.model.coupling import ThermalCoupling

    t, m, h = T[:3], MACH[:3], ALT[:3]
    a = np.full(3, 0.03)
    got = heating_history(ThermalCoupling.of(local, n_cells=40), t, m, h, a)
    ref = heating_history(ThermalCoupling.of(local.at_incidence(0.03), n_cells=40), t, m, h, a)
    assert np.array_equal(got.flutter_mach, ref.flutter_mach)
    zero = heating_history(ThermalCoupling.of(local, n_cells=40), t, m, h, np.zeros(3))
    assert not np.array_equal(got.flutter_mach, zero.flutter_mach)
