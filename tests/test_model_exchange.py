"""Model Exchange guidance for the native FMU (issue 22 part 3, hsvcs.analysis.model_exchange).

References: the closed form of a damped oscillator (at zero flow every pole is
``-zeta omega_k +- i omega_k sqrt(1 - zeta^2)``, so forward Euler is stable for
``h < 2 zeta / omega_k``), and the native FMU's co-simulation, whose step is the exact
held-input solution (tests/test_native_fmu.py checks it against scipy.linalg.expm).
The FMU is built once for this module with the square plate and a damped copy of it.
"""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from fmpy import simulate_fmu

from hsvcs.analysis import model_exchange as mex
from hsvcs.analysis.manoeuvre import thesis_fig15
from hsvcs.cli import main
from hsvcs.fmu import variables as V
from hsvcs.model.system import load_model
from tolerance import eigenvalue, rounding

ROOT = Path(__file__).resolve().parents[1]
SQUARE = ROOT / "fmu_src" / "hsvcs" / "data" / "square.toml"
#: structural damping of the Euler check (NASTRAN g = 0.04, a typical built-up structure):
#: without it the fastest pole's damping ratio is 6e-5 and the bound (3e-8 s) is too small
#: to run; with it the bound, 2 zeta / omega_max ~ 9e-6 s, is set by the fastest mode
ZETA = 0.02
H, STOP, HOLD = 1e-3, 1.0, 0.05  # s: communication step, scenario length, input hold


@pytest.fixture(scope="module")
def fmus(tmp_path_factory) -> dict[str, Any]:
    from hsvcs.native.build import ToolchainError, build_native

    d = tmp_path_factory.mktemp("me")
    damped = d / "damped.toml"
    text, n = re.subn(r"^zeta = 0\.0\b", f"zeta = {ZETA!r}", SQUARE.read_text(), flags=re.M)
    assert n == 1
    damped.write_text(text.replace('name = "square"', 'name = "damped"'))
    try:
        fmu = build_native(d, ["square", damped], ROOT / "fmu_src" / "hsvcs" / "data", 15)
    except ToolchainError as e:
        pytest.fail(str(e))
    return {"fmu": str(fmu), "damped": load_model(damped)}


def test_euler_bound_closed_form():
    """|1 + h lambda| < 1: lambda = -1 +- 1j gives h < 2 * 1 / 2 = 1, -0.5 gives h < 4;
    a pole with Re >= 0: no step."""
    h, i = mex.euler_step_bound(np.array([-1 + 1j, -1 - 1j, -0.5]))
    assert h == pytest.approx(1.0, rel=rounding(4)) and i in (0, 1)
    assert mex.euler_step_bound(np.array([-1.0, 2j, -2j])) == (None, 1)


def test_euler_bound_of_the_damped_plate_at_zero_flow(fmus):
    """q_inf = 0: the bound is 2 zeta / omega_max of the cold modes (closed form)."""
    m = fmus["damped"]
    g = mex.guidance(m, V.MACH_START, 0.0, V.A_85KFT, 0.0)
    ref = 2 * ZETA / m.omega.max()
    A = m.state_matrix(V.MACH_START, 0.0, V.A_85KFT, 0.0)
    assert g.euler_step == pytest.approx(ref, rel=4 * eigenvalue(A) / abs(g.fastest))
    assert g.stiffness_ratio == pytest.approx(m.omega.max() / m.omega.min(), rel=1e-9)


def test_cvode_at_the_recommended_tolerance_matches_co_simulation(fmus):
    """Held moving inputs (pitch/plunge at 2 Hz / 1 Hz, Mach 12, heating 0 -> 167 K in 1 s;
    the inputs change every 50 ms): ME with CVode at CVODE_RELATIVE_TOLERANCE is within 1e-6 of peak
    of CS. At an input step an output with feedthrough (lift, pivot_moment) jumps: ME
    records the right limit, CS the left, so those two are compared between the steps."""
    man = dataclasses.replace(
        thesis_fig15(), alpha_frequency=2.0, plunge_frequency=1.0, duration=STOP
    )  # the heating ramp 0 -> 167 K within the second (benchmarks/model_exchange.py)
    cs_sig, me_sig = mex.held_manoeuvre(man, STOP, HOLD, H)
    outs = ["tip_displacement", "lift", "pivot_moment"]
    common = {"stop_time": STOP, "output_interval": H, "output": outs}
    cs = simulate_fmu(fmus["fmu"], fmi_type="CoSimulation", input=cs_sig, **common)
    me = simulate_fmu(
        fmus["fmu"],
        fmi_type="ModelExchange",
        solver="CVode",
        relative_tolerance=mex.CVODE_RELATIVE_TOLERANCE,
        input=me_sig,
        record_events=False,
        **common,
    )
    assert np.array_equal(me["time"], cs["time"])
    k = np.rint(cs["time"] / H).astype(int)
    between = k % int(round(HOLD / H)) != 0
    for o in outs:
        rows = slice(None) if o == "tip_displacement" else between
        err = np.abs(me[o] - cs[o])[rows].max() / np.abs(cs[o]).max()
        assert err < mex.CVODE_TARGET, (o, err)


def test_euler_at_the_bound_stays_bounded_and_diverges_beyond(fmus):
    """The damped plate at the FMU's start condition (Mach 12, 85,000 ft), a step in alpha
    and alpha_ddot: forward Euler at the computed bound stays within the CVode solution's
    peak (the fastest pole is then neutral, the others damped); at 1.5 times the bound the
    fastest pole grows by |1 + h lambda| ~ 1 + 6e-4 per step, past 1e3 times the peak in
    0.5 s (from a start at the rounding level of that mode)."""
    g = mex.guidance(fmus["damped"], V.MACH_START, V.Q_START, V.A_85KFT, 0.0)
    assert g.euler_step is not None and g.euler_pole == g.fastest
    start = {"config": "damped", "alpha": 0.02, "alpha_ddot": 10.0}
    stop = 0.5
    ref = simulate_fmu(
        fmus["fmu"],
        fmi_type="ModelExchange",
        solver="CVode",
        relative_tolerance=mex.CVODE_RELATIVE_TOLERANCE,
        stop_time=stop,
        output_interval=H,
        start_values=start,
        output=["tip_displacement"],
    )
    peak = np.abs(ref["tip_displacement"]).max()
    runs = {}
    for f in (1.0, 1.5):
        h = f * g.euler_step  # fmpy's Euler takes one step per output interval
        r = simulate_fmu(
            fmus["fmu"],
            fmi_type="ModelExchange",
            solver="Euler",
            step_size=h,
            output_interval=h,
            stop_time=stop,
            start_values=start,
            output=["tip_displacement"],
        )
        with np.errstate(invalid="ignore"):
            runs[f] = np.nan_to_num(np.abs(r["tip_displacement"]), nan=np.inf).max() / peak
    assert runs[1.0] < 1.05, runs
    assert runs[1.5] > 1e3, runs


def test_cli_me_guidance(capsys):
    assert main(["statespace", "square", "--mach", "12", "--me-guidance"]) == 0
    out = capsys.readouterr().out
    g = mex.guidance(load_model("square"), 12.0, V.Q_START, V.A_85KFT, 0.0)
    assert g.lines()[1] in out and "nearly imaginary" in out
    assert f"relative tolerance {mex.CVODE_RELATIVE_TOLERANCE:g}" in out
    assert main(["statespace", "square", "--mach", "12"]) == 2
