"""Benchmark: flutter Mach data of thesis Figs. 12 + 13 (4 geometries x 31 temperatures).

Run: OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/flutter_sweep.py [--no-studies]
(on a quiet machine: check ``uptime``; the times are the best of the repeats, the two
methods interleaved so that both see the same load; CPU times, ``time.process_time``, beside
the wall times, are less sensitive to other processes).

Issue 18 (part 6): ``flutter_boundary(method="fast")`` (the default: the adaptive march on
the eigenvalues' exact Mach derivatives, then Newton on the critical eigenvalue, continued
in T_ref) against ``method="grid"`` (the 64-point grid march and brentq, the method before
it) in the same run, on 1 thread and on all CPUs, as a ratio; where the eigenvalue problems
go (march against refinement). Also the time with building the models (issue 3: under
5 s), the scaling with the number of temperatures, and (unless ``--no-studies``) ``hsvcs
study heating`` and ``hsvcs study thesis`` in process, once with each method.
"""

from __future__ import annotations

import os
import sys
import tempfile
import time
import warnings

import numpy as np

from hsvcs.analysis.boundary import flutter_boundary
from hsvcs.analysis.studies import THESIS_T_MAX_K, thesis_config
from hsvcs.model.system import load_model

GEOMETRIES = ("square", "taper_085", "taper_075", "taper_075_sweep_5")
REPEAT = 7


def timed(fn, clock=time.perf_counter) -> float:
    t0 = clock()
    fn()
    return clock() - t0


def best_pair(fa, fb, repeat: int = REPEAT, clock=time.perf_counter) -> tuple[float, float]:
    """Best of ``repeat`` of each, interleaved (a, b, a, b, ...)."""
    ta = tb = float("inf")
    for _ in range(repeat):
        ta = min(ta, timed(fa, clock))
        tb = min(tb, timed(fb, clock))
    return ta, tb


def with_method(method: str, fn):
    """``fn`` with flutter_boundary's default method set to ``method`` (the studies call it
    without one)."""

    def run():
        defaults = flutter_boundary.__kwdefaults__
        old = defaults["method"]
        defaults["method"] = method
        try:
            fn()
        finally:
            defaults["method"] = old

    return run


def studies() -> None:
    from hsvcs.analysis import studies as st
    from hsvcs.analysis.fig15 import ensure_fmu

    fmu = ensure_fmu(None)
    with tempfile.TemporaryDirectory() as out:
        jobs = {
            "study heating": lambda: st.run_heating_study(out, progress=False),
            "study thesis ": lambda: st.run_thesis_study(out, progress=False, fmu=fmu),
        }
        jobs["study thesis "]()  # warm: FMU, quadrature caches
        for name, fn in jobs.items():
            res = {}
            for method in ("fast", "grid"):
                c0, t0 = time.process_time(), time.perf_counter()
                with_method(method, fn)()
                res[method] = (time.perf_counter() - t0, time.process_time() - c0)
            (wf, cf), (wg, cg) = res["fast"], res["grid"]
            print(
                f"  {name}  fast {wf:6.2f} s wall ({cf:5.2f} s CPU), grid {wg:6.2f} s "
                f"({cg:5.2f} s CPU), fast / grid = {cf / cg:.2f} (CPU)"
            )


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
    cf, cg = best_pair(sweep("fast"), sweep("grid"), clock=time.process_time)
    print(
        f"  solve, 1 thread, CPU  fast {cf:6.3f} s, grid {cg:6.3f} s, fast / grid = {cf / cg:.2f}"
    )
    for method in ("fast", "grid"):
        fbs = [flutter_boundary(m, temps, method=method) for m in models]
        n_eig = np.array([p.result.n_eig for fb in fbs for p in fb.points])
        march = np.array(
            [np.count_nonzero(~np.isnan(p.result.grid_growth)) for fb in fbs for p in fb.points]
        )
        print(
            f"  eigenvalue problems a point, {method}: {n_eig.mean():.1f} "
            f"({march.mean():.1f} of them the march, 1 the no-flow check)"
        )
    print("scaling (solve only, fast, 1 thread, 4 geometries):")
    for n in (11, 31, 61, 121):
        T = np.linspace(0.0, THESIS_T_MAX_K, n)
        t = min(timed(lambda T=T: [flutter_boundary(m, T) for m in models]) for _ in range(3))
        print(f"  {n:4d} temperatures  {t:6.3f} s   {1e3 * t / (4 * n):6.2f} ms/point")
    if "--no-studies" not in sys.argv:
        print("studies (in process, once each; targets: heating < 5 s, thesis < 3 s warm):")
        studies()


if __name__ == "__main__":
    main()
