"""Steps per second of the HSVControlSurface FMU through fmpy, against a trivial pythonfmu FMU.

    python benchmarks/fmu_step.py [--steps 20000]

Builds both FMUs in a temporary directory (same run, same pythonfmu), then for
each runs an FMU2Slave loop: setReal of the inputs, doStep(h = 1e-3 s),
getReal of one output. Input rows are precomputed so the loop measures the FMU
calls only; the FMUs run interleaved in chunks and the fastest chunk counts,
which makes the ratio robust against other load on the machine. Scenarios for
HSVControlSurface (all nine inputs set every step): the vehicle ascent of
hsvcs.analysis.manoeuvre.ascent (every input changes every step), the manoeuvre of
examples/thesis_fig15.py (rigid pitch/plunge at Mach 12, 85,000 ft) with the
0-300 degF heating ramp, and the same manoeuvre at constant delta_T = 100 K; and
the ascent and the manoeuvre with heating = 'aerodynamic' (the field computed from the
flight, updated every thermal_step = 0.01 s; issue target for the ascent: at most 2x the
prescribed ascent); the ascent and the ramp with aero_theory = 'local' ("local": the edge
flow at the input alpha, in C on the compiled path). All cases run through the FMU's
compiled runtime (hsvcs.fmu.compiled, issue 21; the aerodynamic mode's field and local
piston theory too) and, marked "Python path", once more with it switched off
(HSVCS_FMU_RUNTIME=python at instantiation).
The shim's C fast path (hsvcs.fmu.fastpath: setReal / doStep / getReal served in C while
the slave's compiled path is armed) is on in every compiled case; the rows marked "fast
path off" run with HSVCS_FMU_FASTPATH=0 (every call through the Python slave, which steps
through the compiled runtime).
Prints the step times, their ratio to the trivial FMU's and to the floor FMU's (issue 21's
targets: <= 2x floor for the ascent, <= 1.3x floor for the heating ramp, <= 3x floor for
the ascent with aerodynamic heating).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os

# Small matrices: BLAS threads only add contention (a loaded 2-core machine made
# scipy's expm of a 35x35 matrix 100x slower). Must be set before numpy loads.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

from harness import interleaved, open_fmu

from hsvcs.analysis.manoeuvre import SIGNALS, ascent, thesis_fig15
from hsvcs.fmu.compiled import FORCE_ENV
from hsvcs.fmu.fastpath import ENV as FASTPATH_ENV
from hsvcs.fmu.shim import wrap_fmu

ROOT = Path(__file__).resolve().parents[1]

TRIVIAL = textwrap.dedent("""
    from pythonfmu import Fmi2Slave, Fmi2Causality, Real

    class Trivial(Fmi2Slave):
        def __init__(self, **kwargs):
            super().__init__(**kwargs)
            self.u = 0.0
            self.y = 0.0
            self.register_variable(Real("u", causality=Fmi2Causality.input))
            self.register_variable(Real("y", causality=Fmi2Causality.output))

        def do_step(self, current_time, step_size):
            self.y = 2.0 * self.u
            return True
    """)

#: the floor: nine inputs set through the same fast path as HSVControlSurface's adapter, one
#: output, no model at all -- what pythonfmu and fmpy cost for this interface alone
FLOOR = textwrap.dedent("""
    from pythonfmu import Fmi2Slave, Fmi2Causality, Real

    NAMES = ("alpha", "alpha_dot", "alpha_ddot", "h_dot", "h_ddot", "mach", "q_inf", "a_inf",
             "delta_T")

    class Floor(Fmi2Slave):
        def __init__(self, **kwargs):
            super().__init__(**kwargs)
            self.inp = [0.0] * len(NAMES)
            self.y = 0.0
            for i, n in enumerate(NAMES):
                self.register_variable(Real(n, causality=Fmi2Causality.input,
                                            getter=lambda i=i: self.inp[i],
                                            setter=lambda v, i=i: self.inp.__setitem__(i, v)))
            self.register_variable(Real("y", causality=Fmi2Causality.output))
            self._slot = {k: k for k in range(len(NAMES))}

        def set_real(self, vrs, values):
            inp = self.inp
            for vr, v in zip(vrs, values):
                inp[vr] = v

        def get_real(self, vrs):
            return [self.y for _ in vrs]

        def do_step(self, current_time, step_size):
            return True
    """)

CASES = {
    "ascent: every input changes": "ascent",
    "ascent, Python path": "ascent_python",
    "ascent, aerodynamic heating": "ascent_heating",
    "ascent, aerodynamic, Python path": "ascent_heating_python",
    "manoeuvre + heating ramp": "ramp",
    "heating ramp, Python path": "ramp_python",
    "manoeuvre, constant delta_T": "constant",
    "ascent, fast path off": "ascent_nofast",
    "heating ramp, fast path off": "ramp_nofast",
    "ascent, aerodynamic, fast path off": "ascent_heating_nofast",
    "manoeuvre, aerodynamic heating": "manoeuvre_heating",
    "ascent, local": "ascent_local",
    "ascent, local, Python path": "ascent_local_python",
    "manoeuvre + ramp, local": "ramp_local",
}


def build_reference(tmp: Path, name: str, source: str) -> Path:
    """Build the reference pythonfmu FMU ``name`` from ``source`` in ``tmp``, with the C shim
    that HSVControlSurface.fmu carries (:func:`hsvcs.fmu.shim.wrap_fmu`). Unwrapped,
    pythonfmu 0.7's library writes into freed memory at process exit (valgrind: "Invalid
    read of size 4" in finalizePythonInterpreter from _dl_fini; docs/fmu.md,
    "Unloading"), which aborted one run of this benchmark at exit with "corrupted
    double-linked list". The shim is also what HSVControlSurface pays per call, so the
    ratios compare like with like."""
    (tmp / f"{name}.py").write_text(source)
    subprocess.run(
        [
            sys.executable,
            "-c",
            "from pythonfmu.builder import FmuBuilder;"
            f"FmuBuilder.build_FMU({str(tmp / (name + '.py'))!r}, dest={str(tmp)!r})",
        ],
        check=True,
        capture_output=True,
        cwd=tmp,
    )
    fmu = tmp / f"{name}.fmu"
    wrap_fmu(fmu)
    return fmu


def input_rows(steps: int, h: float, case: str) -> list[list[float]]:
    """The nine inputs (SIGNALS order) at t = k h: the ascent of hsvcs.analysis.manoeuvre.ascent
    (Mach 8 -> 12, q_inf and a_inf falling, delta_T 0 -> 150 K, pitch and plunge: every
    input changes every step), or the Fig. 15 manoeuvre with its 0-300 degF heating ramp,
    or at a constant delta_T = 100 K."""
    case = case.removesuffix("_python").removesuffix("_local")
    case = case.removesuffix("_nofast")
    man = ascent() if case.startswith("ascent") else thesis_fig15()
    man = dataclasses.replace(man, duration=steps * h)  # the ramps span the whole run
    if case == "constant":
        man = dataclasses.replace(man, t_ref_start=100.0, t_ref_end=100.0)
    s = man.inputs([k * h for k in range(steps)])
    return [list(r) for r in zip(*(s[n].tolist() for n in SIGNALS), strict=False)]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--steps", type=int, default=20000)
    ap.add_argument("--chunk", type=int, default=1000, help="steps per timed, interleaved chunk")
    args = ap.parse_args(argv)
    h = 1e-3
    with tempfile.TemporaryDirectory(prefix="fmu_bench_") as tmp:
        tmp = Path(tmp)
        t0 = time.perf_counter()
        subprocess.run(
            [sys.executable, str(ROOT / "build_fmu.py"), "--dest", str(tmp)],
            check=True,
            capture_output=True,
        )
        build_reference(tmp, "Trivial", TRIVIAL)
        build_reference(tmp, "Floor", FLOOR)
        print(f"built the FMUs in {time.perf_counter() - t0:.1f} s")

        names = SIGNALS
        triv, tv = open_fmu(tmp / "Trivial.fmu", "trivial")
        cases = [(triv, [tv["u"]], [[math.sin(k * h)] for k in range(args.steps)], [tv["y"]])]
        floor, fv = open_fmu(tmp / "Floor.fmu", "floor")
        cases.append(
            (floor, [fv[n] for n in names], input_rows(args.steps, h, "ascent"), [fv["y"]])
        )
        labels = ["floor: 9 inputs, no model (pythonfmu + adapter alone)", *CASES]
        insts = [floor]
        for case in CASES.values():
            params = {"heating": "aerodynamic"} if "heating" in case else {}
            if "local" in case:
                params["aero_theory"] = "local"
            if case.endswith("_python"):
                os.environ[FORCE_ENV] = "python"
            elif case.endswith("_nofast"):
                os.environ[FASTPATH_ENV] = "0"
            try:
                f, v = open_fmu(tmp / "HSVControlSurface.fmu", case, params)
            finally:
                os.environ.pop(FORCE_ENV, None)
                os.environ.pop(FASTPATH_ENV, None)
            insts.append(f)
            rows = input_rows(args.steps, h, case)
            cases.append((f, [v[n] for n in names], rows, [v["tip_displacement"]]))
        (t_triv, m_triv), *res = interleaved(cases, h, args.chunk)
        results = list(zip(labels, res, strict=False))
        for f in [triv] + insts:
            f.terminate()
            f.freeInstance()

    print(
        f"trivial pythonfmu FMU (1 input, 1 output)     : {1 / t_triv:8.0f} steps/s "
        f"({t_triv * 1e6:5.1f} us/step, median {m_triv * 1e6:5.1f})"
    )
    t_floor, m_floor = results[0][1]
    for label, (t_hsv, m_hsv) in results:
        who = "" if label.startswith("floor") else "HSVControlSurface, "
        print(
            f"{who}{label:34s}: {1 / t_hsv:8.0f} steps/s "
            f"({t_hsv * 1e6:5.1f} us/step, "
            f"median {m_hsv * 1e6:5.1f})  ratio of step times {t_hsv / t_triv:.2f} "
            f"(medians {m_hsv / m_triv:.2f}), to the floor {t_hsv / t_floor:.2f} "
            f"(medians {m_hsv / m_floor:.2f})"
        )
    print(
        f"({args.steps} steps of h = {h} s in interleaved chunks of {args.chunk}, {len(names)} "
        f"inputs set per step; fastest chunk reported, "
        f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS')})"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
