"""Parameter sweeps over geometry, temperature and Mach, serial or on Dask.

A sweep file (TOML, SI) names a base configuration and a grid::

    config = "square"               # a shipped name, or a path relative to the sweep file
    altitude_m = 25908.0            # constant-altitude flutter analysis [m]
    mach_max = 100.0                # upper end of the flutter search
    n_frequencies = 3               # natural frequencies reported per point
    [grid]                          # each entry a list or {start, stop, num}
    taper = [1.0, 0.85, 0.75]
    sweep = [0.0, -0.0873]          # rad, at the configuration's reference chord
    plate_thickness = [0.07]        # m
    t_ref = {start = 0.0, stop = 160.0, num = 9}   # T_ref [K]
    mach = [8.0, 12.0]              # flight Mach for critical T_ref and margin

Every point of the full grid gets the flutter result at its T_ref, the
critical T_ref at its Mach, the margin ``M_flutter / M - 1`` and the
frequencies of the heated plate in vacuum (full Ritz basis, as ``hsvcs modes``).
The unit of parallel work is one geometry (its matrices are
built once and all its temperatures and Mach numbers evaluated together), so
a Dask run and the serial run execute the same function on the same inputs
and give identical results.
"""

from __future__ import annotations

import csv
import itertools
import math
import tomllib
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..model.atmosphere import THESIS_ALTITUDE_M
from ..model.config import ConfigError, SurfaceConfig, load_config
from ..model.limits import (
    ALTITUDE,
    COUNT,
    MACH_INPUT,
    MACH_MAX_SEARCH,
    TAPER,
    InputError,
    Range,
    RangeError,
)

SCHEDULER_TIMEOUT_S = 5.0
"""How long :func:`run_dask` waits for a scheduler given by address [s]."""

GRID_KEYS = ("taper", "sweep", "plate_thickness", "t_ref", "mach")
GEOMETRY_KEYS = GRID_KEYS[:3]
GRID_RANGES: dict[str, Range] = {
    "taper": TAPER,
    "sweep": Range(unit="rad"),
    "plate_thickness": Range(unit="m"),
    "t_ref": Range(unit="K"),
    "mach": MACH_INPUT,
}
"""Values a grid axis accepts (the geometry's own limits are checked by the configuration)."""
RENAMED_GRID_KEYS: dict[str, str] = {"delta_t": "t_ref"}
"""Old grid key (hsvcs 0.1) -> current key, read with a FutureWarning until hsvcs 0.3."""


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep: base configuration, grid axes and analysis settings."""

    base: SurfaceConfig
    axes: dict[str, tuple[float, ...]]
    altitude_m: float
    mach_max: float
    n_frequencies: int

    @property
    def n_points(self) -> int:
        return math.prod(len(v) for v in self.axes.values())

    def geometries(self) -> list[tuple[float, float, float]]:
        """(taper, sweep [rad], plate_thickness [m]) of every geometry, grid order."""
        taper, sweep, thickness = (self.axes[k] for k in GEOMETRY_KEYS)
        return list(itertools.product(taper, sweep, thickness))


def _checked(what: str, value: Any, rng: Range) -> Any:
    try:
        return rng.check(what, value)
    except RangeError as exc:
        raise ConfigError(str(exc)) from None


def _axis(key: str, value: Any) -> tuple[float, ...]:
    rng = GRID_RANGES[key]
    if isinstance(value, dict):
        unknown = set(value) - {"start", "stop", "num"}
        if unknown or not {"start", "stop", "num"} <= set(value):
            raise ConfigError(f"grid.{key} = {value!r}: give a list or {{start, stop, num}}")
        vals = np.linspace(
            _checked(f"grid.{key}.start", value["start"], rng),
            _checked(f"grid.{key}.stop", value["stop"], rng),
            _checked(f"grid.{key}.num", value["num"], COUNT),
        )
    else:
        items = value if isinstance(value, (list, tuple)) else [value]
        if not items:
            raise ConfigError(f"grid.{key} = {value!r}: needs at least one value")
        vals = np.array([_checked(f"grid.{key}", v, rng) for v in items])
    return tuple(float(v) for v in vals)


def load_sweep(path: str | Path) -> SweepSpec:
    """Read and validate a sweep file (module docstring for the layout)."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise ConfigError(f"sweep file '{path}' does not exist") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"sweep file '{path}' is not valid TOML: {exc}") from None
    allowed = {"config", "altitude_m", "mach_max", "n_frequencies", "grid"}
    if set(data) - allowed:
        raise ConfigError(
            f"{path}: unknown key(s) {sorted(set(data) - allowed)}; "
            f"allowed: {', '.join(sorted(allowed))}"
        )
    base_name = data.get("config")
    if base_name is not None and (path.parent / str(base_name)).is_file():
        base_name = path.parent / str(base_name)
    base = load_config(base_name)
    grid = dict(data.get("grid", {}))
    for old, new in RENAMED_GRID_KEYS.items():
        if old not in grid:
            continue
        if new in grid:
            raise ConfigError(
                f"{path}: grid.{old} and grid.{new} are the same axis ('{old}' is its old "
                f"name): keep only grid.{new}"
            )
        warnings.warn(
            f"{path}: grid.{old} is deprecated (read as grid.{new} until hsvcs 0.3); "
            f"rename it to grid.{new}",
            FutureWarning,
            stacklevel=2,
        )
        grid[new] = grid.pop(old)
    if set(grid) - set(GRID_KEYS):
        raise ConfigError(
            f"{path}: unknown grid key(s) {sorted(set(grid) - set(GRID_KEYS))}; "
            f"allowed: {', '.join(GRID_KEYS)}"
        )
    defaults = {
        "taper": base.planform.taper,
        "sweep": base.planform.sweep,
        "plate_thickness": base.planform.plate_thickness,
        "t_ref": 0.0,
        "mach": 10.0,
    }
    try:
        axes = {k: _axis(k, grid.get(k, defaults[k])) for k in GRID_KEYS}
        for g in itertools.product(*(axes[k] for k in GEOMETRY_KEYS)):
            base.with_overrides(
                **dict(zip(GEOMETRY_KEYS, g, strict=True))
            )  # validate every geometry now
        return SweepSpec(
            base,
            axes,
            _checked("altitude_m", data.get("altitude_m", THESIS_ALTITUDE_M), ALTITUDE),
            _checked("mach_max", data.get("mach_max", 100.0), MACH_MAX_SEARCH),
            _checked("n_frequencies", data.get("n_frequencies", 3), COUNT),
        )
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from None


def evaluate_geometry(
    base: SurfaceConfig,
    geometry: tuple[float, float, float],
    t_refs: Sequence[float],
    machs: Sequence[float],
    altitude_m: float,
    mach_max: float,
    n_frequencies: int,
) -> list[dict[str, Any]]:
    """All grid points of one geometry, in grid order (t_ref outer, mach inner)."""
    from ..model.aero import PistonTheoryWarning
    from ..model.system import load_model
    from .boundary import (
        PoorlyResolvedInstabilityWarning,
        critical_t_ref,
        flutter_boundary,
        flutter_margin,
    )

    taper, sweep, thickness = geometry
    model = load_model(base.with_overrides(taper=taper, sweep=sweep, plate_thickness=thickness))
    with warnings.catch_warnings():
        # one warning per poorly resolved point would flood a sweep: the rows carry
        # the flag (well_resolved) instead
        warnings.simplefilter("ignore", PoorlyResolvedInstabilityWarning)
        warnings.simplefilter("ignore", PistonTheoryWarning)
        fb = flutter_boundary(model, np.asarray(t_refs), altitude_m, mach_max=mach_max, workers=1)
        crit = [critical_t_ref(model, m, altitude_m) for m in machs]
    rows = []
    for i, dt in enumerate(t_refs):
        freqs = model.surface.frequencies_hz(dt, n_frequencies)  # full Ritz basis, as `modes`
        point = fb[i]
        for m, ct in zip(machs, crit, strict=True):
            row = {
                "taper": taper,
                "sweep_rad": sweep,
                "plate_thickness_m": thickness,
                "t_ref_k": dt,
                "mach": m,
                "flutter_kind": point.kind,
                "flutter_mach": point.mach,
                "flutter_frequency_hz": point.frequency_hz,
                "well_resolved": point.well_resolved,
                "piston_theory_valid": not point.piston_theory_issues,
                "margin": flutter_margin(point.kind, point.mach, m),
                "critical_kind": ct.kind,
                "critical_t_ref_k": ct.t_ref_k,
            }
            row.update({f"f{k + 1}_hz": float(f) for k, f in enumerate(freqs)})
            rows.append(row)
    return rows


def _tasks(spec: SweepSpec) -> list[tuple]:
    return [
        (
            spec.base,
            g,
            spec.axes["t_ref"],
            spec.axes["mach"],
            spec.altitude_m,
            spec.mach_max,
            spec.n_frequencies,
        )
        for g in spec.geometries()
    ]


def run_serial(spec: SweepSpec, progress: bool = True) -> list[dict[str, Any]]:
    """Evaluate the sweep in this process."""
    from .progress import progress_bar

    rows: list[dict[str, Any]] = []
    for task in progress_bar(_tasks(spec), desc="geometries", disable=not progress):
        rows.extend(evaluate_geometry(*task))
    return rows


def run_dask(
    spec: SweepSpec,
    scheduler: str | None = None,
    n_workers: int | None = None,
    progress: bool = True,
) -> list[dict[str, Any]]:
    """Evaluate the sweep on Dask: a local cluster (one single-threaded worker
    process per core) unless ``scheduler`` is the address of a running one."""
    import os

    try:
        from dask.distributed import Client, LocalCluster, as_completed
    except ImportError:
        raise InputError(
            "a Dask sweep needs dask.distributed: pip install 'hsvcs[sweep]' "
            "(or run the sweep serially: hsvcs sweep --serial)"
        ) from None
    from .progress import progress_bar

    cluster = None
    if scheduler is None:
        cluster = LocalCluster(
            n_workers=n_workers or os.cpu_count() or 1,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
        )
        client = Client(cluster)
    else:
        try:
            client = Client(scheduler, timeout=SCHEDULER_TIMEOUT_S)
        except (OSError, TimeoutError, ValueError, TypeError) as exc:
            raise InputError(
                f"scheduler {scheduler!r}: no Dask scheduler answered within "
                f"{SCHEDULER_TIMEOUT_S:g} s ({type(exc).__name__}: "
                f"{' '.join(str(exc).split())[:120]})"
            ) from None
    try:
        tasks = _tasks(spec)
        futures = [client.submit(evaluate_geometry, *t, pure=False) for t in tasks]
        index = {f.key: i for i, f in enumerate(futures)}
        out: list[list[dict[str, Any]] | None] = [None] * len(futures)
        for fut in progress_bar(
            as_completed(futures), total=len(futures), desc="geometries", disable=not progress
        ):
            out[index[fut.key]] = fut.result()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    return [row for rows in out for row in rows]  # type: ignore[union-attr]


def write_results(rows: list[dict[str, Any]], out_dir: str | Path) -> Path:
    """Write rows to DIR/sweep.csv (Parquet too where pyarrow is installed)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    path = out / "sweep.csv"
    with path.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows({k: ("" if v is None else v) for k, v in r.items()} for r in rows)
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq

        pq.write_table(pa.Table.from_pylist(rows), out / "sweep.parquet")
    except ImportError:
        pass
    return path


def plot_summary(rows: list[dict[str, Any]], path: str | Path, profile: str = "") -> Path:
    """Flutter Mach against T_ref [K], one curve per geometry, at the first Mach of the
    grid; points outside piston theory's range ringed in red."""
    from .plots import mark_outside, new_figure, save, suptitle

    fig = new_figure((7, 4.5), layout="constrained")
    ax = fig.subplots()
    seen: dict[tuple[float, float, float], list[tuple[float, float, bool]]] = {}
    for r in rows:
        key = (r["taper"], r["sweep_rad"], r["plate_thickness_m"])
        if r["mach"] == rows[0]["mach"]:
            m = np.nan if r["flutter_mach"] is None else r["flutter_mach"]
            seen.setdefault(key, []).append((r["t_ref_k"], m, not r["piston_theory_valid"]))
    for i, ((taper, sweep, th), pts) in enumerate(seen.items()):
        t = np.array([p[0] for p in pts])
        m = np.array([p[1] for p in pts], dtype=float)
        ax.plot(
            t,
            m,
            marker=".",
            label=f"r={taper:g}, sweep={math.degrees(sweep):.1f} deg, h={th * 1e3:g} mm",
        )
        mark_outside(ax, t, m, np.array([p[2] for p in pts]), label=i == 0)
    ax.set_xlabel("temperature rise T_ref [K]")
    ax.set_ylabel("Flutter Mach number")
    ax.grid(alpha=0.3)
    if len(seen) <= 12:
        ax.legend(fontsize=7)
    suptitle(fig, f"Sweep summary: flutter boundary at the first Mach of the grid {profile}")
    return save(fig, path)
