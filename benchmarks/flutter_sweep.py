"""Benchmark: flutter Mach data of thesis Figs. 12 + 13 (4 geometries x 31 temperatures).

Run: OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/flutter_sweep.py
(on a quiet machine: check ``uptime``; the times are the best of the repeats, the two
methods interleaved so that both see the same load).

Issue 18 (part 6): ``flutter_boundary(method="fast")`` (the default: Newton on the critical
eigenvalue, continued in T_ref) against ``method="grid"`` (brentq, the method before it) in
the same run, on 1 thread and on all CPUs, as a ratio; and where the eigenvalue problems go
(the grid march, the same in both, against the refinement). Also the time with building
the models (issue 3: under 5 s) and the scaling with the number of temperatures.
"""

from __future__ import annotations

import os
import time
import warnings

import numpy as np

from hsvcs.analysis.boundary import flutter_boundary
from hsvcs.analysis.studies import THESIS_T_MAX_K, thesis_config
from hsvcs.model.system import load_model

GEOMETRIES = ("square", "taper_085", "taper_075", "taper_075_sweep_5")
REPEAT = 7


def timed(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def best_pair(fa, fb, repeat: int = REPEAT) -> tuple[float, float]:
    """Best of ``repeat`` of each, interleaved (a, b, a, b, ...)."""
    ta = tb = float("inf")
    for _ in range(repeat):
        ta = min(ta, timed(fa))
        tb = min(tb, timed(fb))
    return ta, tb


def main() -> None:
    warnings.simplefilter("ignore")  # piston theory's range at the thesis' flutter Machs
    load_model(thesis_config("square"))  # warm up imports
    temps = np.linspace(0.0, THESIS_T_MAX_K, 31)
    cpus = os.cpu_count() or 1
    print(f"load average {os.getloadavg()[0]:.2f} on {cpus} CPUs (best of {REPEAT})")
    t_all = min(
        timed(lambda: [flutter_boundary(load_model(thesis_config(g)), temps) for g in GEOMETRIES])
        for _ in range(3)
    )
    models = [load_model(thesis_config(g)) for g in GEOMETRIES]

    def sweep(method: str, workers: int = 1):
        return lambda: [flutter_boundary(m, temps, workers=workers, method=method) for m in models]

    print(f"Figs. 12 + 13 data, 4 geometries x 31 temperatures (n_modes = {models[0].n}):")
    print(f"  build + solve (fast)      {t_all:6.3f} s   (issue 3 target < 5 s)")
    for workers, label in ((1, "1 thread "), (cpus, f"{cpus} CPUs  ")):
        tf, tg = best_pair(sweep("fast", workers), sweep("grid", workers))
        print(
            f"  solve, {label}  fast {tf:6.3f} s ({1e3 * tf / 124:.2f} ms/point), "
            f"grid {tg:6.3f} s, fast / grid = {tf / tg:.2f}   (issue 18 target < 0.25 s)"
        )
    for method in ("fast", "grid"):
        fbs = [flutter_boundary(m, temps, method=method) for m in models]
        n_eig = np.array([p.result.n_eig for fb in fbs for p in fb.points])
        march = np.array(
            [np.count_nonzero(~np.isnan(p.result.grid_growth)) for fb in fbs for p in fb.points]
        )
        print(
            f"  eigenvalue problems a point, {method}: {n_eig.mean():.1f} "
            f"({march.mean():.1f} of them the grid march)"
        )
    print("scaling (solve only, fast, 1 thread, 4 geometries):")
    for n in (11, 31, 61, 121):
        T = np.linspace(0.0, THESIS_T_MAX_K, n)
        t = min(timed(lambda T=T: [flutter_boundary(m, T) for m in models]) for _ in range(3))
        print(f"  {n:4d} temperatures  {t:6.3f} s   {1e3 * t / (4 * n):6.2f} ms/point")


if __name__ == "__main__":
    main()
