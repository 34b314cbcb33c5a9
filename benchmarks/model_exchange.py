"""Model Exchange of the native FMU in fmpy: CVode's tolerance against co-simulation.

    python benchmarks/model_exchange.py [--config square]

Builds the native FMU (one configuration) in a temporary directory and prints the
guidance of :mod:`hsvcs.analysis.model_exchange` at the FMU's start condition (Mach 12,
85,000 ft, T_ref 0). Then runs the moving-input scenario of tests/test_model_exchange.py
(the Fig. 15 pitch/plunge manoeuvre at 2 Hz / 1 Hz, sampled every 50 ms and held, 1 s,
the heating ramp over the same second): co-simulation (the exact held-input step, 1 ms)
against Model Exchange with fmpy's CVode at relative tolerances 1e-4 ... 1e-12 (fmpy's
default: 1e-5), and prints the difference of tip_displacement in units of its peak and
the wall time. With CVode's max step forced to 1e-4 ... 0.2 s (fmpy's is stop / 50) and a
10 ms communication interval, to show what limits accuracy. The results chose
``CVODE_RELATIVE_TOLERANCE`` and ``CVODE_OUTPUT_INTERVAL_MAX`` there.
"""

from __future__ import annotations

import argparse
import dataclasses
import tempfile
import time
from pathlib import Path

import fmpy.sundials
import numpy as np
from fmpy import simulate_fmu

from hsvcs.analysis import model_exchange as mex
from hsvcs.analysis.manoeuvre import thesis_fig15
from hsvcs.fmu import variables as V
from hsvcs.model.system import load_model
from hsvcs.native.build import build_native

ROOT = Path(__file__).resolve().parents[1]
H, STOP, HOLD = 1e-3, 1.0, 0.05  # s


def scenario() -> tuple[np.ndarray, np.ndarray]:
    """(CS table, ME table) of the held moving inputs (as tests/test_model_exchange.py)."""
    man = dataclasses.replace(
        thesis_fig15(), alpha_frequency=2.0, plunge_frequency=1.0, duration=STOP
    )
    return mex.held_manoeuvre(man, STOP, HOLD, H)


def me(fmu: Path, sig: np.ndarray, rtol: float, interval: float = H) -> np.ndarray:
    return simulate_fmu(
        str(fmu),
        fmi_type="ModelExchange",
        solver="CVode",
        relative_tolerance=rtol,
        stop_time=STOP,
        output_interval=interval,
        input=sig,
        output=["tip_displacement"],
        record_events=False,
    )


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--config", default="square")
    args = ap.parse_args()
    model = load_model(args.config)
    g = mex.guidance(model, V.MACH_START, V.Q_START, V.A_85KFT, 0.0)
    print("\n".join(g.lines()))
    with tempfile.TemporaryDirectory() as tmp:
        fmu = build_native(Path(tmp), [args.config], ROOT / "models", model.n)
        cs_sig, me_sig = scenario()
        cs = simulate_fmu(
            str(fmu),
            fmi_type="CoSimulation",
            stop_time=STOP,
            output_interval=H,
            input=cs_sig,
            output=["tip_displacement"],
        )["tip_displacement"]
        peak = np.abs(cs).max()
        for rtol in (1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11, 1e-12):
            t0 = time.perf_counter()
            y = me(fmu, me_sig, rtol)["tip_displacement"]
            dt = time.perf_counter() - t0
            print(
                f"rtol {rtol:6.0e}: ME - CS {np.abs(y - cs).max() / peak:.2e} of peak, {dt:.2f} s"
            )
        orig = fmpy.sundials.CVodeSolver
        for max_step in (1e-4, 1e-3, 0.02, 0.2):

            class Capped(orig):  # type: ignore[misc, valid-type]
                def __init__(self, *a, _m=max_step, **k):
                    k["maxStep"] = _m
                    super().__init__(*a, **k)

            fmpy.sundials.CVodeSolver = Capped
            try:
                y = me(fmu, me_sig, mex.CVODE_RELATIVE_TOLERANCE)["tip_displacement"]
            finally:
                fmpy.sundials.CVodeSolver = orig
            print(f"max step {max_step:g} s: ME - CS {np.abs(y - cs).max() / peak:.2e} of peak")
        for interval in (1e-3, 1e-2):
            try:
                me(fmu, me_sig, mex.CVODE_RELATIVE_TOLERANCE, interval)
                print(f"communication interval {interval:g} s: ran")
            except RuntimeError as e:
                print(f"communication interval {interval:g} s: {str(e)[-60:]}")


if __name__ == "__main__":
    main()
