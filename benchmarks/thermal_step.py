"""Cost of the chordwise thermal model (hsvcs.model.heating) per call, as the FMU's step loop
uses it.

    python benchmarks/thermal_step.py [--cells 400] [--repeats 200] [--chunk 50]

At the Mach 12, 85,000 ft condition of the thesis' Fig. 15 (q_inf = 223700.04 Pa,
a_inf = 298.995 m/s, alpha = 0.02 rad) on the default configuration: times
``PlateThermal.condition`` (edge flow and cell weights) and ``PlateThermal.step``
(one ROS2 step of h = 0.01 s, the field carried from step to step) in chunks of
``--chunk`` calls, the two interleaved chunk by chunk so that the load of the machine
hits both alike, and prints the median and fastest microseconds per call.
"""

from __future__ import annotations

import argparse
import os

# Small arrays: BLAS threads only add contention. Must be set before numpy loads.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
import time
from collections.abc import Callable

from hsvcs.model.config import SurfaceConfig
from hsvcs.model.heating import DEFAULT_CELLS, PlateThermal

MACH, Q_INF, A_INF, ALPHA = 12.0, 223700.04, 298.995, 0.02  # [-], [Pa], [m/s], [rad]
H = 0.01  # ROS2 step [s]


def per_call(fn: Callable[[], object], calls: int) -> float:
    """Seconds per call of ``fn`` over ``calls`` calls."""
    t0 = time.perf_counter()
    for _ in range(calls):
        fn()
    return (time.perf_counter() - t0) / calls


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--cells", type=int, default=DEFAULT_CELLS)
    ap.add_argument("--repeats", type=int, default=200, help="timed chunks per function")
    ap.add_argument("--chunk", type=int, default=50, help="calls per timed chunk")
    args = ap.parse_args(argv)

    th = PlateThermal.from_config(SurfaceConfig(), n_cells=args.cells)
    cond = th.condition(MACH, Q_INF, A_INF, ALPHA)
    state = {"field": th.initial_state()}

    def condition() -> object:
        return th.condition(MACH, Q_INF, A_INF, ALPHA)

    def step() -> object:
        state["field"] = th.step(state["field"], H, cond)
        return state["field"]

    cases = {"condition": condition, "step": step}
    for fn in cases.values():  # warm up caches and imports
        per_call(fn, args.chunk)
    times: dict[str, list[float]] = {k: [] for k in cases}
    for _ in range(args.repeats):
        for name, fn in cases.items():
            times[name].append(per_call(fn, args.chunk))
    for name, ts in times.items():
        ts.sort()
        print(
            f"PlateThermal.{name:9s}: median {ts[len(ts) // 2] * 1e6:7.1f} us/call, "
            f"fastest chunk {ts[0] * 1e6:7.1f} us/call"
        )
    print(
        f"({args.cells} cells, Mach {MACH:g}, q_inf = {Q_INF} Pa, a_inf = {A_INF} m/s, "
        f"alpha = {ALPHA} rad, h = {H} s; {args.repeats} chunks of {args.chunk} calls, "
        f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS')}; "
        f"field after the run: {float(state['field'].max()):.2f} K max)"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
