"""Run the vehicle-level SSP co-simulation with libcosim (Open Simulation Platform).

    python examples/ssp/run_ssp.py [--ssp out/ssp/ascent.ssp] [--stop 20] [--step 1e-3]
                                   [--out out/ssp] [--cases rigid,cold,heated]
                                   [--set COMPONENT.NAME=VALUE ...]

Why libcosim and not fmpy's SSP support: fmpy's ``simulate_ssp`` starts every
connector at 0.0 and passes connections only after each step, so the control
surface's first step sees mach = 0, q_inf = 0 and a_inf = 0, which it rejects
(mach >= 1 is required): fmpy's master cannot run this system. libcosim reads
the same SSP package, propagates the initial outputs to the connected inputs
during initialization and steps the FMUs at a fixed step.

The open loop (build_ssp.py's ascent.ssp) writes OUT/ascent_cosim.csv (time, the nine
coupled signals as the surface received them, the vehicle's outputs, and the surface's
outputs) and a PNG. The closed loop (loop.ssp, docs/vehicle_loop.md) is run once per
case, set through the FMUs' parameters before initialization: ``rigid`` (the surface's
config = 'square_rigid', 100 x stiffer, and no heating), ``cold`` (the flexible surface,
no heating: the vehicle's t_ref_start = t_ref_end = 0) and ``heated`` (the package as
built: the ascent's T_ref ramp, or the bound aerodynamic heating); it writes
OUT/loop_<case>.csv (every connector of every component, 'component.name') and one
figure OUT/loop_cosim.png comparing the cases.
"""

from __future__ import annotations

import argparse
import csv
import os
import time as _time
import zipfile
from pathlib import Path
from xml.etree.ElementTree import fromstring

# One BLAS thread: the FMUs' small matrix functions are slower with more.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
NS = 1_000_000_000  # libcosim time unit: nanoseconds
_SSD = "{http://ssp-standard.org/SSP1/SystemStructureDescription}"
#: closed-loop cases: component -> {parameter: value} set before initialization
CASES: dict[str, dict[str, dict[str, float | str]]] = {
    "rigid": {
        "surface": {"config": "square_rigid", "heating": "prescribed"},
        "vehicle": {"t_ref_start": 0.0, "t_ref_end": 0.0},
    },
    "cold": {
        "surface": {"heating": "prescribed"},
        "vehicle": {"t_ref_start": 0.0, "t_ref_end": 0.0},
    },
    "heated": {},
}


def _ssd(ssp: str | Path):
    with zipfile.ZipFile(ssp) as z:
        return fromstring(z.read("SystemStructure.ssd"))


def connectors(ssp: str | Path) -> dict[str, list[str]]:
    """component -> names of its connectors in the package's SystemStructure.ssd.

    (Read from the package, not imported from hsvcs: in a Python host the FMUs
    import their own embedded copy of hsvcs, which must not be pre-empted.)"""
    return {
        comp.get("name", ""): [c.get("name", "") for c in comp.iter(f"{_SSD}Connector")]
        for comp in _ssd(ssp).iter(f"{_SSD}Component")
    }


def coupled_signals(ssp: str | Path) -> list[str]:
    """Names of the vehicle -> surface connections in the package's SystemStructure.ssd."""
    return [
        c.get("endConnector", "")
        for c in _ssd(ssp).iter(f"{_SSD}Connection")
        if c.get("startElement") == "vehicle" and c.get("endElement") == "surface"
    ]


def is_closed_loop(ssp: str | Path) -> bool:
    return "actuator" in connectors(ssp)


def run(
    ssp: str | Path,
    stop_time: float = 20.0,
    step: float = 1e-3,
    parameters: dict[str, dict[str, float | str]] | None = None,
) -> dict[str, np.ndarray]:
    """Co-simulate; returns time [s] and, per connector, 'component.name' arrays sampled
    after each step (an input is the value its FMU used for that step). ``parameters``:
    component -> {name: value} set as initial values (Real or String).

    libcosim steps the whole run itself (``simulate_until``) and records only the package's
    connectors (a time-series observer, read once at the end): a last-value observer
    would fetch every variable of every FMU after every step, and a Python loop around
    ``step()`` adds its own overhead (benchmarks/ssp_ascent.py)."""
    from libcosimpy.CosimEnums import CosimVariableType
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
    for slave, values in (parameters or {}).items():
        for name, value in values.items():
            if isinstance(value, str):
                ok = ex.string_initial_value(index[slave], refs[slave, name], value)
            else:
                ok = ex.real_initial_value(index[slave], refs[slave, name], float(value))
            if not ok:
                raise RuntimeError(f"libcosim did not accept {slave}.{name} = {value!r}")
    n = int(round(stop_time / step))
    obs = CosimObserver.create_time_series(buffer_size=n + 1)
    ex.add_observer(observer=obs)
    wanted = [(slave, nm) for slave, names in connectors(ssp).items() for nm in names]
    for slave, nm in wanted:
        obs.start_time_series(index[slave], refs[slave, nm], CosimVariableType.REAL)
    # libcosim initializes the system on its first step; sample k is after step k
    if not ex.simulate_until(int(round(stop_time * NS))):
        t = ex.status().current_time / NS
        raise RuntimeError(f"libcosim: a step failed at t = {t:g} s")
    out: dict[str, np.ndarray] = {}
    for slave, nm in wanted:
        _, steps, values = obs.time_series_real_samples(index[slave], refs[slave, nm], 1, n)
        if list(steps) != list(range(1, n + 1)):
            raise RuntimeError(f"libcosim recorded {len(steps)} of {n} steps of {slave}.{nm}")
        out[f"{slave}.{nm}"] = np.array(values, dtype=float)
    out["time"] = step * np.arange(1, n + 1)
    return out


def write_csv(result: dict[str, np.ndarray], path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    keys = ["time"] + [k for k in result if k != "time"]
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(keys)
        for row in zip(*(result[k] for k in keys), strict=True):
            w.writerow([repr(float(v)) for v in row])
    return path


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def write(result: dict[str, np.ndarray], out: Path) -> Path:
    """The open loop's CSV and figure."""
    path = write_csv(result, out / "ascent_cosim.csv")
    plt = _pyplot()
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


LABELS = {
    "rigid": "rigid surface (E x 100)",
    "cold": "flexible, cold",
    "heated": "flexible, heated",
}


def write_loop(results: dict[str, dict[str, np.ndarray]], out: Path, title: str = "") -> Path:
    """The closed loop's CSVs (one per case) and the figure comparing the cases."""
    for case, r in results.items():
        write_csv(r, out / f"loop_{case}.csv")
    plt = _pyplot()
    panels = (
        ("pitch attitude theta [deg]", lambda r: np.degrees(r["vehicle.theta"])),
        ("deflection command [deg]", lambda r: np.degrees(r["vehicle.delta_cmd"])),
        ("hinge moment (pivot_moment) [kN m]", lambda r: r["surface.pivot_moment"] / 1e3),
        ("tip displacement [mm]", lambda r: r["surface.tip_displacement"] * 1e3),
        ("stability margin [1/s]", lambda r: r["surface.stability_margin"]),
    )
    fig, axes = plt.subplots(len(panels), 1, figsize=(8, 10), sharex=True)
    for case, r in results.items():
        for ax, (_, f) in zip(axes, panels, strict=True):
            ax.plot(r["time"], f(r), label=LABELS.get(case, case), lw=1.0)
    first = next(iter(results.values()))
    axes[0].plot(
        first["time"], np.degrees(first["vehicle.theta_cmd"]), "k:", lw=0.8, label="command"
    )
    for ax, (label, _) in zip(axes, panels, strict=True):
        ax.set_ylabel(label, fontsize=8)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(
        title or "Closed pitch loop (SSP, libcosim): RigidVehicle + SurfaceActuator + surface",
        fontsize=9,
    )
    fig.tight_layout()
    path = out / "loop_cosim.png"
    fig.savefig(path, dpi=110)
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
    ap.add_argument(
        "--cases",
        default=",".join(CASES),
        help=f"closed loop: comma-separated cases of {', '.join(CASES)} (default all)",
    )
    ap.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="COMPONENT.NAME=VALUE",
        help="closed loop: a parameter of every case (a number, else a string; repeatable)",
    )
    args = ap.parse_args(argv)
    ssp, out = Path(args.ssp), Path(args.out)
    extra: dict[str, dict[str, float | str]] = {}
    for item in args.set:
        key, eq, value = item.partition("=")
        comp, dot, name = key.partition(".")
        if not (eq and dot and comp and name):
            ap.error(f"--set {item!r}: expected COMPONENT.NAME=VALUE")
        try:
            extra.setdefault(comp, {})[name] = float(value)
        except ValueError:
            extra.setdefault(comp, {})[name] = value
    if not ssp.exists():
        from build_ssp import build

        loop = "closed" if ssp.name == "loop.ssp" else "open"
        ssp = build(ssp.parent, loop=loop)
    if not is_closed_loop(ssp):
        print(f"wrote {write(run(ssp, args.stop, args.step), out)}")
        return 0
    cases = [c for c in args.cases.split(",") if c]
    unknown = sorted(set(cases) - set(CASES))
    if unknown:
        ap.error(f"--cases: {', '.join(unknown)} not among {', '.join(CASES)}")
    results = {}
    for case in cases:
        t0 = _time.perf_counter()
        params = {c: {**CASES[case].get(c, {}), **v} for c, v in extra.items()}
        results[case] = run(ssp, args.stop, args.step, {**CASES[case], **params})
        print(f"{case}: {args.stop:g} s simulated in {_time.perf_counter() - t0:.1f} s")
    print(f"wrote {write_loop(results, out)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
