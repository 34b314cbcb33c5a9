"""Wall time of the SSP open-loop ascent with computed heating, per surface FMU (issue 21:
"faster than real time with either surface FMU").

    python benchmarks/ssp_ascent.py [--out /tmp/hsvcs_ssp_ascent] [--stop 20] [--step 1e-3]
                                    [--surfaces python,native] [--repeats 3] [--reuse]

Builds examples/ssp's ``ascent.ssp`` with ``--heating aerodynamic`` for
HSVControlSurface.fmu (pythonfmu) and HSVControlSurfaceNative.fmu (build_ssp.py, into
``--out``/<surface>; ``--reuse`` keeps the packages already there), then runs libcosim
(libcosimpy, as examples/ssp/run_ssp.py does) over ``--stop`` s at ``--step`` s, each run in a fresh
process, ``--repeats`` times (the fastest is printed: the least disturbed by the machine's
load):

- ``system``: the whole package, ``simulate_until`` (no Python between steps);
- ``vehicle``: VehicleTrajectory.fmu alone in libcosim (its own cost plus libcosim's);
  the surface's share is system - vehicle;
- ``run_ssp``: examples/ssp/run_ssp.py's ``run``, the same system recording every
  connector at every step (what the example's CSV costs on top: the surface computes the
  outputs that are read; the pythonfmu surface's shim serves them in C, stability_margin
  and the wall temperatures included, docs/fmu.md "Fast path").

Prints wall and CPU seconds, both per simulated second (wall < 1: faster than real
time) and the surface's share. OPENBLAS_NUM_THREADS=1 as in the FMUs' own runs.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
ROOT = Path(__file__).resolve().parents[1]
SSP_DIR = ROOT / "examples" / "ssp"
NS = 1_000_000_000  # libcosim's time unit [ns]
SURFACES = ("python", "native")
CASES = ("system", "vehicle", "run_ssp")


def build(out: Path, surface: str, reuse: bool) -> Path:
    """``out/<surface>/ascent.ssp`` with aerodynamic heating (kept with ``reuse``)."""
    ssp = out / surface / "ascent.ssp"
    if ssp.is_file() and reuse:
        return ssp
    sys.path.insert(0, str(SSP_DIR))
    from build_ssp import build as build_ssp

    t0 = time.perf_counter()
    path = build_ssp(out / surface, heating="aerodynamic", surface=surface, loop="open")
    print(f"built {path} in {time.perf_counter() - t0:.1f} s", flush=True)
    return path


def measure(case: str, ssp: Path, stop: float, step: float) -> dict[str, float]:
    """One run of ``case`` in this process: wall and CPU seconds of the stepping only."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level

    log_output_level(CosimLogLevel.ERROR)
    h = int(round(step * NS))
    if case == "run_ssp":
        sys.path.insert(0, str(SSP_DIR))
        from run_ssp import run

        w0, c0 = time.perf_counter(), time.process_time()
        run(ssp, stop, step)
        return {"wall": time.perf_counter() - w0, "cpu": time.process_time() - c0}
    if case == "vehicle":
        from libcosimpy.CosimSlave import CosimLocalSlave

        ex = CosimExecution.from_step_size(step_size=h)
        vehicle = CosimLocalSlave(str(ssp.parent / "VehicleTrajectory.fmu"), "vehicle")
        if ex.add_local_slave(vehicle) < 0:
            raise RuntimeError("libcosim did not load VehicleTrajectory.fmu")
    else:
        ex = CosimExecution.from_ssp_file(str(ssp), step_size=h)
    w0, c0 = time.perf_counter(), time.process_time()
    if not ex.simulate_until(int(round(stop * NS))):
        raise RuntimeError(f"{case}: libcosim stopped before t = {stop:g} s")
    return {"wall": time.perf_counter() - w0, "cpu": time.process_time() - c0}


def _subprocess(case: str, ssp: Path, stop: float, step: float) -> dict[str, float]:
    cmd = [sys.executable, __file__, "--_measure", case, str(ssp), str(stop), str(step)]
    r = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
    if r.returncode != 0:
        raise RuntimeError(f"{case} {ssp} failed:\n{r.stdout}\n{r.stderr}")
    return json.loads(r.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["--_measure"]:
        case, ssp, stop, step = argv[1], Path(argv[2]), float(argv[3]), float(argv[4])
        print(json.dumps(measure(case, ssp, stop, step)))
        return 0
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--out", default="/tmp/hsvcs_ssp_ascent", help="build folder")
    ap.add_argument("--stop", type=float, default=20.0, help="simulated time [s]")
    ap.add_argument("--step", type=float, default=1e-3, help="communication step [s]")
    ap.add_argument("--surfaces", default=",".join(SURFACES), help="python,native")
    ap.add_argument("--repeats", type=int, default=3, help="runs per case (fastest kept)")
    ap.add_argument("--reuse", action="store_true", help="keep packages already built")
    args = ap.parse_args(argv)
    surfaces = [s for s in args.surfaces.split(",") if s]
    bad = sorted(set(surfaces) - set(SURFACES))
    if bad:
        ap.error(f"--surfaces: {', '.join(bad)} not among {', '.join(SURFACES)}")
    out = Path(args.out)
    ssps = {s: build(out, s, args.reuse) for s in surfaces}
    print(
        f"SSP open-loop ascent, heating = aerodynamic, {args.stop:g} s at h = {args.step:g} s "
        f"({os.cpu_count()} CPUs, load {os.getloadavg()[0]:.2f}); fastest of {args.repeats}"
    )
    print(
        f"{'surface':8s} {'case':8s} {'wall [s]':>9s} {'CPU [s]':>8s} {'wall/sim s':>11s} "
        f"{'CPU/sim s':>10s}"
    )
    for s, ssp in ssps.items():
        res = {}
        for case in CASES:
            runs = [_subprocess(case, ssp, args.stop, args.step) for _ in range(args.repeats)]
            res[case] = min(runs, key=lambda r: r["wall"])
            r = res[case]
            print(
                f"{s:8s} {case:8s} {r['wall']:9.2f} {r['cpu']:8.2f} {r['wall'] / args.stop:11.3f} "
                f"{r['cpu'] / args.stop:10.3f}",
                flush=True,
            )
        surf = res["system"]["wall"] - res["vehicle"]["wall"]
        print(
            f"{s:8s} surface share of the system's wall time: {surf:.2f} s "
            f"({100 * surf / res['system']['wall']:.0f} %); real-time factor "
            f"{args.stop / res['system']['wall']:.1f}x"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
