"""Benchmark: time to build every matrix of a configuration (default term counts).

Run: .venv/bin/python benchmarks/build_matrices.py [CONFIG ...]
Target (issue 2): under 0.3 s per configuration on the 2-core machine.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from hsvcs.model.config import load_config
from hsvcs.model.surface import build_surface
from hsvcs.model.system import reduce

ROOT = Path(__file__).resolve().parents[1]


def main(paths: list[str]) -> None:
    paths = paths or sorted(str(p) for p in (ROOT / "models").glob("*.toml"))
    build_surface(load_config(paths[0]))  # warm up imports and caches
    for path in paths:
        cfg = load_config(path)
        best = float("inf")
        for _ in range(10):
            t0 = time.perf_counter()
            reduce(build_surface(cfg))
            best = min(best, time.perf_counter() - t0)
        print(f"{Path(path).stem:28s} build + reduce: {best * 1e3:7.2f} ms (best of 10)")


if __name__ == "__main__":
    main(sys.argv[1:])
