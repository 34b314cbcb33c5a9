"""Thesis Fig. 15 with the FMU: tip displacement of the square and the tapered swept plate.

    python examples/thesis_fig15.py [--out out/fig15] [--fmu models/HSVControlSurface.fmu]
                                    [--step 1e-3]

Mach 12 at 85,000 ft for 20 s, rigid pitch/plunge manoeuvre with consistent
derivatives (hsvcs.analysis.manoeuvre.thesis_fig15: alpha = 2 deg sin(2 pi 0.5 t),
h = 0.5 m sin(2 pi 0.25 t)) and a heating ramp of T_ref from 0 to 300 degF
(166.67 K), profile tau = 1.35 (2 eta - 1)^2; the square plate
(shipped configuration ``square``) against ``taper_075_sweep_5``, each through
the FMU with fmpy (its ``config`` parameter selects the plate). Run from the
checkout root, it builds the FMU with build_fmu.py if it is missing. Writes
fig15_tip_displacement.csv and .png to --out and prints the observations. The
simulation lives in hsvcs.analysis.fig15 (also the Fig. 15 step of ``hsvcs study thesis``).
"""

from __future__ import annotations

import argparse
import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # small matrices: BLAS threads only cost

from hsvcs.analysis import fig15


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--out", default="out/fig15", help="output folder (default out/fig15)")
    ap.add_argument("--fmu", default=str(fig15.DEFAULT_FMU), help="FMU (built here if missing)")
    ap.add_argument(
        "--step",
        type=float,
        default=None,
        help="communication step [s] (default: the FMU's DefaultExperiment step)",
    )
    args = ap.parse_args(argv)
    result = fig15.run(fmu=args.fmu, step=args.step)
    for path in fig15.write(result, args.out):
        print(f"wrote {path}")
    print("\n".join(fig15.describe(result)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
