"""Overhead of the pythonfmu FMI 2.0 shim (hsvcs/fmu/fmi2_shim.c) per FMI call.

    OPENBLAS_NUM_THREADS=1 python benchmarks/shim_overhead.py [--steps 3000] [--rounds 3]

Builds the probe slave of tests/test_pythonfmu_shim.py (y' = p u) with pythonfmu, once
as pythonfmu leaves it and once wrapped by :func:`hsvcs.fmu.shim.wrap_fmu`, then runs the
test module's ``BENCH`` driver on each in a fresh interpreter: setReal / doStep / getReal
``--steps`` times, fastest of five repetitions. The two FMUs alternate over ``--rounds``
rounds and the fastest round of each counts, so other load on the machine hits both
alike. Prints the microseconds per iteration and the shim's overhead per FMI call (three
calls per iteration). The test suite asserts only that both FMUs give the same outputs
(``test_bench_loop_wrapped_equals_unwrapped``), never a timing.
"""

from __future__ import annotations

import argparse
import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from test_pythonfmu_shim import BENCH, build_probe_fmus, run


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=3000, help="iterations per repetition")
    ap.add_argument("--rounds", type=int, default=3, help="alternating rounds per FMU")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        raw, wrapped = build_probe_fmus(Path(tmp))
        best = {"unwrapped": float("inf"), "wrapped": float("inf")}
        for _ in range(args.rounds):
            for name, fmu in (("unwrapped", raw), ("wrapped", wrapped)):
                out, _ = run(BENCH, fmu, args.steps)
                best[name] = min(best[name], out["us_per_iter"])
    d = best["wrapped"] - best["unwrapped"]
    print(
        f"setReal+doStep+getReal per iteration ({args.steps} steps, fastest of "
        f"{5 * args.rounds}): unwrapped {best['unwrapped']:.2f} us, wrapped "
        f"{best['wrapped']:.2f} us, shim overhead {d:+.2f} us ({d / 3:+.3f} us per FMI call)"
    )


if __name__ == "__main__":
    main()
