"""The ``hsvcs`` command.  SI everywhere; temperatures are T_ref differences in K."""
from __future__ import annotations

import argparse
import json
import sys
from typing import Callable, Sequence

import numpy as np

from .config import ConfigError, load_config
from .surface import build_surface, with_terms
from .structure import frequencies_hz

Command = Callable[[argparse.Namespace], int]


def _add_model_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("config", help="model configuration (TOML), e.g. models/square.toml")
    p.add_argument("--terms", type=int, default=None,
                   help="polynomial terms per direction of the deflection and stress-function "
                        "bases (default from the config: 5, i.e. 25 terms each)")


def load_cli_config(args: argparse.Namespace):
    """The configuration named on the command line, with --terms applied."""
    cfg = load_config(args.config)
    if getattr(args, "terms", None) is not None:
        cfg = with_terms(cfg, args.terms)
        cfg.with_overrides()  # validate
    return cfg


def cmd_modes(args: argparse.Namespace) -> int:
    """Natural frequencies of the (heated) plate in vacuum, mass, area, buckling T_ref."""
    cfg = load_cli_config(args)
    s = build_surface(cfg)
    f = frequencies_hz(s.ritz.K + args.delta_t * s.ritz.KT1, s.ritz.M)
    n = args.count
    tb = s.buckling_delta_t
    out = {"frequencies_hz": [float(v) for v in f[:n]], "mass_kg": s.mass_kg,
           "area_m2": s.area_m2, "buckling_delta_t_k": tb}
    if args.json:
        print(json.dumps(out))
        return 0
    print(f"{cfg.name}: taper {cfg.planform.taper:g}, sweep {np.degrees(cfg.planform.sweep):g} deg "
          f"(chord fraction {cfg.planform.sweep_reference:g}), {cfg.discretization.terms**2} Ritz terms")
    print(f"mass {s.mass_kg:.2f} kg, area {s.area_m2:.4f} m^2, delta_T = {args.delta_t:g} K "
          f"({cfg.heating.profile} profile, amplitude {cfg.heating.amplitude:g})")
    print("buckling delta_T: " + ("none (profile cannot buckle the plate)" if tb is None
                                  else f"{tb:.2f} K"))
    for k, v in enumerate(f[:n], 1):
        flag = "  (unstable: buckled)" if v < 0 else ""
        print(f"  mode {k:2d}: {v:10.3f} Hz{flag}")
    return 0


def cmd_plot_modes(args: argparse.Namespace) -> int:
    """Mode shapes of the cold and heated plate as a PNG."""
    from .plots import plot_modes

    cfg = load_cli_config(args)
    temps = args.delta_t or [0.0]
    out = plot_modes(build_surface(cfg), args.out, temps, args.count)
    print(f"wrote {out}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="hsvcs", description="Aerothermoelastic model of a hypersonic control surface")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("modes", help="natural frequencies, mass, area, buckling temperature")
    _add_model_args(p)
    p.add_argument("--delta-t", type=float, default=0.0, metavar="KELVIN",
                   help="temperature rise T_ref [K] of the heating profile (default 0)")
    p.add_argument("--count", type=int, default=5, help="number of frequencies (default 5)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=cmd_modes)
    p = sub.add_parser("plot", help="figures: mode shapes")
    psub = p.add_subparsers(dest="figure", required=True)
    p = psub.add_parser("modes", help="mode shapes of the cold and heated plate (PNG)")
    _add_model_args(p)
    p.add_argument("--delta-t", type=float, action="append", metavar="KELVIN",
                   help="T_ref [K]; repeat for one row per temperature (default 0)")
    p.add_argument("--count", type=int, default=4, help="number of modes (default 4)")
    p.add_argument("--out", default="modes.png", help="output PNG (default modes.png)")
    p.set_defaults(func=cmd_plot_modes)
    for register in _EXTENSIONS:
        register(sub)
    return parser


# Other modules add sub-commands here: each entry is register(subparsers).
_EXTENSIONS: list[Callable[[argparse._SubParsersAction], None]] = []


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except (ConfigError, ValueError, FileNotFoundError) as exc:
        print(f"hsvcs: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
