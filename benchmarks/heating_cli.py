"""CPU time of ``hsvcs heating`` and ``hsvcs study heating`` on the compiled and on the
Python thermal step (issue 21; hsvcs.cli.runtime).

    python benchmarks/heating_cli.py [--repeats 3] [--study-repeats 1] [--no-study]

First the field integration alone, in this process: the chordwise field (400 cells, ROS2)
along examples/trajectory_ascent.csv (square, 80 steps) and along the heating study's four
cases (Fig. 15 and the SSP ascent, square and taper_075_sweep_5, 200 steps each), with
:func:`hsvcs.analysis.heating_history.python_advance` and with the compiled
:class:`hsvcs.fmu.compiled.CompiledThermal`, alternately, the fastest of ``--repeats``.
Then the commands themselves as subprocesses (their CPU time, user + system, from
``getrusage``), ``--runtime auto`` against ``--runtime python``, quiet
(``--no-progress``, output into a temporary folder). The compiled runtime is built into
the user cache first if missing (hsvcs.cli.runtime; its build time is printed, not
counted). OPENBLAS_NUM_THREADS=1.
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
ROOT = Path(__file__).resolve().parents[1]
TRAJECTORY = ROOT / "examples" / "trajectory_ascent.csv"


def _cpu(fn) -> float:
    c0 = time.process_time()
    fn()
    return time.process_time() - c0


def integration(repeats: int) -> None:
    """The field integration alone, Python against compiled."""
    from hsvcs.analysis.heating_history import python_advance, trajectory_steps
    from hsvcs.analysis.studies import HEATING_PLATES, heating_scenarios
    from hsvcs.analysis.trajectory import read_columns
    from hsvcs.cli.heating import OPTIONAL, REQUIRED
    from hsvcs.cli.runtime import integrator
    from hsvcs.model.coupling import ThermalCoupling
    from hsvcs.model.system import load_model

    of = integrator("auto")
    if of is None:
        print("no compiled runtime: nothing to compare")
        return
    tr = read_columns(TRAJECTORY, REQUIRED, OPTIONAL)
    cases = [("trajectory_ascent.csv square", "square", tr)]
    cases += [
        (f"study {s.name} {p}", p, s.rows()) for s in heating_scenarios() for p in HEATING_PLATES
    ]
    print(f"field integration (CPU ms, fastest of {repeats}):")
    print(f"  {'case':36s} {'steps':>5s} {'Python':>8s} {'compiled':>9s}")
    totals = [0.0, 0.0]
    for name, plate, rows in cases:
        c = ThermalCoupling.of(load_model(plate))
        alpha = rows.get("alpha_rad")
        alpha = rows["time_s"] * 0.0 if alpha is None else alpha
        steps = list(trajectory_steps(c, rows["time_s"], rows["mach"], rows["altitude_m"], alpha))
        paths = (python_advance(c), of(c))

        def run(adv, steps=steps, c=c):
            f = c.initial_state()
            for s in steps:
                f = adv(f, s)

        best = [min(_cpu(lambda a=a: run(a)) for _ in range(repeats)) for a in paths]
        if name.startswith("study"):
            totals = [t + b for t, b in zip(totals, best, strict=True)]
        n = sum(len(s) for s in steps)
        print(f"  {name:36s} {n:5d} {1e3 * best[0]:8.1f} {1e3 * best[1]:9.1f}")
    print(f"  {'study, 4 cases':36s} {'':5s} {1e3 * totals[0]:8.1f} {1e3 * totals[1]:9.1f}")


def command(args: list[str]) -> float:
    """CPU seconds (user + system) of ``hsvcs ARGS`` in a subprocess."""
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run(
        [sys.executable, "-m", "hsvcs.cli", *args],
        check=True,
        capture_output=True,
        cwd=ROOT,
    )
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--repeats", type=int, default=3, help="runs per measurement")
    ap.add_argument("--study-repeats", type=int, default=1, help="runs of the study")
    ap.add_argument("--no-study", action="store_true", help="skip hsvcs study heating")
    args = ap.parse_args(argv)
    from hsvcs.cli.runtime import runtime_library

    t0 = time.perf_counter()
    lib, why = runtime_library()
    print(f"compiled runtime: {lib.path if lib else why} ({time.perf_counter() - t0:.1f} s)")
    print(f"{os.cpu_count()} CPUs, load {os.getloadavg()[0]:.2f}")
    integration(args.repeats)
    with tempfile.TemporaryDirectory(prefix="hsvcs_heating_bench_") as tmp:
        runs = [
            (
                "hsvcs heating square trajectory_ascent.csv",
                ["heating", "square", str(TRAJECTORY), "--out", f"{tmp}/h.csv"],
                args.repeats,
            )
        ]
        if not args.no_study:
            runs.append(
                (
                    "hsvcs study heating",
                    ["study", "heating", "--out", f"{tmp}/study", "--no-progress"],
                    args.study_repeats,
                )
            )
        print("commands (CPU s, fastest):")
        for name, cmd, k in runs:
            best = {}
            for _ in range(k):  # alternately, so the machine's load hits both alike
                for rt in ("auto", "python"):
                    t = command([*cmd, "--runtime", rt])
                    best[rt] = min(best.get(rt, t), t)
            print(f"  {name:44s} compiled {best['auto']:6.2f}  Python {best['python']:6.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
