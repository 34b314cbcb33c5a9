"""What every ``hsvcs`` subcommand shares: the one-line-error parser, the options that
name a configuration, a model, an altitude, a Mach search and temperatures, and their
values with the defaults applied (SI: metres, kelvin)."""

from __future__ import annotations

import argparse
from typing import Any, NoReturn

from ..model.config import SurfaceConfig, load_config, shipped_configs
from ..model.limits import (
    ALTITUDE,
    DELTA_T,
    MACH_MAX_SEARCH,
    N_MODES,
    TERMS,
    InputError,
    Range,
)

T_MAX = Range(0.0, None, lo_open=True, unit="K")
"""--t-max: the top of a temperature range [K]."""
N_POINTS = Range(2, None, integer=True)
"""Counts of grid points (--n-temps, --n-mach)."""
BRANCHES = Range(0, None, integer=True, why="0 = all")
"""--branches."""

MACH_HELP = "free-stream Mach number (>= 1; piston theory is valid from about 2-3)"


class Parser(argparse.ArgumentParser):
    """argparse with one-line errors (no usage block): ``hsvcs CMD: error: ...``."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message}\n")


def add_config(p: argparse.ArgumentParser, terms: bool = True) -> None:
    p.add_argument(
        "config",
        help="model configuration: a shipped name ("
        + ", ".join(shipped_configs())
        + ") or a TOML file",
    )
    if terms:
        p.add_argument(
            "--terms",
            type=TERMS.argtype(),
            default=None,
            metavar="N",
            help="polynomial terms per direction of the deflection and stress-function "
            "bases (default from the config: 5, i.e. 25 terms each)",
        )


def add_n_modes(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--n-modes",
        type=N_MODES.argtype(),
        default=None,
        metavar="N",
        help="retained cold modes (default from the config: 15; 0 = full Ritz basis)",
    )


def add_altitude(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--altitude",
        type=ALTITUDE.argtype(),
        default=None,
        metavar="METRES",
        help="geometric altitude [m] of the standard atmosphere, in "
        f"{ALTITUDE.text()} (default 25908 m = 85,000 ft)",
    )


def add_mach_max(p: argparse.ArgumentParser, extra: str = "") -> None:
    p.add_argument(
        "--mach-max",
        type=MACH_MAX_SEARCH.argtype(),
        default=None,
        metavar="M",
        help=f"upper end of the Mach search, in {MACH_MAX_SEARCH.text()} (default 100{extra})",
    )


def add_t_refs(p: argparse.ArgumentParser, what: str = "one or more") -> None:
    p.add_argument(
        "--t-ref",
        type=DELTA_T.argtype(),
        nargs="+",
        action="extend",
        metavar="KELVIN",
        help=f"temperature rise T_ref [K] of the heating profile, {what} (default 0)",
    )


def load_cli_config(args: argparse.Namespace) -> SurfaceConfig:
    """The configuration named on the command line, with --terms applied (validated)."""
    from ..model.surface import with_terms

    cfg = load_config(args.config)
    if getattr(args, "terms", None) is not None:
        cfg = with_terms(cfg, args.terms).with_overrides()
    return cfg


def cli_model(args: argparse.Namespace) -> Any:
    from ..model.system import load_model

    n_modes = getattr(args, "n_modes", None)
    cfg = load_cli_config(args)
    if n_modes is not None and n_modes > cfg.discretization.terms**2:
        raise InputError(
            f"--n-modes = {n_modes} is outside the allowed range [0, "
            f"{cfg.discretization.terms**2}] (terms^2 of the configuration)"
        )
    return load_model(cfg, n_modes=n_modes)


def altitude_of(args: argparse.Namespace) -> float:
    from ..model.atmosphere import THESIS_ALTITUDE_M

    return THESIS_ALTITUDE_M if args.altitude is None else args.altitude


def mach_max_of(args: argparse.Namespace) -> float:
    from ..analysis.boundary import MACH_MAX

    return MACH_MAX if args.mach_max is None else args.mach_max


def fmt(v: float | None, spec: str = ".4f") -> str:
    return "-" if v is None else format(v, spec)
