"""Benchmark: what the convergence estimate (issue 18) costs the default ``hsvcs flutter``.

Run: OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/flutter_convergence.py
Target: the default ``hsvcs flutter CONFIG`` (one T_ref) at most 2x the time without the
estimate. Prints, interleaved and best of 5:

- in process: building the model and one flutter point without the estimate (the
  computation of the command before issue 18) and with it (the refined terms + 2 model
  built and searched too);
- the whole command (``python -m hsvcs.cli flutter CONFIG``, interpreter start and imports
  included), the time a user waits.
"""

from __future__ import annotations

import subprocess
import sys
import time
import warnings

from hsvcs.analysis.boundary import flutter_boundary
from hsvcs.model import system
from hsvcs.model.system import load_model

CASES = ("square", "taper_075_sweep_5")


def once(name: str, convergence: bool) -> float:
    system._REFINED.clear()  # a cold process: no cached refined basis
    system._OMEGA.clear()
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        flutter_boundary(load_model(name), [0.0], convergence=convergence)
    return time.perf_counter() - t0


def command(name: str) -> float:
    t0 = time.perf_counter()
    subprocess.run(
        [sys.executable, "-m", "hsvcs.cli", "flutter", name],
        check=True,
        capture_output=True,
    )
    return time.perf_counter() - t0


def main() -> None:
    for name in CASES:
        once(name, False), once(name, True)  # warm caches of imports, quadrature
        off, on = [], []
        for _ in range(5):
            off.append(once(name, False))
            on.append(once(name, True))
        a, b = min(off), min(on)
        cmd = min(command(name) for _ in range(3))
        print(
            f"{name}: model + flutter point {a * 1e3:.1f} ms, with the convergence estimate "
            f"{b * 1e3:.1f} ms (x{b / a:.2f}); whole command {cmd:.2f} s, of which the "
            f"estimate adds {(b - a):.3f} s (x{cmd / (cmd - (b - a)):.2f} of the command)"
        )


if __name__ == "__main__":
    main()
