"""The edge flow shared by local piston theory and the heating (issue 19).

    python benchmarks/shared_edgeflow.py [--conditions 2000] [--repeats 7]

Along a moving flight condition (Mach 8 -> 12, q_inf 5e4 -> 2.2e5 Pa, a_inf 295 -> 300
m/s, alpha 0 -> 0.03 rad; every point new, as in a trajectory or an FMU step with
moving inputs) both consumers evaluate one condition: local piston theory's weights
(:func:`hsvcs.model.aero.local_weights`) and the heating's edge flow and cell weights
(:meth:`hsvcs.model.heating.PlateThermal.condition`). Shared: the two take one
:func:`hsvcs.model.edgeflow.unit_face_states`; separate: its cache is cleared between
the two calls (what each did before). Prints us per condition, best of ``--repeats``
(interleaved), and the cost of one edge-flow evaluation for comparison.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from hsvcs.model import aero, edgeflow
from hsvcs.model.config import load_config
from hsvcs.model.heating import PlateThermal


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--conditions", type=int, default=2000)
    ap.add_argument("--repeats", type=int, default=7)
    args = ap.parse_args()
    cfg = load_config("square")
    th = PlateThermal.from_config(cfg)
    tau = cfg.airfoil.thickness_ratio
    n = args.conditions
    conds = [
        tuple(float(x) for x in c)
        for c in zip(
            np.linspace(8.0, 12.0, n),
            np.linspace(5e4, 2.2e5, n),
            np.linspace(295.0, 300.0, n),
            np.linspace(0.0, 0.03, n),
            strict=True,
        )
    ]

    def run(shared: bool | None) -> float:
        aero._LOCAL_CACHE.clear()
        edgeflow._UNIT_FACES.clear()
        t0 = time.perf_counter()
        for m, q, a, al in conds:
            if shared is None:  # one edge-flow evaluation alone
                edgeflow.face_states(m, q, a, al, tau)
                continue
            aero.local_weights(m, q, a, al, tau)
            if not shared:
                edgeflow._UNIT_FACES.clear()
            th.condition(m, q, a, al)
        return (time.perf_counter() - t0) / n * 1e6

    best = {k: float("inf") for k in (True, False, None)}
    for _ in range(args.repeats):
        for k in best:
            best[k] = min(best[k], run(k))
    print(f"separate edge flows: {best[False]:7.1f} us per condition")
    print(f"shared edge flow:    {best[True]:7.1f} us per condition")
    saved = best[False] - best[True]
    print(
        f"saved {saved:.1f} us ({100 * saved / best[False]:.0f} %); "
        f"one edge-flow evaluation {best[None]:.1f} us"
    )


if __name__ == "__main__":
    main()
