"""Step cost of the native HSVControlSurfaceNative FMU, against a trivial native FMU.

    python benchmarks/native_step.py [--steps 20000] [--config square]

Builds, in a temporary directory, the native HSVControlSurface FMU (one
configuration) and a trivial native FMU (1 input, 1 output, y = u) on the same
generated FMI layer, then in fmpy runs FMU2Slave loops side by side (setReal
of the inputs, doStep(h = 1e-3 s), getReal of one output; interleaved chunks,
the fastest chunk counts) and prints the ratios of the step times:

- moving: the ascent (hsvcs.analysis.manoeuvre.ascent), Mach, q_inf, a_inf and delta_T
  change every step (Taylor series of the action of the step on the state);
- constant: the Fig. 15 pitch/plunge manoeuvre at a constant flight condition
  and delta_T = 100 K (a cached step matrix: one small matrix-vector product);
- constant flight condition with the Fig. 15 heating ramp (delta_T changes
  every step at a held condition: quintic interpolation of cached exact step
  matrices on the T grid, a few small products per step);
- aerodynamic mode, moving: the ascent with heating = 'aerodynamic' (the computed
  field, updated every thermal_step = 0.1 s: a ROS2 step of 400 cells and the
  field's KT every 100 steps; issue 21's target: <= 3x the trivial native FMU).

Then compiles tests/native_driver.c and reports the absolute step time in that
C host (no Python), moving and constant, and, for comparison, moving with the
FMU's sources compiled with -DTAYLOR_MAX_SUBSTEPS=0 (one exact matrix
exponential per step for the moving condition instead of the Taylor action).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import subprocess
import tempfile
import time
from pathlib import Path

from fmpy import extract, read_model_description
from harness import interleaved, open_fmu

from hsvcs.analysis.manoeuvre import SIGNALS, ascent, thesis_fig15
from hsvcs.fmu.shim import compile_c
from hsvcs.native.build import build_native, build_trivial
from hsvcs.native.generator import SOURCE_FILES

ROOT = Path(__file__).resolve().parents[1]


def rows(man, steps: int, h: float) -> list[list[float]]:
    s = man.inputs([k * h for k in range(steps)])
    return [list(r) for r in zip(*(s[n].tolist() for n in SIGNALS), strict=False)]


def c_driver(tmp: Path, fmu: Path, steps: int) -> dict[str, float]:
    """us per step of tests/native_driver.c (moving and constant scenarios)."""
    exe = compile_c(
        [ROOT / "tests" / "native_driver.c"],
        tmp / "native_driver",
        flags=("-D_POSIX_C_SOURCE=200809L",),
        libs=("-ldl", "-lm"),
    )
    d = Path(extract(str(fmu), str(tmp / "x")))
    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    lib = d / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
    # the same sources with exact matrix exponentials for the moving condition
    lib_expm = tmp / "expm_variant.so"
    compile_c(
        [d / "sources" / f for f in SOURCE_FILES],
        lib_expm,
        flags=(
            "-O3",
            "-DNDEBUG",
            "-shared",
            "-fPIC",
            "-DTAYLOR_MAX_SUBSTEPS=0",
            f"-I{d / 'sources'}",
        ),
        libs=("-lm",),
    )
    out = {}
    for key, so, mode in (
        ("moving", lib, "moving"),
        ("constant", lib, "constant"),
        ("moving_expm", lib_expm, "moving"),
    ):
        best = math.inf
        for _ in range(3):
            r = subprocess.run(
                [
                    "env",
                    "-i",
                    str(exe),
                    str(so),
                    md.guid,
                    str(steps),
                    mode,
                    *(
                        str(vr[k])
                        for k in (
                            "tip_displacement",
                            "lift",
                            "pivot_moment",
                            "q_modal[1]",
                            "config",
                        )
                    ),
                ],
                check=True,
                capture_output=True,
                text=True,
            )
            best = min(best, float(r.stdout.split()[-1]))
        out[key] = best
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--steps", type=int, default=20000)
    ap.add_argument("--chunk", type=int, default=1000)
    ap.add_argument("--config", default="square")
    args = ap.parse_args(argv)
    h = 1e-3
    with tempfile.TemporaryDirectory(prefix="native_bench_") as tmp:
        tmp = Path(tmp)
        t0 = time.perf_counter()
        from hsvcs.build import data_dir, default_n_modes

        fmu = build_native(tmp, [args.config], data_dir(), default_n_modes())
        triv = build_trivial(tmp / "Trivial.fmu")
        print(f"built both native FMUs in {time.perf_counter() - t0:.1f} s")
        tf, tv = open_fmu(triv, "trivial")
        cases = [(tf, [tv["u"]], [[math.sin(k * h)] for k in range(args.steps)], [tv["y"]])]
        scen = {
            "moving (ascent, all inputs every step)": ascent(),
            "constant condition (manoeuvre, delta_T = 100 K)": dataclasses.replace(
                thesis_fig15(), t_ref_start=100.0, t_ref_end=100.0
            ),
            "constant condition + heating ramp (Fig. 15)": thesis_fig15(),
        }
        # the aerodynamic mode ignores delta_T: held at 0 (no warning)
        scen["aerodynamic mode, moving (ascent)"] = dataclasses.replace(ascent(), t_ref_end=0.0)
        insts = []
        for label, man in scen.items():
            params = {"config": args.config}
            if label.startswith("aerodynamic"):
                params["heating"] = "aerodynamic"
            f, v = open_fmu(fmu, label.split()[0], params)
            insts.append(f)
            cases.append(
                (f, [v[n] for n in SIGNALS], rows(man, args.steps, h), [v["tip_displacement"]])
            )
        (t_triv, m_triv), *res = interleaved(cases, h, args.chunk)
        for f in [tf] + insts:
            f.terminate()
            f.freeInstance()
        drv = c_driver(tmp, fmu, 20000)
    print(
        f"fmpy, trivial native FMU (1 input, 1 output): {t_triv * 1e6:6.2f} us/step "
        f"(median {m_triv * 1e6:.2f})"
    )
    for label, (t, m) in zip(scen, res, strict=False):
        print(
            f"fmpy, HSVControlSurfaceNative, {label:48s}: {t * 1e6:7.2f} us/step, "
            f"ratio {t / t_triv:6.2f} "
            f"(medians {m / m_triv:.2f})"
        )
    print(
        f"C driver (tests/native_driver.c, env -i): moving {drv['moving']:.2f} us/step, "
        f"constant {drv['constant']:.2f} us/step; moving with an exact expm per step instead of "
        f"the Taylor action: {drv['moving_expm']:.2f} us/step"
    )
    print(
        f"({args.steps} steps of h = {h} s, config {args.config}, 9 inputs set and 1 output "
        f"read per step)"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
