"""Trajectory CSV files: reading a flight trajectory, writing its flutter margin.

A trajectory CSV has a header row and at least the columns
:data:`TRAJECTORY_COLUMNS` (SI; extra columns are ignored)::

    time_s,mach,altitude_m,t_ref_k
    0.0,8.0,22000.0,0.0
    10.0,12.0,25908.0,150.0

``time_s`` [s], ``mach`` [-] (>= 1), ``altitude_m`` (geometric, within the
standard atmosphere), ``t_ref_k`` = T_ref [K]. Every cell is checked with the
rules of :mod:`hsvcs.model.limits`; a bad cell is one error naming the file, the
column, the line, the value and the allowed range. ``examples/trajectory_ascent.csv``
is a sample.
"""

from __future__ import annotations

import csv
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from ..model.limits import ALPHA, ALTITUDE, DELTA_T, MACH_INPUT, InputError, Range
from ..model.system import ReducedModel
from ..model.units import K_TO_DEGF
from .boundary import MACH_MAX, TrajectoryMargin, trajectory_margin

__all__ = [
    "TRAJECTORY_COLUMNS",
    "COLUMN_RANGES",
    "read_trajectory",
    "read_columns",
    "write_margin",
    "margin_csv",
]

TRAJECTORY_COLUMNS = ("time_s", "mach", "altitude_m", "t_ref_k")
"""Required columns of a trajectory CSV (extra columns are ignored)."""

COLUMN_RANGES: dict[str, Range] = {
    "time_s": Range(unit="s"),
    "mach": MACH_INPUT,
    "altitude_m": ALTITUDE,
    "t_ref_k": DELTA_T,
}
"""Allowed values of each required column."""

OPTIONAL_COLUMNS: dict[str, Range] = {"alpha_rad": ALPHA}
"""Optional columns: ``alpha_rad`` [rad, nose up], the mean incidence of each row (local
piston theory's edge flow; :func:`margin_csv`)."""

MARGIN_COLUMNS = (
    *TRAJECTORY_COLUMNS,
    "t_ref_degf",
    "kind",
    "mach_flutter",
    "frequency_hz",
    "margin",
)
"""Columns of the margin CSV written by :func:`write_margin`."""


RENAMED_COLUMNS: dict[str, str] = {"delta_t_k": "t_ref_k"}
"""Old column name (hsvcs 0.1) -> current name; the old one is read as the new one with a
:class:`FutureWarning` until hsvcs 0.3."""


def _current_names(path: Path, header: list[str]) -> list[str]:
    """``header`` with the old names of :data:`RENAMED_COLUMNS` replaced (a FutureWarning
    each); InputError if a file has both the old and the new name of a column."""
    out = list(header)
    for old, new in RENAMED_COLUMNS.items():
        if old not in header:
            continue
        if new in header:
            raise InputError(
                f"{path}: columns '{old}' and '{new}' are the same quantity ('{old}' is its "
                f"old name): keep only '{new}'"
            )
        warnings.warn(
            f"{path}: column '{old}' is deprecated (read as '{new}' until hsvcs 0.3); "
            f"rename it to '{new}'",
            FutureWarning,
            stacklevel=4,
        )
        out[header.index(old)] = new
    return out


def read_trajectory(path: str | Path) -> dict[str, np.ndarray]:
    """The columns :data:`TRAJECTORY_COLUMNS` of a CSV with a header row, as float arrays.

    Raises :class:`hsvcs.model.limits.InputError` (one line) for a missing or unreadable
    file, a missing column, an empty table or a bad cell (column, line, value, range).
    """
    return read_columns(path, {c: COLUMN_RANGES[c] for c in TRAJECTORY_COLUMNS})


def read_columns(
    path: str | Path, required: dict[str, Range], optional: dict[str, Range] | None = None
) -> dict[str, np.ndarray]:
    """The ``required`` columns and those of ``optional`` present in a CSV with a header
    row, as float arrays, every cell checked against its column's range.

    Raises :class:`hsvcs.model.limits.InputError` (one line) for a missing or unreadable
    file, a missing required column, an empty table or a bad cell (column, line, value,
    range).
    """
    path = Path(path)
    try:
        with path.open(newline="") as fh:
            reader = csv.DictReader(fh)
            header = _current_names(path, list(reader.fieldnames or []))
            reader.fieldnames = header
            rows = list(reader)
    except FileNotFoundError:
        raise InputError(f"trajectory file '{path}' does not exist") from None
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise InputError(f"trajectory file '{path}' cannot be read: {exc}") from None
    if len(header) == 1 and ";" in header[0]:
        raise InputError(
            f"{path}: the header is one column {header[0]!r}: the file seems to use ';' as "
            "separator; hsvcs expects commas"
        )
    missing = [c for c in required if c not in header]
    if missing:
        raise InputError(
            f"{path}: missing column(s) {', '.join(missing)}; required: {', '.join(required)}"
        )
    if not rows:
        raise InputError(f"{path}: no data rows")
    ranges = {**required, **{c: r for c, r in (optional or {}).items() if c in header}}
    out: dict[str, list[float]] = {c: [] for c in ranges}
    for i, row in enumerate(rows):
        for c, rng in ranges.items():
            text = (row.get(c) or "").strip()
            value: Any = text
            try:
                value = float(text)
            except ValueError:
                pass
            bad = rng.problem(value)
            if bad is not None:
                raise InputError(f"{path}: column '{c}', line {i + 2}: {bad}")
            out[c].append(value)
    return {c: np.array(v, dtype=float) for c, v in out.items()}


def write_margin(result: TrajectoryMargin, path: str | Path) -> Path:
    """Write :data:`MARGIN_COLUMNS` (``nan`` / ``inf`` as text) to ``path``; returns it."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    r = result
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(MARGIN_COLUMNS)
        for i in range(r.time_s.size):
            w.writerow(
                [
                    f"{r.time_s[i]:.10g}",
                    f"{r.mach[i]:.10g}",
                    f"{r.altitude_m[i]:.10g}",
                    f"{r.t_ref_k[i]:.10g}",
                    f"{K_TO_DEGF * r.t_ref_k[i]:.10g}",
                    r.kind[i],
                    f"{r.mach_flutter[i]:.8g}",
                    f"{r.frequency_hz[i]:.8g}",
                    f"{r.margin[i]:.8g}",
                ]
            )
    return path


def margin_csv(
    model: ReducedModel,
    trajectory_path: str | Path,
    out_path: str | Path,
    mach_max: float = MACH_MAX,
    **kwargs: Any,
) -> TrajectoryMargin:
    """Trajectory CSV in, margin CSV out (:func:`hsvcs.analysis.boundary.trajectory_margin`).

    An optional ``alpha_rad`` column (:data:`OPTIONAL_COLUMNS`) sets each row's mean
    incidence of local piston theory (in place of ``model.alpha``, i.e. of ``--alpha``); the
    classical theory does not depend on it."""
    tr = read_columns(
        trajectory_path, {c: COLUMN_RANGES[c] for c in TRAJECTORY_COLUMNS}, OPTIONAL_COLUMNS
    )
    res = trajectory_margin(
        model,
        tr["time_s"],
        tr["mach"],
        tr["altitude_m"],
        tr["t_ref_k"],
        mach_max=mach_max,
        alpha_rad=tr.get("alpha_rad"),
        **kwargs,
    )
    write_margin(res, out_path)
    return res
