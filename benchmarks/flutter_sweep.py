"""Benchmark: flutter Mach data of thesis Figs. 12 + 13 (4 geometries x 31 temperatures).

Run: .venv/bin/python benchmarks/flutter_sweep.py
Target (issue 3): under 5 s wall on the 2-core machine. Prints the time with and
without building the models, the scaling with the number of temperatures, and
the same sweep as a plain loop of scalar p-method searches for comparison.
"""

from __future__ import annotations

import os
import time

import numpy as np

from hsvcs.analysis.boundary import PlateFlutterSystem, flutter_boundary
from hsvcs.analysis.flutter import find_instability
from hsvcs.analysis.studies import THESIS_T_MAX_K, thesis_config
from hsvcs.model.system import load_model

GEOMETRIES = ("square", "taper_085", "taper_075", "taper_075_sweep_5")


def best(fn, repeat: int = 3) -> float:
    t = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        t = min(t, time.perf_counter() - t0)
    return t


def main() -> None:
    load_model(thesis_config("square"))  # warm up imports
    temps = np.linspace(0.0, THESIS_T_MAX_K, 31)
    t_all = best(
        lambda: [flutter_boundary(load_model(thesis_config(g)), temps) for g in GEOMETRIES]
    )
    models = [load_model(thesis_config(g)) for g in GEOMETRIES]
    t_solve = best(
        lambda: [flutter_boundary(m, temps, workers=os.cpu_count() or 1) for m in models]
    )
    t_serial = best(lambda: [flutter_boundary(m, temps) for m in models])
    t_loop = best(
        lambda: [
            find_instability(PlateFlutterSystem(m, t), 2.0, 100.0, 64)
            for m in models
            for t in temps
        ],
        repeat=1,
    )
    print(f"Figs. 12 + 13 data, 4 geometries x 31 temperatures (n_modes = {models[0].n}):")
    print(f"  build + solve          {t_all:6.3f} s   (target < 5 s)")
    per_point = 1e3 * t_solve / 124
    print(f"  solve, all CPUs        {t_solve:6.3f} s   ({per_point:.2f} ms per flutter point)")
    print(f"  solve, 1 thread        {t_serial:6.3f} s")
    print(f"  scalar loop (generic)  {t_loop:6.3f} s")
    print("scaling (solve only, 4 geometries):")
    for n in (11, 31, 61, 121):
        T = np.linspace(0.0, THESIS_T_MAX_K, n)
        t = best(lambda T=T: [flutter_boundary(m, T) for m in models])
        print(f"  {n:4d} temperatures  {t:6.3f} s   {1e3 * t / (4 * n):6.2f} ms/point")


if __name__ == "__main__":
    main()
