"""Thesis Fig. 15 (hsvcs.analysis.fig15, examples/thesis_fig15.py): the time response through
the FMU.

Physics asserted, no copied numbers: in the thesis' scenario (Mach 12 at 85,000 ft,
pitch/plunge manoeuvre, heating 0-300 degF over 20 s) the square plate flutters at the
end of the heating, where the p-method says it crosses, and the tapered swept plate
stays bounded and deflects less. The FMU's tip displacement is cross-checked against an
independent integration of the same model with the same held inputs.
"""

from __future__ import annotations

import csv
import runpy

import numpy as np
import pytest
import scipy.linalg

from hsvcs.analysis import fig15
from hsvcs.analysis.manoeuvre import SIGNALS
from hsvcs.model.system import load_model

pytest.importorskip("fmpy")

SQUARE, TAPER = "square", "taper_075_sweep_5"


@pytest.fixture(scope="module")
def result(fig15_result) -> fig15.Fig15Result:
    return fig15_result


def test_square_plate_flutters_near_the_end_of_the_heating(result):
    """The p-method's crossing lies in the last two seconds of the ramp; the square plate's
    elastic oscillation does not grow before it and grows after it, in the last second."""
    t_end = float(result.time[-1])
    tc = result.critical_time[SQUARE]
    assert tc is not None and t_end - 2.0 < tc < t_end
    osc = result.oscillation(SQUARE)
    env = result.envelope
    assert env(osc, tc - 1.0, tc) <= env(osc, tc - 2.0, tc - 1.0)  # still decaying
    assert env(osc, t_end - 1.0, t_end) > 10.0 * env(osc, t_end - 2.0, t_end - 1.0)
    onset = result.growth_onset(SQUARE)
    assert onset is not None and abs(onset - tc) < 1.0


def test_tapered_swept_plate_stays_bounded_and_deflects_less(result):
    t_end = float(result.time[-1])
    assert result.critical_time[TAPER] is None  # stable over the ramp
    assert result.growth_onset(TAPER) is None
    env = result.envelope
    sq, tp = result.oscillation(SQUARE), result.oscillation(TAPER)
    assert env(tp, t_end - 1.0, t_end) < env(tp, 0.0, 1.0)  # below its start transient
    assert env(tp, t_end - 1.0, t_end) < 2.0 * env(tp, t_end - 2.0, t_end - 1.0)
    assert env(sq, t_end - 1.0, t_end) > 10.0 * env(tp, t_end - 1.0, t_end)
    assert result.rms(TAPER) < result.rms(SQUARE)
    assert np.abs(result.tip[TAPER]).max() < np.abs(result.tip[SQUARE]).max()


def test_fmu_against_direct_integration_with_held_inputs(result):
    """Square plate: the FMU's tip displacement at a few times against exact per-step
    discretization (scipy expm of [[A h, B h], [0, 0]] at every step's held inputs and
    delta_T; no interpolation, no FMU), within 1e-6 of the peak."""
    man, time = result.manoeuvre, result.time
    assert man.mach_start == man.mach_end and man.altitude_start == man.altitude_end
    model = load_model(SQUARE)
    n = model.n
    h = np.diff(time)
    s = man.inputs(time[:-1])
    mach, q, a = (float(s[k][0]) for k in ("mach", "q_inf", "a_inf"))
    _, B, C, _ = model.state_space(mach, q, a, 0.0)
    u = np.stack([s[k] for k in SIGNALS[:5]], axis=1)
    scale = np.abs(B).sum(axis=0)  # unit input columns: a faster expm
    x = np.zeros(2 * n)
    tip = np.zeros(time.size)
    chunk = 2000
    for c0 in range(0, h.size, chunk):
        sl = slice(c0, min(c0 + chunk, h.size))
        hk = h[sl, None, None]
        Maug = np.zeros((hk.shape[0], 2 * n + 5, 2 * n + 5))
        Maug[:, : 2 * n, : 2 * n] = model.state_matrix(mach, q, a, s["delta_T"][sl]) * hk
        Maug[:, : 2 * n, 2 * n :] = (B / scale) * hk
        E = scipy.linalg.expm(Maug)
        for j, k in enumerate(range(sl.start, sl.stop)):
            x = E[j, : 2 * n, : 2 * n] @ x + E[j, : 2 * n, 2 * n :] @ (u[k] * scale)
            tip[k + 1] = C[0] @ x
    fmu = result.tip[SQUARE]
    peak = np.abs(tip).max()
    for t in (2.5, 10.0, result.critical_time[SQUARE], 19.5, 19.9, 20.0):
        k = int(np.argmin(np.abs(time - t)))
        assert abs(fmu[k] - tip[k]) <= 1e-6 * peak, (t, fmu[k], tip[k])


def test_write_csv_and_png(result, tmp_path):
    csv_path, png = fig15.write(result, tmp_path)
    assert png.stat().st_size > 10_000
    with csv_path.open() as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == result.time.size
    assert {"time_s", "t_ref_k", "t_ref_degf", f"tip_{SQUARE}_m", f"tip_{TAPER}_m"} <= set(rows[0])
    last = rows[-1]
    assert float(last["time_s"]) == pytest.approx(20.0)
    assert float(last["t_ref_degf"]) == pytest.approx(300.0)
    # written with 10 significant digits: half a unit of the 10th, 5e-10 relative at most
    assert float(last[f"tip_{SQUARE}_m"]) == pytest.approx(
        result.tip[SQUARE][-1], rel=5e-10 + 1e-15
    )
    text = "\n".join(fig15.describe(result))
    assert "300 degF" in text and "Mach 12" in text and "1.35 (2 eta - 1)^2" in text


def test_example_cli(fmu_path, tmp_path, capsys, root):
    """examples/thesis_fig15.py (run in-process, coarse step to keep it quick)."""
    main = runpy.run_path(str(root / "examples" / "thesis_fig15.py"))["main"]
    assert main(["--out", str(tmp_path / "fig15"), "--fmu", str(fmu_path), "--step", "0.01"]) == 0
    assert (tmp_path / "fig15" / "fig15_tip_displacement.png").is_file()
    out = capsys.readouterr().out
    assert "fig15_tip_displacement.csv" in out and "p-method crossing" in out
