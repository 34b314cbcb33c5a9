"""What every ``hsvcs`` subcommand shares: the one-line-error parser, the options that
name a configuration, a model, an altitude, a Mach search and temperatures, and their
values with the defaults applied (SI: metres, kelvin)."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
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


def _n_modes_type(text: str) -> int | str:
    """--n-modes: an integer in N_MODES, or 'auto'."""
    return "auto" if text.strip().lower() == "auto" else N_MODES.argtype()(text)


def add_n_modes(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--n-modes",
        type=_n_modes_type,
        default=None,
        metavar="N",
        help="retained cold modes, or 'auto' (those converged to 0.5 %% at terms + 2; the "
        "default of a file that does not set n_modes; the thesis configurations keep 15); "
        "0 = full Ritz basis",
    )
    add_aero(p)


def add_aero(p: argparse.ArgumentParser) -> None:
    """--aero classical|local (replaces ``[aerodynamics] theory``) and --alpha [rad], the mean
    incidence of local piston theory's edge flow (docs/model.md, "Local piston theory")."""
    from ..model.config import THEORIES
    from ..model.limits import ALPHA

    p.add_argument(
        "--aero",
        choices=THEORIES,
        default=None,
        help="aerodynamic theory: 'classical' piston theory about the free stream (the thesis) "
        "or 'local' piston theory about each face's shock-expansion flow (default: the "
        "config's [aerodynamics] theory, 'classical' in the shipped thesis configs, 'local' "
        "in a config that does not say)",
    )
    p.add_argument(
        "--alpha",
        type=ALPHA.argtype(),
        default=None,
        metavar="RAD",
        help=f"mean angle of attack [rad], nose up, in {ALPHA.text()}, of the edge flow of "
        "--aero local (default 0; the classical theory does not depend on it)",
    )


def add_damping(p: argparse.ArgumentParser) -> None:
    """--damping-ratio: the modal damping ratio zeta of every retained mode (replaces the
    configuration's ``[damping] zeta``)."""
    from ..model.config import DAMPING_RATIO

    p.add_argument(
        "--damping-ratio",
        type=DAMPING_RATIO.argtype(),
        default=None,
        metavar="ZETA",
        help="structural (modal) damping ratio zeta of every retained mode, in "
        f"{DAMPING_RATIO.text()}; NASTRAN's g = 2 zeta (default from the config: "
        "[damping] zeta, 0 in the thesis configurations)",
    )


def aero_text(model: Any) -> str:
    """``piston order 2`` (classical) or ``local piston theory at alpha = 0 rad``."""
    if model.theory == "local":
        return f"local piston theory at alpha = {model.alpha:g} rad"
    return f"piston order {model.config.discretization.piston_order}"


def damping_line(cfg: SurfaceConfig) -> str:
    """``structural damping: zeta = 0 (as the thesis: no structural damping)``, printed next
    to every result."""
    return f"structural damping: {cfg.damping.describe()}"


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


REMOVED_IN = "0.3"
"""The hsvcs version that drops the old spellings of renamed options."""


class _OldSpelling(argparse.Action):
    """A renamed option's spelling of the last release: same meaning as ``new``, hidden
    from --help, and one warning line on stderr naming the new spelling."""

    def __init__(
        self, option_strings: Sequence[str], dest: str, new: str = "", extend: bool = False, **kw
    ) -> None:
        super().__init__(option_strings, dest, **kw)
        self.new, self.extend = new, extend

    def __call__(
        self,
        parser: argparse.ArgumentParser,
        namespace: argparse.Namespace,
        values: Any,
        option_string: str | None = None,
    ) -> None:
        warned: set[str] = namespace.__dict__.setdefault("_old_spellings_warned", set())
        if option_string not in warned:  # once per command, however often it is given
            warned.add(str(option_string))
            print(
                f"{parser.prog}: warning: {option_string} is deprecated and will be removed "
                f"in hsvcs {REMOVED_IN}; use {self.new}",
                file=sys.stderr,
            )
        if self.extend:
            values = [*(getattr(namespace, self.dest, None) or []), *values]
        setattr(namespace, self.dest, values)


def add_old_spelling(p: argparse.ArgumentParser, action: argparse.Action, old: str) -> None:
    """Accept ``old`` (the last release's name of ``action``'s option) with its meaning."""
    assert action.type is not None
    p.add_argument(
        old,
        dest=action.dest,
        type=action.type,
        nargs=action.nargs,
        metavar=action.metavar,
        default=argparse.SUPPRESS,
        help=argparse.SUPPRESS,
        action=_OldSpelling,
        new=action.option_strings[0],
        extend=isinstance(action, argparse._ExtendAction),
    )


def add_t_ref(
    p: argparse.ArgumentParser, help: str, several: bool = False, default: float | None = None
) -> None:
    """--t-ref [K] (``several``: one or more values, extended), and its 0.1 spelling
    --delta-t (deprecated)."""
    extra: dict[str, Any] = {"nargs": "+", "action": "extend"} if several else {}
    action = p.add_argument(
        "--t-ref", type=DELTA_T.argtype(), default=default, metavar="KELVIN", help=help, **extra
    )
    add_old_spelling(p, action, "--delta-t")


def add_t_refs(p: argparse.ArgumentParser, what: str = "one or more") -> None:
    add_t_ref(
        p, f"temperature rise T_ref [K] of the heating profile, {what} (default 0)", several=True
    )


def load_cli_config(args: argparse.Namespace) -> SurfaceConfig:
    """The configuration named on the command line, with --terms applied (validated)."""
    from ..model.surface import with_terms

    cfg = load_config(args.config)
    if getattr(args, "terms", None) is not None:
        cfg = with_terms(cfg, args.terms).with_overrides()
    if getattr(args, "damping_ratio", None) is not None:
        cfg = cfg.with_overrides(zeta=args.damping_ratio)
    if getattr(args, "aero", None) is not None:
        cfg = cfg.with_overrides(theory=args.aero)
    return cfg


def cli_model(args: argparse.Namespace) -> Any:
    from ..model.system import load_model

    n_modes = getattr(args, "n_modes", None)
    cfg = load_cli_config(args)
    if isinstance(n_modes, int) and n_modes > cfg.discretization.terms**2:
        raise InputError(
            f"--n-modes = {n_modes} is outside the allowed range [0, "
            f"{cfg.discretization.terms**2}] (terms^2 of the configuration)"
        )
    model = load_model(cfg, n_modes=n_modes)
    alpha = getattr(args, "alpha", None)
    return model if alpha is None else model.at_incidence(alpha)


def altitude_of(args: argparse.Namespace) -> float:
    from ..model.atmosphere import THESIS_ALTITUDE_M

    return THESIS_ALTITUDE_M if args.altitude is None else args.altitude


def mach_max_of(args: argparse.Namespace) -> float:
    from ..analysis.boundary import MACH_MAX

    return MACH_MAX if args.mach_max is None else args.mach_max


def smallest_margin(res: Any, what: str = "") -> str:
    """The trajectory's smallest flutter margin in words that do not read as if the plate
    fluttered: where it is, and the instability it is the distance to (``res``: a
    :class:`hsvcs.analysis.boundary.TrajectoryMargin`)."""
    import math

    import numpy as np

    i = int(np.argmin(res.margin))
    kind, mf = res.kind[i], float(res.mach_flutter[i])
    if kind == "buckled":
        nearest = "the plate is buckled there: unstable at any Mach"
    elif not math.isfinite(mf):
        nearest = f"no instability up to the search's Mach {res.mach_max:g}"
    else:
        nearest = f"the nearest instability there is {kind} at Mach {mf:.4g}"
    return (
        f"smallest flutter margin {res.margin[i]:.4g} (M_flutter / M - 1){what} at "
        f"t = {res.time_s[i]:g} s, Mach {res.mach[i]:g}; {nearest}"
    )


def fmt(v: float | None, spec: str = ".4f") -> str:
    return "-" if v is None else format(v, spec)
