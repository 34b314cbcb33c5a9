"""CPU cost of what a recording host asks of the SSP ascent's FMUs each step (issue 21):
a stability_margin read of the pythonfmu surface at a new condition, on the compiled
path (the C runtime's hsvrt_margin) and on the Python path (numpy eigvals), and one
VehicleTrajectory step's trajectory evaluation (Manoeuvre.scalar_inputs against the
vector path Manoeuvre.inputs at one time).

    python benchmarks/margin_read.py [--reads 300] [--calls 5000]

In-process SlaveCore (no FMI calls), OPENBLAS_NUM_THREADS=1; CPU time per call, the
fastest of 3 rounds. Builds the compiled runtime into a temporary folder.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")


def margin_us(runtime: Path | None, heating: str, reads: int) -> float:
    """CPU us per stability_margin read, q_inf changed before each (a new condition)."""
    from hsvcs.fmu.slave import MessageLog, SlaveCore

    c = SlaveCore(MessageLog(), n_exposed=15, runtime=runtime)
    c.set_param("heating", heating)
    c.initialize()
    c.step(0.0, 1e-3)
    q0, best = c.inp[c.input_index["q_inf"]], float("inf")
    for r in range(3):
        t0 = time.process_time()
        for k in range(reads):
            c.set_input("q_inf", q0 * (1.0 + 1e-6 * (r * reads + k + 1)))
            c.stability_margin()
        best = min(best, (time.process_time() - t0) / reads)
    return 1e6 * best


def trajectory_us(calls: int) -> tuple[float, float]:
    """CPU us per call of Manoeuvre.scalar_inputs and of Manoeuvre.inputs at one time."""
    from hsvcs.analysis.manoeuvre import ascent

    m = ascent()
    out = []
    for f in (m.scalar_inputs, m.inputs):
        f(0.0)
        best = float("inf")
        for _ in range(3):
            t0 = time.process_time()
            for k in range(calls):
                f(k * 1e-3)
            best = min(best, (time.process_time() - t0) / calls)
        out.append(1e6 * best)
    return out[0], out[1]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--reads", type=int, default=300, help="margin reads per round")
    ap.add_argument("--calls", type=int, default=5000, help="trajectory calls per round")
    args = ap.parse_args(argv)
    from hsvcs.build import data_dir
    from hsvcs.fmu import compiled
    from hsvcs.native.build import build_runtime

    with tempfile.TemporaryDirectory() as tmp:
        rt = build_runtime(Path(tmp) / compiled.LIBRARY, data_dir(), 15)
        print(
            f"stability_margin at a new condition, CPU us per read (load {os.getloadavg()[0]:.1f})"
        )
        for heating in ("prescribed", "aerodynamic"):
            c, p = margin_us(rt, heating, args.reads), margin_us(None, heating, args.reads)
            print(f"  {heating:12s} compiled (C) {c:7.1f}   Python (numpy) {p:7.1f}")
    s, v = trajectory_us(args.calls)
    print(f"trajectory at one time, CPU us per call: scalar_inputs {s:.1f}, inputs {v:.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
