"""``hsvcs heating`` and ``hsvcs margin --heating aerodynamic`` (docs/model.md §13).

Both integrate the chordwise temperature field computed from the flight along a
trajectory CSV (read as ``hsvcs margin`` reads it: ``time_s``, ``mach``,
``altitude_m``, plus an optional ``alpha_rad``; ``t_ref_k`` is not used) and
evaluate the heated plate's flutter margin at every row. Registered on the
``hsvcs`` parser by :func:`add_subcommands`.
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

import numpy as np

from ..analysis.trajectory import COLUMN_RANGES
from ..model.heating import DEFAULT_CELLS, MAX_SUBSTEP
from ..model.limits import ALPHA, Range

__all__ = [
    "add_subcommands",
    "HEATING_COLUMNS",
    "station_columns",
    "write_heating",
    "heating_figure",
    "add_runtime",
]

STATIONS = Range(2, None, integer=True, why="both edges are stations")
"""--stations: chord stations of the OUT.csv (both edges included)."""
CELLS = Range(2, None, integer=True)
"""--cells: chordwise finite volumes."""
MAX_STEP = Range(0.0, None, lo_open=True, unit="s")
"""--max-step: largest thermal time step [s]."""

HEATING_COLUMNS = (
    "time_s",
    "t_wall_max_k",
    "t_wall_mean_k",
    "t_leading_edge_k",
    "t_ref_equivalent_k",
    "buckled",
    "flutter_mach",
    "margin",
)
"""Leading columns of the ``hsvcs heating`` OUT.csv (then :func:`station_columns`)."""

REQUIRED = {c: COLUMN_RANGES[c] for c in ("time_s", "mach", "altitude_m")}
OPTIONAL = {"alpha_rad": ALPHA}

HEATING_EPILOG = """\
The trajectory CSV has a header row with at least the columns
  time_s      time [s] (non-decreasing)
  mach        free-stream Mach number (>= 1)
  altitude_m  geometric altitude [m] of the standard atmosphere
and optionally
  alpha_rad   rigid pitch angle [rad], nose up (default 0)
(t_ref_k and other columns are ignored), e.g. examples/trajectory_ascent.csv.
The field starts uniform at [thermal] initial_wall_temperature at the first row and
the condition varies linearly between rows. OUT.csv: time_s, t_wall_max_k,
t_wall_mean_k, t_leading_edge_k, t_ref_equivalent_k (projection of the field on
the configured prescribed profile), buckled (0/1), flutter_mach (0 where buckled,
nan where stable up to the search's top), margin = flutter_mach / mach - 1, then
t_wall_eta_<eta>_k at the chord stations."""


def station_columns(n: int) -> tuple[np.ndarray, list[str]]:
    """The ``n`` evenly spaced chord stations (both edges) and their column names."""
    eta = np.linspace(0.0, 1.0, n)
    return eta, [f"t_wall_eta_{e:.6g}_k" for e in eta]


def _history(args: argparse.Namespace):
    from ..analysis.heating_history import heating_history
    from ..analysis.trajectory import read_columns
    from ..model.coupling import ThermalCoupling
    from .common import cli_model, mach_max_of

    model = cli_model(args)
    tr = read_columns(args.trajectory, REQUIRED, OPTIONAL)
    from ..analysis.boundary import check_times
    from .runtime import integrator

    check_times("time_s", tr["time_s"])  # a bad file is refused before any runtime build
    coupling = ThermalCoupling.of(model, n_cells=args.cells)
    of = integrator(args.runtime)
    return coupling, heating_history(
        coupling,
        tr["time_s"],
        tr["mach"],
        tr["altitude_m"],
        tr.get("alpha_rad"),
        max_substep=args.max_step,
        mach_max=mach_max_of(args),
        advance=None if of is None else of(coupling),
    )


def write_heating(coupling, history, path: str | Path, stations: int = 11) -> Path:
    """Write :data:`HEATING_COLUMNS` and the station temperatures to ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    eta, names = station_columns(stations)
    h = history
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow([*HEATING_COLUMNS, *names])
        for i in range(h.time_s.size):
            o = {k: v[i] for k, v in h.outputs.items()}
            w.writerow(
                [
                    f"{h.time_s[i]:.10g}",
                    *(f"{o[k]:.8g}" for k in HEATING_COLUMNS[1:5]),
                    int(h.buckled[i]),
                    f"{h.flutter_mach[i]:.8g}",
                    f"{h.margin[i]:.8g}",
                    *(f"{v:.8g}" for v in coupling.thermal.at_eta(h.fields[i], eta)),
                ]
            )
    return path


def heating_figure(coupling, history, title: str = ""):
    """Figure: the wall temperature [K] against chord fraction at six times, and against
    time at five chord stations and its chord mean."""
    from ..analysis.plots import new_figure, suptitle

    h, th = history, coupling.thermal
    fig = new_figure((11.0, 4.4), layout="constrained")
    ax1, ax2 = fig.subplots(1, 2)
    eta = np.linspace(0.0, 1.0, 201)
    for i in np.unique(np.linspace(0, h.time_s.size - 1, 6).round().astype(int)):
        ax1.plot(eta, th.at_eta(h.fields[i], eta), label=f"t = {h.time_s[i]:g} s")
    ax1.set(xlabel="chord fraction eta [-]", ylabel="wall temperature [K]")
    ax1.legend(fontsize=8)
    for e in (0.0, 0.25, 0.5, 0.75, 1.0):
        ax2.plot(h.time_s, [th.at_eta(f, np.array([e]))[0] for f in h.fields], label=f"eta = {e:g}")
    ax2.plot(h.time_s, h.outputs["t_wall_mean_k"], "k--", label="chord mean")
    ax2.set(xlabel="time [s]", ylabel="wall temperature [K]")
    ax2.legend(fontsize=8)
    for ax in (ax1, ax2):
        ax.grid(True, alpha=0.3)
    suptitle(fig, title or f"{coupling.model.config.name}: computed aerodynamic heating", 12)
    return fig


def cmd_heating(args: argparse.Namespace) -> int:
    """Computed heating along a trajectory: temperatures, buckling, flutter margin."""
    coupling, h = _history(args)
    write_heating(coupling, h, args.out, args.stations)
    if args.plot:
        from ..analysis.plots import save

        save(heating_figure(coupling, h), args.plot)
        print(f"wrote {args.plot}")
    hot = h.outputs["t_wall_max_k"]
    i = int(np.argmax(hot))
    print(
        f"wrote {args.out}: {h.time_s.size} rows, hottest wall {hot[i]:.1f} K at "
        f"t = {h.time_s[i]:g} s, mean {h.outputs['t_wall_mean_k'][-1]:.1f} K at the end"
    )
    _print_stability(h)
    return 0


def _print_stability(h) -> None:
    bad = np.flatnonzero(h.margin < 0)
    if not bad.size:
        print("stable along the trajectory")
        return
    j = int(bad[0])
    what = "buckled" if h.buckled[j] else h.kind[j]
    print(f"unstable ({what}) from t = {h.time_s[j]:g} s")


def cmd_margin(args: argparse.Namespace, prescribed) -> int:
    """``hsvcs margin``: the prescribed command, or with ``--heating aerodynamic`` the
    margin of the computed field (its t_ref_k column: t_ref_equivalent)."""
    if args.heating == "prescribed":
        return int(prescribed(args))
    from ..analysis.boundary import TrajectoryMargin
    from ..analysis.trajectory import write_margin

    _, h = _history(args)
    res = TrajectoryMargin(
        h.time_s,
        h.mach,
        h.altitude_m,
        h.outputs["t_ref_equivalent_k"],
        h.kind,
        h.flutter_mach,
        h.frequency_hz,
        h.margin,
        h.mach_max,
    )
    from .common import smallest_margin

    write_margin(res, args.out)
    summary = smallest_margin(res, " with aerodynamic heating")
    print(f"wrote {args.out}: {res.time_s.size} points, {summary}")
    _print_stability(h)
    return 0


def _add_thermal_options(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--cells",
        type=CELLS.argtype(),
        default=DEFAULT_CELLS,
        metavar="N",
        help=f"chordwise finite volumes of the temperature field (default {DEFAULT_CELLS})",
    )
    p.add_argument(
        "--max-step",
        type=MAX_STEP.argtype(),
        default=MAX_SUBSTEP,
        metavar="SECONDS",
        help=f"largest thermal time step [s] (default {MAX_SUBSTEP:g})",
    )
    add_runtime(p)


def add_runtime(p: argparse.ArgumentParser, default: str | None = "auto") -> None:
    """``--runtime`` (:data:`hsvcs.cli.runtime.RUNTIMES`) of the commands that step the field;
    ``default`` None where it applies to some sub-commands only (the command checks it)."""
    from .runtime import RUNTIMES

    p.add_argument(
        "--runtime",
        choices=RUNTIMES,
        default=default,
        help="auto (default): the compiled thermal step (built once into the user cache, "
        "about 7 s on first use; HSVCS_FMU_RUNTIME=python also forces Python), python: "
        "the Python reference",
    )


def add_subcommands(sub: argparse._SubParsersAction) -> None:
    """Register ``heating`` and add ``--heating`` to the existing ``margin`` sub-command."""
    from .common import add_config, add_mach_max, add_n_modes

    p = sub.add_parser(
        "heating",
        help="computed aerodynamic heating along a trajectory CSV: wall temperatures, "
        "buckling, flutter margin",
        description="Integrate the plate's chordwise temperature field from the flight "
        "(shock-expansion edge flow, Eckert heating, radiation, conduction; docs/model.md "
        "§13) along a trajectory and evaluate the heated plate at every row.",
        epilog=HEATING_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    add_config(p)
    p.add_argument("trajectory", help="input CSV (columns below)")
    p.add_argument("--out", required=True, help="output CSV")
    p.add_argument(
        "--stations",
        type=STATIONS.argtype(),
        default=11,
        metavar="N",
        help="evenly spaced chord stations written, both edges included (default 11)",
    )
    p.add_argument("--plot", metavar="PNG", help="also plot the temperature against chord and time")
    add_n_modes(p)
    add_mach_max(p, ", at least 1.5 x the largest Mach of the trajectory")
    _add_thermal_options(p)
    p.set_defaults(func=cmd_heating)

    margin = sub.choices["margin"]
    margin.add_argument(
        "--heating",
        choices=("prescribed", "aerodynamic"),
        default="prescribed",
        help="prescribed (default): T_ref from the t_ref_k column; aerodynamic: the field "
        "computed from the flight as in 'hsvcs heating' (t_ref_k is ignored and the "
        "output's t_ref_k is the field's t_ref_equivalent; optional alpha_rad column)",
    )
    _add_thermal_options(margin)
    prescribed = margin.get_default("func")
    margin.set_defaults(func=lambda args: cmd_margin(args, prescribed))
