"""Run the vehicle-level SSP co-simulation with libcosim (Open Simulation Platform).

    python examples/ssp/run_ssp.py [--ssp out/ssp/ascent.ssp] [--stop 20] [--step 1e-3]
                                   [--out out/ssp]

Why libcosim and not fmpy's SSP support: fmpy's ``simulate_ssp`` starts every
connector at 0.0 and passes connections only after each step, so the control
surface's first step sees mach = 0, q_inf = 0 and a_inf = 0, which it rejects
(mach >= 1 is required): fmpy's master cannot run this system. libcosim reads
the same SSP package, propagates the vehicle's initial outputs to the
connected inputs during initialization and steps both FMUs at a fixed step.

Writes OUT/ascent_cosim.csv (time, the nine coupled signals as the surface
received them, the vehicle's outputs, and the surface's outputs) and a PNG.
"""

from __future__ import annotations

import argparse
import csv
import os
import zipfile
from pathlib import Path
from xml.etree.ElementTree import fromstring

# One BLAS thread: the FMUs' small matrix functions are slower with more.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
NS = 1_000_000_000  # libcosim time unit: nanoseconds
_SSD = "{http://ssp-standard.org/SSP1/SystemStructureDescription}"


def coupled_signals(ssp: str | Path) -> list[str]:
    """Names of the vehicle -> surface connections in the package's SystemStructure.ssd.

    (Read from the package, not imported from hsvcs: in a Python host the FMUs
    import their own embedded copy of hsvcs, which must not be pre-empted.)"""
    with zipfile.ZipFile(ssp) as z:
        root = fromstring(z.read("SystemStructure.ssd"))
    return [
        c.get("endConnector")
        for c in root.iter(f"{_SSD}Connection")
        if c.get("startElement") == "vehicle" and c.get("endElement") == "surface"
    ]


def surface_outputs(ssp: str | Path) -> list[str]:
    """Names of the surface's output connectors in the package's SystemStructure.ssd
    (the outputs build_ssp.py exposes)."""
    with zipfile.ZipFile(ssp) as z:
        root = fromstring(z.read("SystemStructure.ssd"))
    return [
        c.get("name", "")
        for comp in root.iter(f"{_SSD}Component")
        if comp.get("name") == "surface"
        for c in comp.iter(f"{_SSD}Connector")
        if c.get("kind") == "output"
    ]


def run(ssp: str | Path, stop_time: float = 20.0, step: float = 1e-3) -> dict[str, np.ndarray]:
    """Co-simulate; returns time [s] and, per signal, 'vehicle.X' and 'surface.X' arrays
    sampled after each step (the surface's inputs are those it used for that step)."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    log_output_level(CosimLogLevel.ERROR)
    ex = CosimExecution.from_ssp_file(str(ssp), step_size=int(round(step * NS)))
    index = {info.name.decode(): info.index for info in ex.slave_infos()}
    refs = {
        (slave, v.name.decode()): v.reference
        for slave, i in index.items()
        for v in ex.slave_variables(i)
    }
    obs = CosimObserver.create_last_value()
    ex.add_observer(observer=obs)
    signals = coupled_signals(ssp)
    wanted = (
        [("vehicle", s) for s in signals]
        + [("surface", s) for s in signals]
        + [("surface", s) for s in surface_outputs(ssp)]
    )
    n = int(round(stop_time / step))
    out = {f"{slave}.{name}": np.empty(n) for slave, name in wanted}

    def sample(k: int) -> None:
        for slave in ("vehicle", "surface"):
            names = [nm for s, nm in wanted if s == slave]
            vals = obs.last_real_values(
                slave_index=index[slave], variable_references=[refs[slave, nm] for nm in names]
            )
            for nm, v in zip(names, vals, strict=False):
                out[f"{slave}.{nm}"][k] = v

    for k in range(n):  # libcosim initializes the system on its first step
        ex.step()
        sample(k)
    out["time"] = step * np.arange(1, n + 1)
    return out


def write(result: dict[str, np.ndarray], out: Path) -> Path:
    out.mkdir(parents=True, exist_ok=True)
    keys = ["time"] + [k for k in result if k != "time"]
    path = out / "ascent_cosim.csv"
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(keys)
        for row in zip(*(result[k] for k in keys), strict=False):
            w.writerow([repr(float(v)) for v in row])
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    t = result["time"]
    axes[0].plot(t, result["surface.mach"], label="Mach")
    axes[0].plot(t, result["surface.delta_T"] / 10, label="T_ref / 10 [K]")
    axes[0].legend()
    axes[1].plot(t, np.degrees(result["surface.alpha"]), label="alpha [deg]")
    axes[1].plot(t, result["surface.h_dot"], label="h_dot [m/s]")
    axes[1].legend()
    axes[2].plot(t, result["surface.tip_displacement"] * 1e3)
    axes[2].set_ylabel("tip displacement [mm]")
    axes[2].set_xlabel("time [s]")
    fig.suptitle(
        "Vehicle ascent co-simulation (SSP, libcosim): VehicleTrajectory -> HSVControlSurface",
        fontsize=9,
    )
    fig.tight_layout()
    fig.savefig(out / "ascent_cosim.png", dpi=110)
    plt.close(fig)
    return path


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--ssp", default=str(ROOT / "out" / "ssp" / "ascent.ssp"))
    ap.add_argument("--stop", type=float, default=20.0, help="stop time [s]")
    ap.add_argument("--step", type=float, default=1e-3, help="communication step [s]")
    ap.add_argument("--out", default=str(ROOT / "out" / "ssp"))
    args = ap.parse_args(argv)
    if not Path(args.ssp).exists():
        from build_ssp import build

        build(Path(args.ssp).parent)
    print(f"wrote {write(run(args.ssp, args.stop, args.step), Path(args.out))}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
