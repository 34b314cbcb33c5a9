"""``hsvcs study thesis --aero local`` (issue 19): Figs. 12 and 13 add local piston theory's
curves beside the thesis' classical ones, whose numbers stay as they are.

References: the study without ``--aero`` (the thesis' columns must be bit-identical) and
the flutter boundary of each geometry with ``theory = "local"`` computed directly.
"""

from __future__ import annotations

import csv

import numpy as np
import pytest

from hsvcs.analysis import studies
from hsvcs.analysis.boundary import flutter_boundary
from hsvcs.cli import main
from hsvcs.model.atmosphere import THESIS_ALTITUDE_M
from hsvcs.model.system import load_model

N_TEMPS = 4
ALPHA = 0.01  # rad


def _read(path):
    with path.open() as fh:
        rows = list(csv.reader(fh))
    return {k: [r[i] for r in rows[1:]] for i, k in enumerate(rows[0])}


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    steps = [studies.fig12, studies.fig13]
    out = {}
    for aero in (None, "local"):
        d = tmp_path_factory.mktemp(f"study_{aero}")
        ctx = studies.run_thesis_study(
            d, n_temps=N_TEMPS, progress=False, steps=steps, aero=aero, alpha=ALPHA
        )
        out[aero] = (d, ctx)
    return out


@pytest.mark.parametrize(
    ("fig", "names"),
    [
        ("fig12", ("square", "taper_085", "taper_075")),
        ("fig13", ("square", "taper_085", "taper_075_sweep_5")),
    ],
)
def test_local_curves_beside_the_unchanged_thesis_ones(runs, fig, names):
    plain = _read(runs[None][0] / f"{fig}_flutter_mach.csv")
    both = _read(runs["local"][0] / f"{fig}_flutter_mach.csv")
    for k, v in plain.items():  # the thesis' columns, digit for digit
        assert both[k] == v, k
    t = np.linspace(0.0, studies.THESIS_T_MAX_K, N_TEMPS)
    for n in names:
        m = load_model(studies.thesis_config(n, theory="local")).at_incidence(ALPHA)
        ref = flutter_boundary(m, t, THESIS_ALTITUDE_M)
        got = np.array([float(x) for x in both[f"mach_{n}_local"]])
        assert np.array_equal(got, np.array([float(f"{x:.8g}") for x in ref.mach]), n)
        assert f"mach_{n}_local" not in plain
    assert "Relative difference local / classical - 1" in "\n".join(
        runs["local"][1].artifacts[0 if fig == "fig12" else 1].description
    )


def test_cli_study_aero_options(tmp_path, capsys):
    assert main(["study", "heating", "--aero", "local", "--out", str(tmp_path)]) == 2
    assert "--aero is an option of 'hsvcs study thesis' only" in capsys.readouterr().err
    assert main(["study", "thesis", "--alpha", "0.01", "--out", str(tmp_path)]) == 2
    assert "needs --aero local" in capsys.readouterr().err
