"""Step cost of the native HSVControlSurfaceNative FMU, against a trivial native FMU.

    python benchmarks/native_step.py [--steps 20000] [--config square] [--callgrind]

Builds, in a temporary directory, the native HSVControlSurface FMU (one
configuration) and a trivial native FMU (1 input, 1 output, y = u) on the same
generated FMI layer, then in fmpy runs FMU2Slave loops side by side (setReal
of the inputs, doStep(h = 1e-3 s), getReal of one output; interleaved chunks,
the fastest chunk counts; the medians are printed too) and prints the ratios of the
step times:

- moving: the ascent (hsvcs.analysis.manoeuvre.ascent), Mach, q_inf, a_inf and delta_T
  change every step (Taylor series of the action of the step on the state);
- constant: the Fig. 15 pitch/plunge manoeuvre at a constant flight condition
  and delta_T = 100 K (a cached step matrix: one small matrix-vector product);
- constant flight condition with the Fig. 15 heating ramp (delta_T changes
  every step at a held condition: quintic interpolation of cached exact step
  matrices on the T grid, a few small products per step);
- the same with aero_theory = 'local': alpha moves every step and enters A (the edge
  flow), so the condition moves too (the Taylor action, as in the moving row);
- aerodynamic mode, moving: the ascent with heating = 'aerodynamic' (the computed
  field: a ROS2 step of the 400 cells, the edge flow, Eckert heating and radiation at the
  step's condition, and the field's KT, every thermal_step), at the FMU's default
  thermal_step (0.01 s, the start value in modelDescription.xml; issue 21's target row,
  as benchmarks/fmu_step.py runs it: <= 3x the trivial native FMU) and at 0.1 s.

Then compiles tests/native_driver.c and reports the absolute step time in that
C host (no Python), moving, constant and aerodynamic (both thermal steps), and, for
comparison, moving with the FMU's sources compiled with -DTAYLOR_MAX_SUBSTEPS=0 (one
exact matrix exponential per step for the moving condition instead of the Taylor
action). With --callgrind (valgrind installed) also the instructions per step of the
C host's scenarios (callgrind; (I(3000 steps) - I(1000 steps)) / 2000): a count that a
loaded machine does not change, for comparing builds of the C code.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import re
import shutil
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
#: issue 21's target for the aerodynamic mode, moving, as a ratio to the trivial native FMU
TARGET = 3.0
#: the C host's scenarios: label, driver mode, thermal_step [s] (None: prescribed heating)
DRIVER_CASES = (
    ("moving", "moving", None),
    ("constant", "constant", None),
    ("aero", "aero", 0.01),
    ("aero_0.1", "aero", 0.1),
)


def rows(man, steps: int, h: float) -> list[list[float]]:
    s = man.inputs([k * h for k in range(steps)])
    return [list(r) for r in zip(*(s[n].tolist() for n in SIGNALS), strict=False)]


def default_thermal_step(fmu: Path) -> float:
    """The start value of the FMU's thermal_step parameter [s]."""
    md = read_model_description(str(fmu))
    return float(next(v.start for v in md.modelVariables if v.name == "thermal_step"))


class Driver:
    """tests/native_driver.c compiled, with the FMU's library and value references."""

    def __init__(self, tmp: Path, fmu: Path) -> None:
        self.exe = compile_c(
            [ROOT / "tests" / "native_driver.c"],
            tmp / "native_driver",
            flags=("-D_POSIX_C_SOURCE=200809L",),
            libs=("-ldl", "-lm"),
        )
        self.dir = Path(extract(str(fmu), str(tmp / "x")))
        md = read_model_description(str(fmu))
        self.guid = md.guid
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.lib = self.dir / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"

    def args(self, so: Path, steps: int, mode: str, thermal_step: float | None) -> list[str]:
        outs = ("tip_displacement", "lift", "pivot_moment", "q_modal[1]", "config")
        a = [str(self.exe), str(so), self.guid, str(steps), mode, *(str(self.vr[k]) for k in outs)]
        if thermal_step is not None:  # the default configuration, heating = 'aerodynamic'
            a += ["", str(self.vr["heating"]), "aerodynamic"]
            a += [str(self.vr["thermal_step"]), repr(thermal_step)]
        return a

    def us_per_step(self, so: Path, steps: int, mode: str, thermal_step: float | None) -> float:
        """The fastest of three runs [us per step]."""
        best = math.inf
        for _ in range(3):
            r = subprocess.run(
                ["env", "-i", *self.args(so, steps, mode, thermal_step)],
                check=True,
                capture_output=True,
                text=True,
            )
            best = min(best, float(r.stdout.split()[-1]))
        return best

    def instructions_per_step(self, mode: str, thermal_step: float | None) -> float:
        """callgrind's instruction count per step: (I(3000) - I(1000)) / 2000."""
        counts = []
        for steps in (1000, 3000):
            r = subprocess.run(
                [
                    "valgrind",
                    "--tool=callgrind",
                    "--callgrind-out-file=/dev/null",
                    *self.args(self.lib, steps, mode, thermal_step),
                ],
                check=True,
                capture_output=True,
                text=True,
            )
            m = re.search(r"refs:\s+([\d,]+)", r.stderr)
            if m is None:
                raise RuntimeError(f"no instruction count in valgrind's output: {r.stderr[-500:]}")
            counts.append(int(m.group(1).replace(",", "")))
        return (counts[1] - counts[0]) / 2000


def c_driver(tmp: Path, fmu: Path, steps: int, callgrind: bool) -> dict[str, float]:
    """us per step of tests/native_driver.c (DRIVER_CASES and moving_expm), and with
    ``callgrind`` the instructions per step of DRIVER_CASES (keys 'ir_<label>')."""
    drv = Driver(tmp, fmu)
    # the same sources with exact matrix exponentials for the moving condition
    lib_expm = tmp / "expm_variant.so"
    src = drv.dir / "sources"
    compile_c(
        [src / f for f in SOURCE_FILES],
        lib_expm,
        flags=("-O3", "-DNDEBUG", "-shared", "-fPIC", "-DTAYLOR_MAX_SUBSTEPS=0", f"-I{src}"),
        libs=("-lm",),
    )
    out = {label: drv.us_per_step(drv.lib, steps, mode, ts) for label, mode, ts in DRIVER_CASES}
    out["moving_expm"] = drv.us_per_step(lib_expm, steps, "moving", None)
    if callgrind:
        for label, mode, ts in DRIVER_CASES:
            out[f"ir_{label}"] = drv.instructions_per_step(mode, ts)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--steps", type=int, default=20000)
    ap.add_argument("--chunk", type=int, default=1000)
    ap.add_argument("--config", default="square")
    ap.add_argument(
        "--callgrind",
        action="store_true",
        help="also count the C host's instructions per step with valgrind --tool=callgrind",
    )
    args = ap.parse_args(argv)
    if args.callgrind and shutil.which("valgrind") is None:
        ap.error("--callgrind needs valgrind on PATH (Debian/Ubuntu: apt-get install valgrind)")
    h = 1e-3
    with tempfile.TemporaryDirectory(prefix="native_bench_") as tmp:
        tmp = Path(tmp)
        t0 = time.perf_counter()
        from hsvcs.build import data_dir, default_n_modes

        fmu = build_native(tmp, [args.config], data_dir(), default_n_modes())
        triv = build_trivial(tmp / "Trivial.fmu")
        print(f"built both native FMUs in {time.perf_counter() - t0:.1f} s")
        ts_default = default_thermal_step(fmu)
        tf, tv = open_fmu(triv, "trivial")
        cases = [(tf, [tv["u"]], [[math.sin(k * h)] for k in range(args.steps)], [tv["y"]])]
        # the aerodynamic mode ignores delta_T: held at 0 (no warning)
        aero = dataclasses.replace(ascent(), t_ref_end=0.0)
        scen: dict[str, tuple] = {
            "moving (ascent, all inputs every step)": (ascent(), {}),
            "constant condition (manoeuvre, delta_T = 100 K)": (
                dataclasses.replace(thesis_fig15(), t_ref_start=100.0, t_ref_end=100.0),
                {},
            ),
            "constant condition + heating ramp (Fig. 15)": (thesis_fig15(), {}),
            "the same, aero_theory = 'local' (alpha moves)": (
                thesis_fig15(),
                {"aero_theory": "local"},
            ),
            f"aerodynamic, moving, thermal_step = {ts_default:g} s (default)": (
                aero,
                {"heating": "aerodynamic"},
            ),
            "aerodynamic, moving, thermal_step = 0.1 s": (
                aero,
                {"heating": "aerodynamic", "thermal_step": 0.1},
            ),
        }
        insts = []
        for label, (man, extra) in scen.items():
            f, v = open_fmu(fmu, label.split()[0], {"config": args.config, **extra})
            insts.append(f)
            cases.append(
                (f, [v[n] for n in SIGNALS], rows(man, args.steps, h), [v["tip_displacement"]])
            )
        (t_triv, m_triv), *res = interleaved(cases, h, args.chunk)
        for f in [tf] + insts:
            f.terminate()
            f.freeInstance()
        drv = c_driver(tmp, fmu, 20000, args.callgrind)
    print(
        f"fmpy, trivial native FMU (1 input, 1 output): {t_triv * 1e6:6.2f} us/step "
        f"(median {m_triv * 1e6:.2f})"
    )
    ratios = {}
    for label, (t, m) in zip(scen, res, strict=False):
        ratios[label] = (t / t_triv, m / m_triv)
        print(
            f"fmpy, HSVControlSurfaceNative, {label:48s}: {t * 1e6:7.2f} us/step, "
            f"ratio {t / t_triv:6.2f} (medians {m / m_triv:.2f})"
        )
    target = next(k for k in scen if k.endswith("(default)"))
    fast, med = ratios[target]
    print(
        f"issue 21 target (aerodynamic mode, moving, default thermal_step = {ts_default:g} s, "
        f"<= {TARGET:g}x the trivial native FMU): fastest chunks {fast:.2f}x, medians "
        f"{med:.2f}x: {'met' if fast <= TARGET else 'NOT met'}"
    )
    print(
        f"C driver (tests/native_driver.c, env -i): moving {drv['moving']:.2f} us/step, "
        f"constant {drv['constant']:.2f} us/step, aerodynamic moving {drv['aero']:.2f} us/step "
        f"(thermal_step 0.01 s) and {drv['aero_0.1']:.2f} us/step (0.1 s); moving with an "
        f"exact expm per step instead of the Taylor action: {drv['moving_expm']:.2f} us/step"
    )
    if args.callgrind:
        print(
            "C driver instructions per step (callgrind): "
            + ", ".join(f"{label} {drv['ir_' + label]:.0f}" for label, _, _ in DRIVER_CASES)
        )
    print(
        f"({args.steps} steps of h = {h} s, config {args.config}, 9 inputs set and 1 output "
        f"read per step)"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
