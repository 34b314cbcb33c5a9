"""Benchmark: a 1,000-point sweep serially and on a local Dask cluster.

Run: .venv/bin/python benchmarks/sweep_dask.py
Grid: 10 tapers x 5 sweeps x 10 temperatures x 2 Mach numbers = 1,000 points
(50 geometries).  Reports wall times, the speed-up (with and without the
cluster's start-up) and checks that both paths give identical rows.
"""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

from hsvcs.analysis.sweep import load_sweep, run_dask, run_serial

ROOT = Path(__file__).resolve().parents[1]
SWEEP = f"""
config = "{ROOT / "models" / "square.toml"}"
[grid]
taper = {{start = 0.55, stop = 1.0, num = 10}}
sweep = {{start = -0.17, stop = 0.17, num = 5}}
t_ref = {{start = 0.0, stop = 150.0, num = 10}}
mach = [10.0, 12.0]
"""


def main() -> None:
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "sweep.toml"
        path.write_text(SWEEP)
        spec = load_sweep(path)
    print(f"{spec.n_points} points, {len(spec.geometries())} geometries, {os.cpu_count()} cores")
    t0 = time.perf_counter()
    serial = run_serial(spec, progress=False)
    t_serial = time.perf_counter() - t0

    from dask.distributed import LocalCluster

    t0 = time.perf_counter()
    cluster = LocalCluster(
        n_workers=os.cpu_count(), threads_per_worker=1, processes=True, dashboard_address=None
    )
    t_start = time.perf_counter() - t0
    t0 = time.perf_counter()
    dask_rows = run_dask(spec, scheduler=cluster.scheduler_address, progress=False)
    t_dask = time.perf_counter() - t0
    cluster.close()
    print(f"serial:            {t_serial:6.2f} s")
    print(f"dask (running):    {t_dask:6.2f} s  -> speed-up {t_serial / t_dask:.2f}x")
    print(
        f"dask (with start): {t_dask + t_start:6.2f} s  -> speed-up "
        f"{t_serial / (t_dask + t_start):.2f}x  (cluster start-up {t_start:.2f} s)"
    )
    print(f"identical results: {dask_rows == serial}")


if __name__ == "__main__":
    main()
