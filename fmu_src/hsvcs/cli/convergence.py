"""Convergence you can see: ``hsvcs converge`` and the convergence marks and warning of
``flutter``, ``critical`` and ``margin`` (docs/model.md, "Convergence").

Every such result carries the relative change of its flutter Mach (or critical T_ref)
and frequency when the Ritz basis is refined by two terms
(:func:`hsvcs.model.system.refined_model`); it is *converged* below 1 % and 2 %
(:data:`hsvcs.analysis.boundary.MACH_RTOL`, :data:`~hsvcs.analysis.boundary.FREQUENCY_RTOL`).
Registered on the ``hsvcs`` parser by :func:`add_subcommands`.
"""

from __future__ import annotations

import argparse
import csv
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..model.limits import TERMS, TERMS_MAX, InputError
from .common import (
    add_altitude,
    add_config,
    add_damping,
    add_mach_max,
    add_t_refs,
    altitude_of,
    damping_line,
    load_cli_config,
    mach_max_of,
)

__all__ = [
    "add_subcommands",
    "convergence_mark",
    "warn_unconverged",
    "converge_table",
    "CONVERGE_COLUMNS",
    "outside_theory_text",
    "add_damping_options",
]

CONVERGE_COLUMNS = (
    "t_ref_k",
    "terms",
    "n_modes_setting",
    "n_modes",
    "kind",
    "instability",
    "mach",
    "frequency_hz",
    "dominant_modes",
)
"""Columns of the ``hsvcs converge`` CSV."""


class ConvergenceWarning(UserWarning):
    """A result changes by more than 1 % (value) or 2 % (frequency) under refinement."""


def _pct(x: float) -> str:
    return "inf" if not np.isfinite(x) else f"{100 * x:.2g} %"


def convergence_mark(result: Any) -> str:
    """The text mark of an unconverged result (empty when converged or not estimated):
    ``  (not converged: Mach +3.1 %, frequency 0.4 % at terms 7)``."""
    c = getattr(result, "convergence", None)
    if c is None or c.converged:
        return ""
    return (
        f"  (NOT CONVERGED: {_pct(c.value_change)} / {_pct(c.frequency_change)} "
        f"at terms {c.terms}, {c.n_modes} modes)"
    )


def warn_unconverged(results: Sequence[Any], cfg: Any, what: str = "flutter Mach") -> None:
    """One warning for all unconverged ``results`` (each with ``convergence``), naming the
    largest changes and the settings that converge them: a finer basis, checked with
    ``hsvcs converge``."""
    bad = [r for r in results if r.convergence is not None and not r.convergence.converged]
    if not bad:
        return
    dv = max(r.convergence.value_change for r in bad)
    df = max(r.convergence.frequency_change for r in bad)
    d = cfg.discretization
    terms = bad[0].convergence.terms
    nxt = min(terms + 2, TERMS_MAX)
    modes = "" if d.n_modes == "auto" else " and --n-modes auto"
    warnings.warn(
        ConvergenceWarning(
            f"{len(bad)} of {len(results)} results are not converged: the {what} changes by "
            f"up to {_pct(dv)} and the frequency by up to {_pct(df)} from terms {d.terms} to "
            f"{terms} (converged: below 1 % and 2 %); use --terms {terms}{modes} or more, "
            f"and see the table of hsvcs converge {cfg.name} (docs/model.md, 'Convergence'; "
            f"terms {nxt} is the next refinement)"
        ),
        stacklevel=2,
    )


def converge_table(
    cfg: Any,
    t_refs: Sequence[float],
    terms: Sequence[int],
    modes: Sequence[int | str],
    altitude_m: float,
    mach_max: float,
) -> list[dict]:
    """Flutter points over terms x retained-modes settings (rows of CONVERGE_COLUMNS)."""
    from ..analysis.boundary import flutter_boundary
    from ..model.surface import build_surface, with_terms
    from ..model.system import reduce

    rows = []
    for n in terms:
        surface = build_surface(with_terms(cfg, n).with_overrides())
        for setting in modes:
            if isinstance(setting, int) and setting > n * n:
                continue
            model = reduce(surface, setting)
            fb = flutter_boundary(model, list(t_refs), altitude_m, mach_max=mach_max)
            for p in fb.points:
                rows.append(
                    {
                        "t_ref_k": p.t_ref_k,
                        "terms": n,
                        "n_modes_setting": setting,
                        "n_modes": model.n,
                        "kind": p.kind,
                        "instability": p.instability,
                        "mach": p.mach,
                        "frequency_hz": p.frequency_hz,
                        "dominant_modes": ";".join(str(k + 1) for k in p.dominant_modes),
                    }
                )
    return rows


def cmd_converge(args: argparse.Namespace) -> int:
    """Flutter Mach and frequency over terms x modes (table and CSV)."""
    cfg = load_cli_config(args)
    n0 = cfg.discretization.terms
    top = args.terms_max if args.terms_max is not None else min(n0 + 4, TERMS_MAX)
    if top < n0:
        raise InputError(f"--terms-max = {top} must be at least the configuration's terms {n0}")
    terms = list(range(n0, top + 1))
    d = cfg.discretization.n_modes
    modes: list[int | str] = []
    for m in args.modes or [d, "auto", 0]:
        if m not in modes:
            modes.append(m)
    alt = altitude_of(args)
    t_refs = args.t_ref or [0.0]
    rows = converge_table(cfg, t_refs, terms, modes, alt, mach_max_of(args))
    out = Path(args.out or f"converge_{cfg.name}.csv")
    out.parent.mkdir(parents=True, exist_ok=True)
    with out.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(CONVERGE_COLUMNS))
        w.writeheader()
        for row in rows:
            w.writerow({k: ("" if v is None else v) for k, v in row.items()})
    print(f"{cfg.name}: altitude {alt:.0f} m, flutter Mach at frequency [Hz] over terms x modes")
    print(damping_line(cfg))
    label: dict[int | str, str] = {0: "full basis"}
    for t in t_refs:
        print(f"T_ref = {t:g} K")
        head = [f"{label.get(m, f'{m} modes') if m != 'auto' else 'auto':>26s}" for m in modes]
        print(f"{'terms':>5s} " + " ".join(head))
        for n in terms:
            cells = []
            for m in modes:
                r: dict | None = next(
                    (
                        x
                        for x in rows
                        if x["terms"] == n and x["n_modes_setting"] == m and x["t_ref_k"] == t
                    ),
                    None,
                )
                if r is None:
                    cells.append(f"{'-':>26s}")
                elif r["mach"] is None:
                    cells.append(f"{r['kind']:>26s}")
                else:
                    txt = f"{r['mach']:.2f} at {r['frequency_hz']:.4g} Hz ({r['n_modes']})"
                    cells.append(f"{txt:>26s}")
            print(f"{n:5d} " + " ".join(cells))
    print(f"wrote {out} ({len(rows)} rows); (n) = retained modes")
    return 0


def _modes_type(text: str) -> int | str:
    from ..model.limits import N_MODES

    return "auto" if text.strip().lower() == "auto" else N_MODES.argtype()(text)


def add_subcommands(sub: Any) -> None:
    """Register ``converge`` on the ``hsvcs`` subparsers, and --damping-ratio on the
    commands of DAMPED_COMMANDS."""
    add_damping_options(sub)
    p = sub.add_parser(
        "converge",
        help="flutter Mach and frequency over Ritz terms x retained modes (table + CSV)",
        description="The flutter Mach and frequency of each T_ref for terms from the "
        "configuration's to --terms-max and for the retained-modes settings of --modes "
        "(default: the configuration's, auto and the full basis), so convergence can be "
        "judged at a glance (docs/model.md, 'Convergence').",
    )
    add_config(p, terms=True)
    add_t_refs(p)
    p.add_argument(
        "--terms-max",
        type=TERMS.argtype(),
        default=None,
        metavar="N",
        help=f"largest terms per direction (default the configuration's + 4, at most {TERMS_MAX})",
    )
    p.add_argument(
        "--modes",
        type=_modes_type,
        nargs="+",
        default=None,
        metavar="N|auto",
        help="retained-modes settings (default: the configuration's, auto and 0 = full basis)",
    )
    add_damping(p)
    add_altitude(p)
    add_mach_max(p)
    p.add_argument("--out", default=None, help="output CSV (default converge_CONFIG.csv)")
    p.set_defaults(func=cmd_converge)


def outside_theory_text(point: Any) -> str:
    """The single-mode aerodynamic-damping instabilities below a flutter point, listed apart
    (empty if none): a line per branch with its Mach, frequency and mode."""
    rows = getattr(point, "outside_theory", ())
    if not rows:
        return ""
    w = point.negative_weight_mach
    head = (
        "\n      listed apart, outside piston theory's range (single-mode aerodynamic-damping "
        "instabilities"
        + (
            ""
            if w is None
            else f"; the piston-theory weight is negative behind mid-chord above Mach {w:.4g}"
        )
        + "):"
    )
    items = [
        f"\n        Mach {r.mach:.4f} at {r.frequency_hz:.4g} Hz, mode {r.classification.mode + 1}"
        for r in rows
    ]
    return head + "".join(items)


DAMPED_COMMANDS = ("flutter", "critical", "margin", "loci", "statespace", "vg", "envelope")
"""Subcommands that take --damping-ratio (those that exist)."""


def add_damping_options(sub: Any) -> None:
    """--damping-ratio on every subcommand of DAMPED_COMMANDS that builds a model from one
    CONFIG (:func:`hsvcs.cli.common.cli_model` applies it)."""
    for name in DAMPED_COMMANDS:
        p = sub.choices.get(name)
        if p is not None and not any("--damping-ratio" in a.option_strings for a in p._actions):
            add_damping(p)
