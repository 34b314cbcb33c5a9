"""What the step benchmarks share (benchmarks/fmu_step.py, benchmarks/native_step.py): an
fmpy FMU2Slave loop of setReal / doStep / getReal, run in interleaved chunks so that the
load of the machine hits every case alike."""

from __future__ import annotations

import time
from pathlib import Path

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave


def open_fmu(
    path: Path, name: str, params: dict[str, str | float] | None = None
) -> tuple[FMU2Slave, dict[str, int]]:
    """An initialized co-simulation instance (parameters ``params``: String for a str value,
    else Real) and the value references by name."""
    md = read_model_description(str(path))
    f = FMU2Slave(
        guid=md.guid,
        unzipDirectory=extract(str(path)),
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName=name,
    )
    f.instantiate()
    f.setupExperiment(startTime=0.0)
    f.enterInitializationMode()
    vr = {v.name: v.valueReference for v in md.modelVariables}
    for k, v in (params or {}).items():
        if isinstance(v, str):
            f.setString([vr[k]], [v])
        else:
            f.setReal([vr[k]], [float(v)])
    f.exitInitializationMode()
    return f, vr


def loop(
    f: FMU2Slave,
    in_vrs: list[int],
    rows: list[list[float]],
    out_vrs: list[int],
    h: float,
    t: float = 0.0,
) -> float:
    """Seconds per step of setReal / doStep / getReal over ``rows``."""
    t0 = time.perf_counter()
    for row in rows:
        f.setReal(in_vrs, row)
        f.doStep(t, h)
        f.getReal(out_vrs)
        t += h
    return (time.perf_counter() - t0) / len(rows)


def interleaved(cases: list[tuple], h: float, chunk: int) -> list[tuple[float, float]]:
    """Run the cases ``(fmu, in_vrs, rows, out_vrs)`` chunk by chunk, interleaved; returns
    (fastest, median) seconds per step of each case over its chunks."""
    times: list[list[float]] = [[] for _ in cases]
    nsteps = min(len(c[2]) for c in cases)
    for c0 in range(0, nsteps, chunk):
        for i, (f, in_vrs, rows, out_vrs) in enumerate(cases):
            times[i].append(loop(f, in_vrs, rows[c0 : c0 + chunk], out_vrs, h, c0 * h))
    return [(min(ts), sorted(ts)[len(ts) // 2]) for ts in times]
