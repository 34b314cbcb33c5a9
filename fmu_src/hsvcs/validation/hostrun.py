"""Run one FMU on one cross-check experiment in one importing host (a subprocess entry point).

    python -m hsvcs.validation.hostrun HOST --fmu F.fmu --in M_in.csv --ref M_ref.csv
                           --opt M_ref.opt --out M_out.csv [--params P.json]

HOST is ``fmpy``, ``libcosim`` (libcosimpy), ``ecospy`` or ``cdriver`` (hsvcs-cdriver,
our plain C host, run with an empty environment: native FMUs only). The experiment is
taken from the cross-check files alone: start, stop and the communication step
from ``_ref.opt``, the recorded outputs from the header of ``_ref.csv``, the
inputs from ``_in.csv`` (linear interpolation at each communication point),
plus optional parameter start values (JSON object name -> value). Writes
``_out.csv`` (time and the reference's outputs, at every communication point
from StartTime to StopTime) and prints ``{"seconds": wall time}``.

Every host does the same: set the inputs u(t_k), doStep(t_k, h), read the
outputs and record them at t_{k+1}; the first sample is read after
initialization with u(t_0) set. Run in a subprocess: the pythonfmu FMU embeds
Python and imports its own copy of hsvcs, which must not meet another FMU's
copy or the host's in one interpreter. Imports nothing from hsvcs's model (only the
C-compile helper of hsvcs.fmu.shim and the platforms of hsvcs.native.platforms, for the
C driver). ``--platform win64`` / ``aarch64-linux`` (cdriver only) runs the FMU's binary
of that platform in an hsvcs-cdriver cross-compiled for it, under Wine / qemu-aarch64.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np

NS = 1_000_000_000


def _read_csv(path: str | Path) -> tuple[list[str], np.ndarray]:
    with Path(path).open() as fh:
        names = [h.strip().strip('"') for h in fh.readline().strip().split(",")]
        data = np.loadtxt(fh, delimiter=",", ndmin=2)
    return names, data


def _read_opt(path: str | Path) -> dict[str, float]:
    opts = {}
    for line in Path(path).read_text().splitlines():
        parts = line.split(",")
        if len(parts) == 2:
            opts[parts[0].strip()] = float(parts[1])
    return opts


def _write_csv(path: str | Path, names: list[str], rows: np.ndarray) -> None:
    with Path(path).open("w", newline="\n") as fh:
        fh.write(",".join(f'"{n}"' for n in names) + "\n")
        for r in rows:
            fh.write(",".join(repr(float(v)) for v in r) + "\n")


class Experiment:
    """The experiment of a cross-check model folder (see the module docstring)."""

    def __init__(self, in_csv: str, ref_csv: str, opt: str, params: dict[str, Any]) -> None:
        o = _read_opt(opt)
        self.start, self.stop, self.step = o["StartTime"], o["StopTime"], o["StepSize"]
        self.n = int(round((self.stop - self.start) / self.step))
        self.outputs = _read_csv(ref_csv)[0][1:]
        names, data = _read_csv(in_csv)
        self.input_names, self.t_in, self.u_in = names[1:], data[:, 0], data[:, 1:]
        self.params = params

    def times(self) -> np.ndarray:
        return self.start + np.arange(self.n + 1) * self.step

    def inputs_at(self, t: float) -> list[float]:
        """Linear interpolation of _in.csv at t (held before the first and after the last row)."""
        return [float(np.interp(t, self.t_in, self.u_in[:, j])) for j in range(self.u_in.shape[1])]


def run_fmpy(fmu: str, ex: Experiment) -> np.ndarray:
    from fmpy import simulate_fmu

    dtype = [("time", np.float64)] + [(n, np.float64) for n in ex.input_names]
    sig = np.array([tuple(r) for r in np.column_stack([ex.t_in, ex.u_in])], dtype=dtype)
    res = simulate_fmu(
        fmu,
        start_time=ex.start,
        stop_time=ex.stop,
        step_size=ex.step,
        output_interval=ex.step,
        input=sig,
        output=ex.outputs,
        start_values=dict(ex.params),
        fmi_type="CoSimulation",
    )
    return np.column_stack([res["time"]] + [res[n] for n in ex.outputs])


def run_libcosim(fmu: str, ex: Experiment) -> np.ndarray:
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.ERROR)
    step_ns = int(round(ex.step * NS))
    if abs(step_ns - ex.step * NS) > 1e-6 * ex.step * NS:
        raise ValueError(f"StepSize = {ex.step!r} s is not a whole number of nanoseconds")
    ec = CosimExecution.from_step_size(step_size=step_ns)
    idx = ec.add_local_slave(CosimLocalSlave(fmu_path=str(fmu), instance_name="fmu"))
    refs = {v.name.decode(): (v.reference, v.type) for v in ec.slave_variables(idx)}
    for name, value in ex.params.items():
        vr, _ = refs[name]
        if isinstance(value, str):
            ec.string_initial_value(idx, vr, value)
        elif isinstance(value, bool):
            ec.boolean_initial_value(idx, vr, value)
        elif isinstance(value, int):
            ec.integer_initial_value(idx, vr, value)
        else:
            ec.real_initial_value(idx, vr, float(value))
    in_vrs = [refs[n][0] for n in ex.input_names]
    out_vrs = [refs[n][0] for n in ex.outputs]
    for vr, v in zip(in_vrs, ex.inputs_at(ex.start), strict=False):
        ec.real_initial_value(idx, vr, v)
    man = CosimManipulator.create_override()
    ec.add_manipulator(man)
    last = CosimObserver.create_last_value()
    ec.add_observer(last)
    series = CosimObserver.create_time_series()  # only for the sample at initialization
    ec.add_observer(series)
    for vr in out_vrs:
        series.start_time_series(idx, vr, CosimVariableType.REAL)
    times = ex.times()
    rows = np.empty((ex.n + 1, len(out_vrs) + 1))
    rows[:, 0] = times
    for k in range(ex.n):
        man.slave_real_values(idx, in_vrs, ex.inputs_at(times[k]))
        ec.step()  # the first call initializes (observers sample t_0), then steps
        rows[k + 1, 1:] = last.last_real_values(slave_index=idx, variable_references=out_vrs)
        if k == 0:
            for j, vr in enumerate(out_vrs):
                # libcosimpy drops samples of step number 0 when trimming unused slots,
                # so ask for two samples (steps 0 and 1) and keep the first
                tp, steps, vals = series.time_series_real_samples(
                    idx, vr, from_step=0, sample_count=2
                )
                if not steps or steps[0] != 0 or tp[0] != int(round(ex.start * NS)):
                    raise RuntimeError(f"libcosim: no sample at initialization for vr {vr}")
                rows[0, 1 + j] = vals[0]
    return rows


def run_ecospy(fmu: str, ex: Experiment) -> np.ndarray:
    from ecospy import EcosSimulation, EcosSimulationStructure

    times = ex.times()
    rows = np.empty((ex.n + 1, len(ex.outputs) + 1))
    rows[:, 0] = times
    with EcosSimulationStructure() as ss:
        ss.add_model("fmu", str(fmu))
        init = {f"fmu::{k}": v for k, v in ex.params.items()}
        start = ex.inputs_at(ex.start)
        init.update({f"fmu::{n}": v for n, v in zip(ex.input_names, start, strict=False)})
        ss.add_parameter_set("init", init)
        with EcosSimulation(structure=ss, step_size=ex.step) as sim:
            sim.init(start_time=ex.start, parameter_set="init")
            rows[0, 1:] = [sim.get_real(f"fmu::{n}") for n in ex.outputs]
            for k in range(ex.n):
                for n, v in zip(ex.input_names, ex.inputs_at(times[k]), strict=False):
                    sim.set_real(f"fmu::{n}", v)
                sim.step()
                rows[k + 1, 1:] = [sim.get_real(f"fmu::{n}") for n in ex.outputs]
            sim.terminate()
    return rows


CDRIVER_SOURCE = Path(__file__).with_name("cdriver.c")


def build_cdriver(dest: Path, platform: str | None = None) -> Path:
    """Compile hsvcs-cdriver (cdriver.c, a plain C FMI 2.0 host) into ``dest`` [folder]
    for ``platform`` (a name in hsvcs.native.platforms.PLATFORMS; default the host's: the
    cross ones with their cross-compiler, e.g. a win64 hsvcs-cdriver.exe for Wine);
    returns the executable, which loads ``binaries/<platform folder>/`` of an FMU."""
    from ..fmu.shim import compile_c
    from ..native.platforms import HOST_PLATFORM
    from ..native.platforms import platform as platform_of

    name = platform or HOST_PLATFORM
    p = platform_of(name)
    exe = Path(dest) / ("hsvcs-cdriver" if name == HOST_PLATFORM else f"hsvcs-cdriver-{name}")
    if p.suffix == ".dll":
        exe = exe.with_suffix(".exe")
    defines = (f'-DCDRIVER_PLATFORM="{p.folder}"', f'-DCDRIVER_LIB_SUFFIX="{p.suffix}"')
    if not exe.is_file() or exe.stat().st_mtime < CDRIVER_SOURCE.stat().st_mtime:
        Path(dest).mkdir(parents=True, exist_ok=True)
        if name == HOST_PLATFORM:
            compile_c([CDRIVER_SOURCE], exe, flags=defines)
        else:
            cc = p.compiler()
            if cc is None:
                raise RuntimeError(f"{p.cc} not on PATH (Debian: apt-get install {p.packages})")
            # static libgcc (win64) as for the FMU's DLL; no libdl on Windows
            libs = () if p.suffix == ".dll" else ("-ldl",)
            compile_c([CDRIVER_SOURCE], exe, flags=(*defines, *p.flags), libs=libs, cc=cc)
    return exe


def cdriver_command(
    platform: str | None, exe: Path, job: Path, out: Path, wineprefix: Path | None = None
) -> tuple[list[str], dict[str, str]]:
    """The command and environment that run ``exe`` (from :func:`build_cdriver`) on ``job``:
    the host's with an empty environment (no Python, no PATH); a cross platform's under its
    runner (Wine, qemu-aarch64) with only HOME, PATH and the runner's variables (Wine: the
    prefix ``wineprefix``, default ``$WINEPREFIX`` or Wine's own)."""
    from ..native.platforms import HOST_PLATFORM
    from ..native.platforms import platform as platform_of

    if platform is None or platform == HOST_PLATFORM:
        return [str(exe), str(job), str(out)], {}
    p = platform_of(platform)
    why = p.runner_missing()
    if why:
        raise RuntimeError(f"cannot run the {platform} hsvcs-cdriver: {why}")
    env = {"PATH": "/usr/bin:/bin", "HOME": os.environ.get("HOME", "/tmp"), **dict(p.runner_env)}
    prefix = wineprefix or os.environ.get("WINEPREFIX")
    if p.suffix == ".dll" and prefix:
        env["WINEPREFIX"] = str(prefix)
    cmd = [*p.runner, str(exe), p.path_for_runner(job), p.path_for_runner(out)]
    return cmd, env


def run_cdriver(
    fmu: str, ex: Experiment, platform: str | None = None, wineprefix: Path | None = None
) -> np.ndarray:
    """The FMU in hsvcs-cdriver, run with an empty environment (no Python, no PATH); with
    ``platform`` (a cross one of hsvcs.native.platforms.PLATFORMS) the FMU's binary of that
    platform, in the hsvcs-cdriver of that platform under its runner
    (:func:`cdriver_command`)."""
    import subprocess
    import tempfile
    import zipfile
    from xml.etree.ElementTree import fromstring

    from ..native.platforms import platform as platform_of

    with tempfile.TemporaryDirectory(prefix="hsvcs_cdriver_") as tmp:
        d = Path(tmp)
        exe = build_cdriver(d, platform)
        where = platform_of(platform).path_for_runner if platform else str
        with zipfile.ZipFile(fmu) as z:
            z.extractall(d / "fmu")
            md = fromstring(z.read("modelDescription.xml"))
        cs = md.find("CoSimulation")
        if cs is None:
            raise ValueError(f"{fmu} has no CoSimulation interface")
        vrs: dict[str, str] = {}
        kinds: dict[str, str] = {}
        for sv in md.iter("ScalarVariable"):
            name = sv.get("name", "")
            vrs[name] = sv.get("valueReference", "")
            kinds[name] = next(iter(sv)).tag
        lines = [
            f"{where(d / 'fmu')} {cs.get('modelIdentifier')} {md.get('guid')} {ex.start!r} "
            f"{ex.step!r} {ex.n}"
        ]
        for name, value in ex.params.items():
            kind = {"Real": "r", "Integer": "i", "String": "s"}[kinds[name]]
            text = ('""' if value == "" else str(value)) if kind == "s" else repr(value)
            lines.append(f"P {kind} {vrs[name]} {text}")
        lines.append(f"I {len(ex.input_names)} " + " ".join(vrs[n] for n in ex.input_names))
        lines.append(f"O {len(ex.outputs)} " + " ".join(vrs[n] for n in ex.outputs))
        lines += [" ".join(repr(v) for v in ex.inputs_at(t)) for t in ex.times()]
        (d / "job.txt").write_text("\n".join(lines) + "\n")
        cmd, env = cdriver_command(platform, exe, d / "job.txt", d / "out.txt", wineprefix)
        r = subprocess.run(
            cmd,
            env=env,
            capture_output=True,
            text=True,
            timeout=600,
        )
        if r.returncode != 0:
            raise RuntimeError(f"hsvcs-cdriver failed (exit {r.returncode}): {r.stderr[-2000:]}")
        return np.loadtxt(d / "out.txt", ndmin=2)


RUNNERS: dict[str, Callable[[str, Experiment], np.ndarray]] = {
    "cdriver": run_cdriver,
    "fmpy": run_fmpy,
    "libcosim": run_libcosim,
    "ecospy": run_ecospy,
}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("host", choices=sorted(RUNNERS))
    ap.add_argument("--fmu", required=True)
    ap.add_argument("--in", dest="in_csv", required=True)
    ap.add_argument("--ref", required=True)
    ap.add_argument("--opt", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--params", default=None, help="JSON file: parameter start values")
    ap.add_argument(
        "--platform",
        default=None,
        help="cdriver only: run the FMU's binary of this platform (win64 under Wine, "
        "aarch64-linux under qemu-aarch64; hsvcs.native.platforms.PLATFORMS)",
    )
    a = ap.parse_args(argv)
    params = json.loads(Path(a.params).read_text()) if a.params else {}
    ex = Experiment(a.in_csv, a.ref, a.opt, params)
    if a.platform is not None and a.host != "cdriver":
        ap.error("--platform needs the cdriver host")
    t0 = time.perf_counter()
    rows = run_cdriver(a.fmu, ex, a.platform) if a.platform else RUNNERS[a.host](a.fmu, ex)
    _write_csv(a.out, ["time", *ex.outputs], rows)
    print(json.dumps({"seconds": time.perf_counter() - t0}), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
