"""The studies with one command: the thesis (Table 3, Figs. 10-13 and 15) and computed
heating, as CSV + PNG and a report.

``run_thesis_study(out)`` (CLI ``hsvcs study thesis --out DIR``) runs every
step of :data:`FIGURES` in order; each writes its files into ``ctx.out`` and
returns an :class:`Artifact` that ``report.md`` lists. The last step, Fig. 15,
runs the FMU (:mod:`hsvcs.analysis.fig15`).

Temperatures are T_ref [K] inside; the CSVs carry a degF column and the plots
a degF axis (0-300 degF = 0-166.67 K, like the thesis).

``run_heating_study(out)`` (CLI ``hsvcs study heating --out DIR``) flies the Fig. 15
scenario and the SSP vehicle ascent with the temperature computed from the flight
(:mod:`hsvcs.model.coupling`, docs/model.md §13) beside the prescribed T_ref ramp, for both
Fig. 15 plates: temperatures reached and the first loss of stability (flutter,
divergence or buckling) in both cases; kelvin throughout.
"""

from __future__ import annotations

import csv
import dataclasses
import math
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from scipy.optimize import brentq

from ..model.aero import MACH_THICKNESS_MAX, PistonTheoryWarning
from ..model.atmosphere import FT_TO_M, THESIS_ALTITUDE_M
from ..model.config import SurfaceConfig, thesis_defaults
from ..model.system import ReducedModel, load_model
from ..model.units import K_TO_DEGF
from .boundary import (
    FlutterBoundary,
    FlutterPoint,
    flutter_boundary,
    flutter_point,
    negative_weight_mach,
)
from .manoeuvre import Manoeuvre
from .plots import plot_flutter_mach, plot_frequencies

__all__ = [
    "THESIS_GEOMETRIES",
    "THESIS_TABLE3",
    "THESIS_T_MAX_K",
    "thesis_config",
    "Artifact",
    "StudyContext",
    "FigureFn",
    "FIGURES",
    "run_thesis_study",
    "HEATING_PLATES",
    "HeatingScenario",
    "heating_scenarios",
    "Onset",
    "first_unstable",
    "prescribed_onset",
    "HeatingCase",
    "heating_case",
    "HeatingStudy",
    "run_heating_study",
]

THESIS_T_MAX_K = 300.0 / K_TO_DEGF
"""Top of the thesis' temperature axes, 300 degF of T_ref = 166.67 K."""

THESIS_GEOMETRIES: dict[str, tuple[str, dict[str, float]]] = {
    "square": ("r = 1, theta = 0", {}),
    "taper_085": ("r = 0.85, theta = 0", {"taper": 0.85}),
    "taper_075": ("r = 0.75, theta = 0", {"taper": 0.75}),
    # docs/model.md §2: thesis theta enters as a quarter-chord sweep Lambda = -theta
    "taper_075_sweep_5": ("r = 0.75, theta = 5 deg", {"taper": 0.75, "sweep": -math.radians(5.0)}),
    "validation_r050_sweep_10": (
        "r = 0.5, theta = 10 deg",
        {"taper": 0.5, "sweep": -math.radians(10.0)},
    ),
}
"""name -> (thesis label, overrides of the default Table 1 surface); the same
plates as the shipped configurations ``hsvcs/data/<name>.toml`` (tested)."""

THESIS_TABLE3: dict[str, tuple[float, ...]] = {
    "square_model": (14.28, 34.62, 87.10, 112.63, 127.01),
    "square_nastran": (14.23, 34.21, 86.48, 110.60, 124.60),
    "r050_model": (16.80, 56.46, 92.11, 161.39, 227.15),
    "r050_nastran": (16.57, 57.00, 91.45, 157.70, 238.20),
}
"""Thesis Table 3 (docs/model.md §12), natural frequencies [Hz] of modes 1-5."""

THESIS_FLUTTER_RANGE = (5.0, 45.0)
"""Flutter Mach range of the thesis' Figs. 12-13 over 0-300 degF (cold plates near 40)."""


def thesis_config(name: str, **overrides) -> SurfaceConfig:
    """Configuration of a thesis geometry (:data:`THESIS_GEOMETRIES`) with overrides
    (the thesis' classical theory unless ``theory`` is given)."""
    if name not in THESIS_GEOMETRIES:
        raise ValueError(
            f"unknown thesis geometry '{name}'; allowed: {', '.join(THESIS_GEOMETRIES)}"
        )
    geo = THESIS_GEOMETRIES[name][1]
    return replace(thesis_defaults(), name=name).with_overrides(**{**geo, **overrides})


@dataclass(frozen=True)
class Artifact:
    """What one study step wrote: a title, its files and markdown lines for the report."""

    title: str
    files: tuple[Path, ...]
    description: tuple[str, ...] = ()


@dataclass
class StudyContext:
    """Shared state of a study run: output folder, temperatures [K], altitude [m],
    retained modes (None = config default) and caches of models and boundaries."""

    out: Path
    t_ref_k: np.ndarray
    altitude_m: float = THESIS_ALTITUDE_M
    n_modes: int | None = None
    fmu: Path | None = (
        None  # HSVControlSurface.fmu of Fig. 15 (None: hsvcs.analysis.fig15.DEFAULT_FMU)
    )
    aero: str | None = None  # "local": Figs. 12-13 add local piston theory's curves
    alpha: float = 0.0  # rad, mean incidence of those curves' edge flow
    artifacts: list[Artifact] = field(default_factory=list)
    _models: dict[tuple[str, int | None], ReducedModel] = field(default_factory=dict, repr=False)
    _boundaries: dict[str, FlutterBoundary] = field(default_factory=dict, repr=False)

    def model(self, name: str, n_modes: int | None = None) -> ReducedModel:
        """Reduced model of a thesis geometry (``n_modes``: None = the study's, 0 = full Ritz)."""
        n = self.n_modes if n_modes is None else n_modes
        key = (name, n)
        if key not in self._models:
            self._models[key] = load_model(thesis_config(name), n_modes=n)
        return self._models[key]

    def boundary(self, name: str, local: bool = False) -> FlutterBoundary:
        """Flutter boundary of a geometry over ``t_ref_k`` at the study altitude (cached);
        ``local``: with local piston theory at mean incidence :attr:`alpha` in place of the
        configuration's (the thesis') classical theory."""
        key = f"{name}:local" if local else name
        if key not in self._boundaries:
            m = self.model(name)
            if local:
                cfg = thesis_config(name, theory="local")
                m = load_model(cfg, n_modes=self.n_modes).at_incidence(self.alpha)
            self._boundaries[key] = flutter_boundary(m, self.t_ref_k, self.altitude_m)
        return self._boundaries[key]

    def path(self, filename: str) -> Path:
        return self.out / filename


FigureFn = Callable[[StudyContext], Artifact]


def _mach(point: FlutterPoint) -> float:
    """Critical Mach of a flutter point, NaN where buckled or stable."""
    return math.nan if point.mach is None else point.mach


def _kelvin(t: float | None) -> str:
    """A temperature rise [K] with its degF value, or 'none' (the plate cannot buckle)."""
    return "none" if t is None else f"{t:.1f} K ({t * K_TO_DEGF:.0f} degF)"


def _write_csv(path: Path, header: Sequence[str], rows: Sequence[Sequence]) -> Path:
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        for r in rows:
            w.writerow([f"{v:.8g}" if isinstance(v, (float, np.floating)) else v for v in r])
    return path


def _md_table(header: Sequence[str], rows: Sequence[Sequence]) -> list[str]:
    fmt = lambda v: f"{v:.4g}" if isinstance(v, (float, np.floating)) else str(v)
    return [
        "| " + " | ".join(header) + " |",
        "|" + "---|" * len(header),
        *("| " + " | ".join(fmt(v) for v in r) + " |" for r in rows),
    ]


def table3(ctx: StudyContext) -> Artifact:
    """Thesis Table 3: cold natural frequencies, full 25-term Ritz basis, vs the thesis."""
    f_sq = ctx.model("square", 0).surface.frequencies_hz(0.0)[:5]
    f_r5 = ctx.model("validation_r050_sweep_10", 0).surface.frequencies_hz(0.0)[:5]
    n_conv = 8  # a converged reference basis (N = N_F = 8, 64 terms)
    f_sq8, f_r58 = (
        load_model(
            thesis_config(n, terms=n_conv, stress_terms=n_conv), n_modes=0
        ).surface.frequencies_hz(0.0)[:5]
        for n in ("square", "validation_r050_sweep_10")
    )
    t = THESIS_TABLE3
    rows = []
    for k in range(5):
        rows.append(
            [
                k + 1,
                f_sq[k],
                f_sq8[k],
                t["square_model"][k],
                t["square_nastran"][k],
                100 * (f_sq[k] / t["square_nastran"][k] - 1),
                f_r5[k],
                f_r58[k],
                t["r050_model"][k],
                t["r050_nastran"][k],
                100 * (f_r5[k] / t["r050_nastran"][k] - 1),
            ]
        )
    header = [
        "mode",
        "square_hsvcs_hz",
        f"square_hsvcs_n{n_conv}_hz",
        "square_thesis_model_hz",
        "square_nastran_hz",
        "square_vs_nastran_pct",
        "r050_sweep10_hsvcs_hz",
        f"r050_sweep10_hsvcs_n{n_conv}_hz",
        "r050_sweep10_thesis_model_hz",
        "r050_sweep10_nastran_hz",
        "r050_sweep10_vs_nastran_pct",
    ]
    path = _write_csv(ctx.path("table3_frequencies.csv"), header, rows)
    sq = ctx.model("square", 0).surface
    worst = max(abs(r[5]) for r in rows), max(abs(r[10]) for r in rows)
    desc = (
        "Cold natural frequencies [Hz], full 25-term Ritz basis (n_modes = 0; "
        f"columns 'N = {n_conv}': a converged {n_conv * n_conv}-term basis), beside thesis "
        "Table 3 (docs/model.md §12). Largest difference of the 25-term model to NASTRAN: "
        f"square {worst[0]:.2f} %, r = 0.5 / theta = 10 deg {worst[1]:.2f} %. "
        f"Square plate mass {sq.mass_kg:.1f} kg (thesis 382 kg), area {sq.area_m2:.3f} m^2 "
        "(thesis 9.92 m^2).",
        "",
        *_md_table(
            [
                "mode",
                "square",
                f"N = {n_conv}",
                "thesis model",
                "NASTRAN",
                "diff %",
                "r=0.5 10deg",
                f"N = {n_conv}",
                "thesis model",
                "NASTRAN",
                "diff %",
            ],
            rows,
        ),
    )
    return Artifact("Table 3 - natural frequencies", (path,), desc)


def _frequency_figure(ctx: StudyContext, name: str, fig: str, title: str) -> Artifact:
    m = ctx.model(name, 0)
    f = np.array([m.surface.frequencies_hz(t, 5) for t in ctx.t_ref_k])
    rows = [[t, t * K_TO_DEGF, *fr] for t, fr in zip(ctx.t_ref_k, f, strict=True)]
    csv_path = _write_csv(
        ctx.path(f"{fig}_frequencies_{name}.csv"),
        ["t_ref_k", "t_ref_degf", *(f"f{k}_hz" for k in range(1, 6))],
        rows,
    )
    label = THESIS_GEOMETRIES[name][0]
    png = plot_frequencies(
        ctx.t_ref_k,
        f[None],
        [label],
        ctx.path(f"{fig}_frequencies_{name}.png"),
        f"{title}\n{label}: full Ritz basis, {m.config.heating.describe()}",
        degf=True,  # a thesis figure: its degF axis on top
    )
    gap0, gap1 = f[0, 1] - f[0, 0], f[-1, 1] - f[-1, 0]
    desc = (
        f"Natural frequencies of modes 1-5 [Hz] of the heated plate in vacuum ({label}), "
        f"full Ritz basis. Mode 1-2 gap {gap0:.2f} Hz cold, {gap1:.2f} Hz at "
        f"{ctx.t_ref_k[-1] * K_TO_DEGF:.0f} degF; buckling T_ref {_kelvin(m.buckling_t_ref)}.",
    )
    return Artifact(f"{title} ({label})", (csv_path, png), desc)


def fig10(ctx: StudyContext) -> Artifact:
    """Fig. 10: frequencies of the square plate against T_ref."""
    return _frequency_figure(ctx, "square", "fig10", "Fig. 10 - natural frequencies, square plate")


def fig11(ctx: StudyContext) -> Artifact:
    """Fig. 11: frequencies of the tapered swept plate against T_ref."""
    return _frequency_figure(
        ctx, "taper_075_sweep_5", "fig11", "Fig. 11 - natural frequencies, tapered swept plate"
    )


def _flutter_figure(
    ctx: StudyContext, names: Sequence[str], fig: str, title: str, reference: Sequence[str] = ()
) -> Artifact:
    header = ["t_ref_k", "t_ref_degf"]
    cols: list[Any] = [ctx.t_ref_k, ctx.t_ref_k * K_TO_DEGF]
    local = ctx.aero == "local"
    for name in (*names, *reference):
        b = ctx.boundary(name)
        header += [f"mach_{name}", f"frequency_hz_{name}", f"kind_{name}"]
        cols += [b.mach, b.frequency_hz, b.kind]
    for name in names if local else ():
        b = ctx.boundary(name, local=True)
        header += [f"mach_{name}_local", f"frequency_hz_{name}_local", f"kind_{name}_local"]
        cols += [b.mach, b.frequency_hz, b.kind]
    csv_path = _write_csv(
        ctx.path(f"{fig}_flutter_mach.csv"), header, list(zip(*cols, strict=True))
    )
    lab = lambda n: THESIS_GEOMETRIES[n][0]
    png = plot_flutter_mach(
        ctx.t_ref_k,
        [(lab(n), ctx.boundary(n).mach) for n in names],
        ctx.path(f"{fig}_flutter_mach.png"),
        f"{title}\n{ctx.altitude_m / FT_TO_M:,.0f} ft, piston order "
        f"{ctx.model(names[0]).config.discretization.piston_order}, n_modes = "
        f"{ctx.model(names[0]).n}, {ctx.model(names[0]).config.heating.describe()}",
        [(lab(n) + " (reference)", ctx.boundary(n).mach) for n in reference],
        outside=[
            np.array([bool(p.piston_theory_issues) for p in ctx.boundary(n).points]) for n in names
        ],
        degf=True,  # a thesis figure: its degF axis on top
        companions=[(lab(n) + " LPT", ctx.boundary(n, local=True).mach) for n in names]
        if local
        else (),
    )
    runs = [(n, False) for n in (*names, *reference)] + [(n, True) for n in names if local]
    rows = [
        [
            lab(n) + (" (local)" if lpt else ""),
            ctx.boundary(n, lpt).mach[0],
            ctx.boundary(n, lpt).mach[-1],
            ", ".join(sorted(set(ctx.boundary(n, lpt).kind))),
        ]
        for n, lpt in runs
    ]
    desc = (
        "Flutter Mach against T_ref at constant altitude (p-method, rtol 1e-4).",
        "",
        *_md_table(
            ["plate", "M_f cold", f"M_f at {ctx.t_ref_k[-1] * K_TO_DEGF:.0f} degF", "kinds"], rows
        ),
        *(_local_difference(ctx, names) if local else ()),
    )
    return Artifact(title, (csv_path, png), desc)


def _local_difference(ctx: StudyContext, names: Sequence[str]) -> tuple[str, ...]:
    """Where local piston theory (dashed, same colour) differs from the classical curves,
    and why: the largest relative difference of the flutter Mach and its M tau_w."""
    tau = ctx.model(names[0]).config.airfoil.thickness_ratio
    out = [
        "",
        f"Dashed, same colour: local piston theory (each face's shock-expansion edge flow, "
        f"mean incidence {ctx.alpha:g} rad; docs/model.md). Relative difference "
        "local / classical - 1 of the flutter Mach:",
        "",
    ]
    rows = []
    for n in names:
        c, lo = ctx.boundary(n).mach, ctx.boundary(n, local=True).mach
        with np.errstate(invalid="ignore", divide="ignore"):
            d = lo / c - 1.0
        ok = np.isfinite(d)
        if not ok.any():
            rows.append([THESIS_GEOMETRIES[n][0], "-", "-", "-", "-"])
            continue
        i = int(np.nanargmax(np.where(ok, np.abs(d), np.nan)))
        rows.append(
            [
                THESIS_GEOMETRIES[n][0],
                f"{100 * d[ok][0]:+.1f} %",
                f"{100 * d[ok][-1]:+.1f} %",
                f"{100 * d[i]:+.1f} % at {ctx.t_ref_k[i] * K_TO_DEGF:.0f} degF",
                f"{c[i] * tau:.2f}",
            ]
        )
    out += _md_table(["plate", "cold", "hot", "largest", "M tau_w there"], rows)
    mt = np.concatenate([ctx.boundary(n).mach for n in names]) * tau
    mt = mt[np.isfinite(mt)]
    span = f"{mt.min():.2f}-{mt.max():.2f}" if mt.size else "-"
    m_neg = negative_weight_mach(ctx.model(names[0]))  # 24.8 for the thesis' 3.36 % wedge
    neg = (
        ""
        if m_neg is None
        else "its second-order rear-face coefficient 1 - (gamma + 1)/2 M tau_w is negative "
        f"above Mach {m_neg:.1f} (the rear faces' perturbation pressure reverses sign), "
    )
    out += [
        "",
        "The two theories coincide only in the limit M tau_w -> 0 (tests/test_lpt.py); on "
        f"these curves M tau_w = {span}, so they differ throughout. Classical piston theory "
        f"expands about the free stream: {neg}while local piston theory takes each face's own "
        "density, sound speed and velocity behind the shock or in the expansion.",
    ]
    return tuple(out)


def fig12(ctx: StudyContext) -> Artifact:
    """Fig. 12: flutter Mach against T_ref for r = 1, 0.85, 0.75."""
    return _flutter_figure(
        ctx,
        ("square", "taper_085", "taper_075"),
        "fig12",
        "Fig. 12 - flutter Mach vs temperature, taper ratios",
    )


def fig13(ctx: StudyContext) -> Artifact:
    """Fig. 13: the effect of sweep (the thesis' three curves; r = 0.75 unswept as reference)."""
    return _flutter_figure(
        ctx,
        ("square", "taper_085", "taper_075_sweep_5"),
        "fig13",
        "Fig. 13 - effect of sweep on flutter Mach",
        reference=("taper_075",),
    )


def comparison(ctx: StudyContext) -> Artifact:
    """Square plate's flutter Mach at 0 and 300 degF against the thesis, the altitude that
    brings the cold plate to Mach 40 (reported, not tuned to), the sweep crossover
    and the modal convergence."""
    sq = ctx.model("square")
    t_hot = THESIS_T_MAX_K
    m0, m1 = (_mach(flutter_point(sq, t, ctx.altitude_m)) for t in (0.0, t_hot))
    h40 = brentq(
        lambda h: _mach(flutter_point(sq, 0.0, h)) - 40.0, 15e3, ctx.altitude_m + 5e3, xtol=1.0
    )
    m1_40 = _mach(flutter_point(sq, t_hot, h40))
    # swept vs unswept r = 0.75: where the swept plate's flutter Mach overtakes
    d = ctx.boundary("taper_075_sweep_5").mach - ctx.boundary("taper_075").mach
    k = np.flatnonzero((d[:-1] < 0) & (d[1:] >= 0))
    t_x = (
        float(np.interp(0.0, d[k[0] : k[0] + 2], ctx.t_ref_k[k[0] : k[0] + 2]))
        if k.size
        else math.nan
    )
    conv, basis = [], []
    temps = (0.0, 150.0, t_hot)
    for t in temps:
        full = _mach(flutter_point(ctx.model("square", 0), t, ctx.altitude_m))
        red = _mach(flutter_point(sq, t, ctx.altitude_m))
        m10 = _mach(flutter_point(ctx.model("square", 10), t, ctx.altitude_m))
        conv.append([t, m10, red, full, 100 * (red / full - 1)])
    # docs/model.md §4: N = 5 is not converged near thermal buckling; show the basis trend
    for n in (5, 7, 9):
        m = load_model(thesis_config("square", terms=n, stress_terms=n), n_modes=ctx.n_modes)
        basis.append(
            [n, *(_mach(flutter_point(m, t, ctx.altitude_m)) for t in temps), m.buckling_t_ref]
        )
    rows = [
        ["square M_f at 0 degF", m0, "about 40 (Fig. 12 starts near 40)"],
        [f"square M_f at 300 degF ({t_hot:.2f} K)", m1, "about 5-10 (axis bottom 5)"],
        ["altitude [m] where cold square M_f = 40", h40, "not stated"],
        ["square M_f at 300 degF, at that altitude", m1_40, "about 5-10"],
        ["sweep crossover T_ref [degF] (r = 0.75)", t_x * K_TO_DEGF, "about 100"],
    ]
    path = _write_csv(ctx.path("thesis_comparison.csv"), ["quantity", "hsvcs", "thesis"], rows)
    conv_path = _write_csv(
        ctx.path("convergence_square.csv"),
        ["t_ref_k", "mach_n10", f"mach_n{sq.n}", "mach_full_ritz", "diff_pct"],
        conv,
    )
    basis_path = _write_csv(
        ctx.path("basis_convergence_square.csv"),
        ["terms_per_direction", *(f"mach_{t:.2f}k" for t in temps), "buckling_t_ref_k"],
        basis,
    )
    desc = (
        f"Thesis figure range: flutter Mach about {THESIS_FLUTTER_RANGE[0]:g}-"
        f"{THESIS_FLUTTER_RANGE[1]:g} over 0-300 degF, cold plates near 40. This model at "
        f"{ctx.altitude_m:.0f} m ({ctx.altitude_m / FT_TO_M:,.0f} ft): square plate "
        f"{m0:.2f} cold, {m1:.2f} at 300 degF. Known open difference (docs/model.md §12): the "
        "cold plates flutter well above the thesis' values; a lower altitude (denser air) "
        f"lowers them: at {h40:.0f} m ({h40 / FT_TO_M:,.0f} ft) the cold "
        f"square plate flutters at Mach 40 and at {m1_40:.2f} at 300 degF. The thesis does not "
        "state the altitude of its flutter analysis; nothing here is tuned to it. The swept "
        f"r = 0.75 plate overtakes the unswept one at {t_x * K_TO_DEGF:.0f} degF (thesis: "
        "near 100 degF).",
        "",
        *_md_table(["quantity", "hsvcs", "thesis"], rows),
        "",
        "Modal convergence, square plate (flutter Mach):",
        "",
        *_md_table(["T_ref [K]", "n = 10", f"n = {sq.n}", "full Ritz (25)", "diff %"], conv),
        "",
        f"Basis convergence, square plate (flutter Mach, {sq.n} modes; docs/model.md §4: the "
        "thesis' N = 5 is not converged near buckling, so the hot end depends on the basis; "
        "the converged value at 300 degF lies near Mach 2-3, where piston theory itself "
        "stops being valid):",
        "",
        *_md_table(
            ["N (terms per direction)", *(f"{t:.1f} K" for t in temps), "buckling T_ref [K]"], basis
        ),
    )
    return Artifact(
        "Comparison with the thesis' flutter Mach range", (path, conv_path, basis_path), desc
    )


def fig15(ctx: StudyContext) -> Artifact:
    """Fig. 15: tip displacement in the thesis manoeuvre through the FMU, at the study's
    altitude and n_modes (:mod:`hsvcs.analysis.fig15`)."""
    from . import fig15 as f15
    from .manoeuvre import thesis_fig15

    man = dataclasses.replace(
        thesis_fig15(), altitude_start=ctx.altitude_m, altitude_end=ctx.altitude_m
    )
    result = f15.run(fmu=ctx.fmu, manoeuvre=man, n_modes=ctx.n_modes)
    files = f15.write(result, ctx.out)
    return Artifact("Fig. 15 - tip displacement (time response, FMU)", files, f15.describe(result))


FIGURES: list[FigureFn] = [table3, fig10, fig11, fig12, fig13, comparison, fig15]
"""Study steps in order."""


def _outside_share(ctx: StudyContext) -> str:
    """How many of the study's flutter points lie outside piston theory's range."""
    pts = [p for b in ctx._boundaries.values() for p in b.points if p.mach is not None]
    out = sum(bool(p.piston_theory_issues) for p in pts)
    return f"{out} of {len(pts)} flutter points"


_ORDINAL = {1: "First", 2: "Second", 3: "Third"}


def _assumptions(ctx: StudyContext) -> list[str]:
    """The report's assumption list, generated from the configurations and settings used."""
    from .boundary import MACH_MAX, MACH_MIN, N_GRID

    cfgs = {n: ctx.model(n).config for n in THESIS_GEOMETRIES}
    cfg = cfgs["square"]
    d, af, h = cfg.discretization, cfg.airfoil, cfg.heating
    same = [
        k
        for k, get in (
            ("piston order", lambda c: c.discretization.piston_order),
            ("airfoil", lambda c: c.airfoil),
            ("gamma", lambda c: c.discretization.gamma),
            ("basis", lambda c: (c.discretization.terms, c.discretization.stress_terms)),
            ("heating", lambda c: c.heating),
        )
        if any(get(c) != get(cfg) for c in cfgs.values())
    ]
    differ = f" (differs between plates: {', '.join(same)})" if same else ""
    return [
        f"- Altitude {ctx.altitude_m:.0f} m ({ctx.altitude_m / FT_TO_M:,.0f} ft), standard "
        "atmosphere (ambiance); q = gamma p M^2 / 2, U = M a.",
        f"- {_ORDINAL[d.piston_order]}-order piston theory, double wedge tau_w = "
        f"{af.thickness_ratio:g}, gamma = {d.gamma:g}{differ}.",
        f"- Ritz basis N = {d.terms} ({d.terms**2} deflection terms), stress function "
        f"N_F = {d.stress_terms}.",
        f"- Flutter: modal reduction on the first n_modes = {ctx.model('square').n} cold modes "
        "(convergence below); frequency figures and Table 3 use the full Ritz basis.",
        f"- Temperature profile (docs/model.md §5): dT = T_ref tau(eta), {h.describe()}, "
        "uniform through the thickness; quasi-static heating. The thesis does not give its "
        "curve; every result depends on this choice (docs/model.md §11).",
        f"- T_ref = {ctx.t_ref_k[0]:g}-{ctx.t_ref_k[-1]:.2f} K "
        f"({ctx.t_ref_k[0] * K_TO_DEGF:g}-{ctx.t_ref_k[-1] * K_TO_DEGF:.0f} degF), "
        f"{ctx.t_ref_k.size} temperatures.",
        f"- p-method: Mach {MACH_MIN:g}-{MACH_MAX:g}, {N_GRID}-point bracketing grid, brentq "
        "to 1e-4 relative; instabilities dominated by the top half of the Ritz spectrum are "
        "flagged.",
        "- Piston theory's range (docs/model.md §10): flutter Mach numbers above "
        f"{MACH_THICKNESS_MAX / af.thickness_ratio:.1f} have M tau_w > {MACH_THICKNESS_MAX:g} "
        f"(the cold ends of Figs. 12-13: {_outside_share(ctx)}, ringed in red); there the "
        "expansion in M tau_w is stretched and the numbers are the model's, not validated "
        "predictions.",
    ]


def _report(ctx: StudyContext) -> Path:
    lines = [
        "# Thesis study (hsvcs)",
        "",
        "Reproduces Table 3 and Figs. 10-13 and 15 of Szpak's thesis (docs/model.md §12). "
        "Command: `hsvcs study thesis --out DIR`.",
        "",
        "## Assumptions",
        "",
        *_assumptions(ctx),
        "",
        "## Configurations",
        "",
        *_md_table(
            [
                "name",
                "thesis",
                "taper r",
                "Lambda (quarter chord) [deg]",
                "n_modes",
                "mass [kg]",
                "buckling T_ref [K]",
            ],
            [
                [
                    n,
                    THESIS_GEOMETRIES[n][0],
                    ctx.model(n).config.planform.taper,
                    math.degrees(ctx.model(n).config.planform.sweep),
                    ctx.model(n).n,
                    ctx.model(n).surface.mass_kg,
                    ctx.model(n).surface.buckling_t_ref,
                ]
                for n in THESIS_GEOMETRIES
            ],
        ),
        "",
        "Other properties: thesis Table 1 (docs/model.md §2). Thesis theta = -Lambda.",
        "",
        "## Results",
        "",
    ]
    for a in ctx.artifacts:
        lines += [f"### {a.title}", "", *(f"- `{p.name}`" for p in a.files), ""]
        lines += [f"![{a.title}]({p.name})" for p in a.files if p.suffix == ".png"]
        lines += ["", *a.description, ""]
    path = ctx.path("report.md")
    path.write_text("\n".join(lines))
    return path


def run_thesis_study(
    out: str | Path,
    n_temps: int = 31,
    altitude_m: float = THESIS_ALTITUDE_M,
    n_modes: int | None = None,
    progress: bool = True,
    fmu: str | Path | None = None,
    steps: Sequence[FigureFn] | None = None,
    aero: str | None = None,
    alpha: float = 0.0,
) -> StudyContext:
    """Run the study steps (default :data:`FIGURES`) into ``out`` with a progress
    bar; write ``report.md``.

    ``n_temps`` temperatures from 0 to 300 degF (166.67 K); ``n_modes`` None = config
    default; ``fmu``: the FMU of Fig. 15 (default :data:`hsvcs.analysis.fig15.DEFAULT_FMU`).
    ``aero = "local"``: Figs. 12 and 13 add local piston theory's curves at mean incidence
    ``alpha`` [rad] beside the thesis' classical ones (their CSVs the ``*_local`` columns,
    the report where the two differ); "classical" or None: the thesis' alone.
    """
    from .progress import progress_bar

    if n_temps < 2:
        raise ValueError(f"n_temps must be >= 2, got {n_temps}")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    ctx = StudyContext(
        out,
        np.linspace(0.0, THESIS_T_MAX_K, n_temps),
        float(altitude_m),
        n_modes,
        None if fmu is None else Path(fmu),
        aero,
        float(alpha),
    )
    bar = progress_bar(
        list(FIGURES if steps is None else steps),
        desc="thesis study",
        unit="step",
        disable=not progress,
    )
    with warnings.catch_warnings():
        # every cold flutter point lies beyond M tau_w = 1: the report says so once
        warnings.simplefilter("ignore", PistonTheoryWarning)
        for fn in bar:
            bar.set_postfix_str(fn.__name__)
            ctx.artifacts.append(fn(ctx))
    _report(ctx)
    return ctx


# -- computed (aerodynamic) heating study: `hsvcs study heating` ---------------------------

HEATING_ROW_STEP = 0.1
"""Row spacing [s] of the heating study's trajectories: the flutter margin is evaluated at
every row (0.1 s resolves the 0.5 Hz pitch of the manoeuvres with 20 rows a period)."""


@dataclass(frozen=True)
class HeatingScenario:
    """A manoeuvre flown with computed heating beside its prescribed T_ref ramp.

    ``rows()`` samples it every ``row_step`` [s]: the trajectory that ``hsvcs margin``
    (prescribed T_ref: ``t_ref_k``) and ``hsvcs margin --heating aerodynamic`` (Mach,
    altitude, ``alpha_rad``) read."""

    name: str
    title: str
    manoeuvre: Manoeuvre
    row_step: float = HEATING_ROW_STEP

    def at(self, t: np.ndarray | float) -> dict[str, np.ndarray]:
        """time_s, mach, altitude_m, t_ref_k (the prescribed ramp), alpha_rad at t [s]."""
        m = self.manoeuvre
        t = np.asarray(t, dtype=float)
        s = m.inputs(t)
        frac = np.clip(t / m.duration, 0.0, 1.0)
        return {
            "time_s": t,
            "mach": np.asarray(s["mach"], dtype=float),
            "altitude_m": m.altitude_start + (m.altitude_end - m.altitude_start) * frac,
            "t_ref_k": np.asarray(s["delta_T"], dtype=float),
            "alpha_rad": np.asarray(s["alpha"], dtype=float),
        }

    def rows(self) -> dict[str, np.ndarray]:
        n = max(1, int(round(self.manoeuvre.duration / self.row_step)))
        return self.at(np.linspace(0.0, self.manoeuvre.duration, n + 1))


def heating_scenarios(row_step: float = HEATING_ROW_STEP) -> tuple[HeatingScenario, ...]:
    """The study's scenarios: thesis Fig. 15 (:func:`hsvcs.analysis.manoeuvre.thesis_fig15`) and
    the SSP example's vehicle ascent (:func:`hsvcs.analysis.manoeuvre.ascent`, what
    VehicleTrajectory.fmu plays; ``examples/trajectory_ascent.csv`` is its Mach, altitude
    and T_ref every 2 s without the pitch)."""
    from .manoeuvre import ascent, thesis_fig15

    return (
        HeatingScenario(
            "fig15", "Fig. 15 scenario (Mach 12, 85,000 ft, 20 s)", thesis_fig15(), row_step
        ),
        HeatingScenario(
            "ascent",
            "SSP vehicle ascent (Mach 8 -> 12, 22 km -> 85,000 ft, 20 s)",
            ascent(),
            row_step,
        ),
    )


@dataclass(frozen=True)
class Onset:
    """First loss of stability along a trajectory: ``time_s`` [s] (None: none within it),
    ``kind`` (flutter, divergence, buckled, or none) and the first unstable ``row``."""

    time_s: float | None
    kind: str
    row: int | None

    def describe(self) -> str:
        if self.time_s is None:
            return "none within the trajectory"
        return f"{self.kind} from {self.time_s:.2f} s"


def first_unstable(time_s: np.ndarray, margin: np.ndarray, kind: Sequence[str]) -> Onset:
    """The first row with margin < 0 (flutter or divergence below the flight Mach, or
    buckled: margin -1), as ``hsvcs margin`` / ``hsvcs heating`` report it."""
    bad = np.flatnonzero(np.asarray(margin) < 0.0)
    if not bad.size:
        return Onset(None, "none", None)
    j = int(bad[0])
    return Onset(float(time_s[j]), kind[j], j)


def prescribed_onset(model: ReducedModel, scenario: HeatingScenario, margin) -> Onset:
    """Time [s] at which the prescribed ramp first makes the plate unstable at the flight
    point: the first row with margin < 0 (``margin``:
    :class:`hsvcs.analysis.boundary.TrajectoryMargin` on ``scenario.rows()``), refined
    between it and the row before by brentq on
    ``M_flutter(T_ref(t), h(t)) / M(t) - 1`` (to 1e-4 s)."""
    from .boundary import flutter_margin

    first = first_unstable(margin.time_s, margin.margin, margin.kind)
    if first.row is None or first.row == 0:
        return first

    def g(t: float) -> float:
        s = scenario.at(t)
        pt = flutter_point(
            model, float(s["t_ref_k"]), float(s["altitude_m"]), mach_max=margin.mach_max
        )
        return min(flutter_margin(pt.kind, pt.mach, float(s["mach"])), 1e3)  # +inf: stable

    j = first.row
    tc = float(brentq(g, float(margin.time_s[j - 1]), float(margin.time_s[j]), xtol=1e-4))
    return Onset(tc, first.kind, j)


@dataclass(frozen=True)
class HeatingCase:
    """One plate along one scenario: the computed field's history (``computed``,
    :class:`hsvcs.analysis.heating_history.HeatingHistory`) and the prescribed ramp's margin
    (``prescribed``, :class:`hsvcs.analysis.boundary.TrajectoryMargin`) on the same rows."""

    scenario: HeatingScenario
    plate: str
    rows: dict[str, np.ndarray]
    coupling: Any
    computed: Any
    prescribed: Any
    computed_onset: Onset
    prescribed_onset: Onset

    @property
    def t0(self) -> float:
        return float(self.coupling.thermal.initial_temperature)

    def prescribed_temperatures(self) -> dict[str, float]:
        """Wall temperatures [K] of the prescribed profile T_0 + T_ref tau(eta) at the
        largest T_ref of the ramp: max, leading edge, chord mean, and T_ref itself."""
        h = self.coupling.model.config.heating
        eta = np.linspace(0.0, 1.0, 2001)
        t_ref = float(np.max(self.rows["t_ref_k"]))
        tau = h.tau_of_eta(eta)
        x, w = np.polynomial.legendre.leggauss(8)  # exact for the polynomial profiles
        mean = 0.5 * float(w @ h.tau_of_eta(0.5 * (x + 1.0)))
        return {
            "t_wall_max_k": self.t0 + t_ref * float(tau.max()),
            "t_leading_edge_k": self.t0 + t_ref * float(tau[0]),
            "t_wall_mean_k": self.t0 + t_ref * mean,
            "t_ref_k": t_ref,
        }

    def computed_temperatures(self) -> dict[str, float]:
        """The computed field's largest max wall, leading-edge and chord-mean temperatures
        [K] and t_ref_equivalent [K] over the trajectory."""
        o = self.computed.outputs
        return {
            "t_wall_max_k": float(np.max(o["t_wall_max_k"])),
            "t_leading_edge_k": float(np.max(o["t_leading_edge_k"])),
            "t_wall_mean_k": float(np.max(o["t_wall_mean_k"])),
            "t_ref_k": float(np.max(o["t_ref_equivalent_k"])),
        }


def heating_case(
    scenario: HeatingScenario,
    plate: str,
    n_modes: int | None = None,
    n_cells: int | None = None,
    max_substep: float | None = None,
    integrator: Callable[[Any], Any] | None = None,
) -> HeatingCase:
    """Run one plate along one scenario with computed heating
    (:func:`hsvcs.analysis.heating_history.heating_history`, as ``hsvcs heating``) and with
    the prescribed ramp (:func:`hsvcs.analysis.boundary.trajectory_margin`, as ``hsvcs
    margin``), on ``scenario.rows()``;
    ``n_cells`` and ``max_substep`` default to the CLI's; ``integrator(coupling)`` gives
    the field's ``advance`` (default the Python reference; the CLI's is compiled,
    :func:`hsvcs.cli.runtime.integrator`)."""
    from ..model.coupling import ThermalCoupling
    from ..model.heating import DEFAULT_CELLS, MAX_SUBSTEP
    from .boundary import MACH_MAX, trajectory_margin
    from .heating_history import heating_history

    model = load_model(plate, n_modes=n_modes)
    rows = scenario.rows()
    coupling = ThermalCoupling.of(model, n_cells=DEFAULT_CELLS if n_cells is None else n_cells)
    computed = heating_history(
        coupling,
        rows["time_s"],
        rows["mach"],
        rows["altitude_m"],
        rows["alpha_rad"],
        max_substep=MAX_SUBSTEP if max_substep is None else max_substep,
        mach_max=MACH_MAX,
        advance=None if integrator is None else integrator(coupling),
    )
    prescribed = trajectory_margin(
        model, rows["time_s"], rows["mach"], rows["altitude_m"], rows["t_ref_k"], MACH_MAX
    )
    return HeatingCase(
        scenario,
        plate,
        rows,
        coupling,
        computed,
        prescribed,
        first_unstable(computed.time_s, computed.margin, computed.kind),
        prescribed_onset(model, scenario, prescribed),
    )


TRAJECTORY_COLUMNS = ("time_s", "mach", "altitude_m", "t_ref_k", "alpha_rad")
"""Columns of the study's ``heating_trajectory_<scenario>.csv`` (``hsvcs margin`` input)."""


def write_trajectory(scenario: HeatingScenario, path: Path) -> Path:
    """The scenario's rows as a trajectory CSV, values written to round-trip exactly."""
    rows = scenario.rows()
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(TRAJECTORY_COLUMNS)
        for i in range(rows["time_s"].size):
            w.writerow([repr(float(rows[c][i])) for c in TRAJECTORY_COLUMNS])
    return path


CASE_COLUMNS = (
    "time_s",
    "mach",
    "altitude_m",
    "alpha_rad",
    "t_ref_prescribed_k",
    "kind_prescribed",
    "flutter_mach_prescribed",
    "margin_prescribed",
    "t_wall_max_k",
    "t_wall_mean_k",
    "t_leading_edge_k",
    "t_ref_equivalent_k",
    "buckled",
    "kind_computed",
    "flutter_mach_computed",
    "margin_computed",
)
"""Columns of ``heating_<scenario>_<plate>.csv``: the flight, the prescribed case (its
T_ref, stability kind, flutter Mach: 0 buckled, NaN stable; margin M_f / M - 1) and the
computed field (temperatures [K], buckled 0/1, kind, flutter Mach, margin)."""


def write_case(case: HeatingCase, path: Path) -> Path:
    r, p, c = case.rows, case.prescribed, case.computed
    o = c.outputs
    rows = [
        [
            r["time_s"][i],
            r["mach"][i],
            r["altitude_m"][i],
            r["alpha_rad"][i],
            r["t_ref_k"][i],
            p.kind[i],
            p.mach_flutter[i],
            p.margin[i],
            o["t_wall_max_k"][i],
            o["t_wall_mean_k"][i],
            o["t_leading_edge_k"][i],
            o["t_ref_equivalent_k"][i],
            int(c.buckled[i]),
            c.kind[i],
            c.flutter_mach[i],
            c.margin[i],
        ]
        for i in range(r["time_s"].size)
    ]
    return _write_csv(path, CASE_COLUMNS, rows)


SUMMARY_COLUMNS = (
    "scenario",
    "plate",
    "heating",
    "t_wall_max_k",
    "t_leading_edge_k",
    "t_wall_mean_k",
    "t_ref_k",
    "flutter_mach_start",
    "flutter_mach_end",
    "min_margin",
    "onset_time_s",
    "onset_kind",
)
"""``heating_summary.csv``: per scenario, plate and heating (prescribed / computed) the
largest temperatures reached [K] (prescribed: of T_0 + T_ref tau; t_ref_k: the ramp's top,
computed: the largest t_ref_equivalent), the flutter Mach at the first and last row (0:
buckled, NaN: stable), the smallest margin and the first loss of stability (time [s],
empty when none within the trajectory; kind)."""


def summary_rows(cases: Sequence[HeatingCase]) -> list[list]:
    out: list[list] = []
    for c in cases:
        for heating, temps, mf, mg, onset in (
            (
                "prescribed",
                c.prescribed_temperatures(),
                c.prescribed.mach_flutter,
                c.prescribed.margin,
                c.prescribed_onset,
            ),
            (
                "computed",
                c.computed_temperatures(),
                c.computed.flutter_mach,
                c.computed.margin,
                c.computed_onset,
            ),
        ):
            out.append(
                [
                    c.scenario.name,
                    c.plate,
                    heating,
                    temps["t_wall_max_k"],
                    temps["t_leading_edge_k"],
                    temps["t_wall_mean_k"],
                    temps["t_ref_k"],
                    float(mf[0]),
                    float(mf[-1]),
                    float(np.min(mg)),
                    "" if onset.time_s is None else onset.time_s,
                    onset.kind,
                ]
            )
    return out


def heating_study_figure(scenario: HeatingScenario, cases: Sequence[HeatingCase]):
    """Three panels: temperature rise against time (computed leading edge, chord mean and
    t_ref_equivalent; the prescribed T_ref), flutter margin against time (both cases, the
    onsets marked), and the rise along the chord at the end (computed field and the
    prescribed T_ref tau(eta))."""
    from .plots import new_figure, suptitle

    fig = new_figure((15.0, 4.8), layout="constrained")
    ax1, ax2, ax3 = fig.subplots(1, 3)
    colors = ("C0", "C1", "C2", "C3")
    eta = np.linspace(0.0, 1.0, 201)
    for k, c in enumerate(cases):
        col = colors[k % len(colors)]
        lab = THESIS_GEOMETRIES[c.plate][0] if c.plate in THESIS_GEOMETRIES else c.plate
        h, o, t0 = c.computed, c.computed.outputs, c.t0
        ax1.plot(h.time_s, o["t_leading_edge_k"] - t0, color=col, label=f"{lab}: leading edge")
        ax1.plot(h.time_s, o["t_wall_mean_k"] - t0, color=col, ls="--", label=f"{lab}: chord mean")
        ax1.plot(
            h.time_s, o["t_ref_equivalent_k"], color=col, ls=":", label=f"{lab}: t_ref_equivalent"
        )
        for margin, ls, onset, name in (
            (c.prescribed.margin, "--", c.prescribed_onset, "prescribed"),
            (h.margin, "-", c.computed_onset, "computed"),
        ):
            ax2.plot(h.time_s, np.clip(margin, -1.0, 5.0), color=col, ls=ls, label=f"{lab}, {name}")
            if onset.time_s is not None:
                ax2.axvline(onset.time_s, color=col, ls=":", lw=1.0)
        ax3.plot(
            eta,
            c.coupling.thermal.at_eta(h.fields[-1], eta) - t0,
            color=col,
            label=f"{lab}: computed",
        )
    c0 = cases[0]
    ax1.plot(c0.rows["time_s"], c0.rows["t_ref_k"], "k-", lw=2, label="prescribed T_ref")
    tau = c0.coupling.model.config.heating.tau_of_eta(eta)
    ax3.plot(eta, c0.rows["t_ref_k"][-1] * tau, "k-", lw=2, label="prescribed T_ref tau(eta)")
    ax2.axhline(0.0, color="k", lw=0.8)
    ax1.set(xlabel="time [s]", ylabel="temperature rise above T_0 [K]")
    ax2.set(xlabel="time [s]", ylabel="flutter margin M_f / M - 1 [-] (clipped to [-1, 5])")
    ax3.set(xlabel="chord fraction eta [-]", ylabel=f"rise at t = {c0.rows['time_s'][-1]:g} s [K]")
    for ax in (ax1, ax2, ax3):
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    suptitle(
        fig,
        f"{scenario.title}: computed aerodynamic heating vs the prescribed T_ref ramp "
        f"(T_0 = {c0.t0:g} K; margin < 0: unstable)",
        fontsize=10,
    )
    return fig


def _margin_cell(margin: np.ndarray, time_s: np.ndarray) -> str:
    i = int(np.argmin(margin))
    return f"{margin[i]:.3g} at {time_s[i]:g} s"


def _onset_cell(o: Onset) -> str:
    return "none within the trajectory" if o.time_s is None else f"{o.time_s:.2f} s ({o.kind})"


def _heating_report(
    out: Path, cases: Sequence[HeatingCase], files: Sequence[Path], n_modes
) -> Path:
    from ..model.heating import DEFAULT_CELLS, MAX_SUBSTEP

    c0 = cases[0]
    cfg = c0.coupling.model.config
    th = cfg.thermal
    lines = [
        "# Computed-heating study (hsvcs)",
        "",
        "Thesis Fig. 15 scenario and the SSP vehicle ascent flown with the temperature "
        "computed from the flight (docs/model.md §13) beside the prescribed T_ref ramp. "
        "Command: `hsvcs study heating --out DIR`.",
        "",
        "## Assumptions",
        "",
        f"- Trajectory rows every {c0.scenario.row_step:g} s (the manoeuvre's Mach, altitude "
        "and pitch alpha, linear in time between rows); files `heating_trajectory_*.csv`, "
        "which `hsvcs margin CONFIG FILE --heating aerodynamic` (computed) and `hsvcs margin "
        "CONFIG FILE` (prescribed, column t_ref_k) read.",
        f"- Computed field: {DEFAULT_CELLS} chordwise cells, ROS2 steps of at most "
        f"{MAX_SUBSTEP:g} s (the CLI defaults); c = {th.specific_heat:g} J/(kg K), k = "
        f"{th.conductivity:g} W/(m K), eps = {th.emissivity:g}, T_0 = "
        f"{th.initial_wall_temperature:g} K (also stress free), transition Re "
        f"{th.transition_reynolds:g}.",
        f"- Prescribed: dT = T_ref tau(eta), {cfg.heating.describe()}, T_ref ramping "
        "linearly as the manoeuvre says.",
        f"- Flutter: p-method at every row, n_modes = {c0.coupling.model.n}"
        f"{'' if n_modes is None else ' (set)'}; margin = M_f / M - 1 (-1 buckled). "
        "Computed case: the first row with margin < 0 (the row resolution); prescribed: "
        "that row refined by brentq in time (1e-4 s).",
        "- Temperature-independent properties and no material limits: the computed "
        "temperatures are far beyond an aluminium structure.",
        "",
        "## Results",
        "",
    ]
    for scen in dict.fromkeys(c.scenario.name for c in cases):
        sc = [c for c in cases if c.scenario.name == scen]
        lines += [f"### {sc[0].scenario.title}", ""]
        rows = []
        for c in sc:
            lab = THESIS_GEOMETRIES[c.plate][0] if c.plate in THESIS_GEOMETRIES else c.plate
            for heating, temps, onset, mf, mg in (
                (
                    "prescribed",
                    c.prescribed_temperatures(),
                    c.prescribed_onset,
                    c.prescribed.mach_flutter,
                    c.prescribed.margin,
                ),
                (
                    "computed",
                    c.computed_temperatures(),
                    c.computed_onset,
                    c.computed.flutter_mach,
                    c.computed.margin,
                ),
            ):
                rows.append(
                    [
                        f"{c.plate} ({lab})",
                        heating,
                        temps["t_wall_max_k"],
                        temps["t_leading_edge_k"],
                        temps["t_wall_mean_k"],
                        temps["t_ref_k"],
                        float(mf[0]),
                        float(mf[-1]),
                        _margin_cell(mg, c.rows["time_s"]),
                        _onset_cell(onset),
                    ]
                )
        lines += _md_table(
            [
                "plate",
                "heating",
                "max wall [K]",
                "leading edge [K]",
                "chord mean [K]",
                "T_ref / t_ref_equivalent [K]",
                "M_f first row",
                "M_f last row",
                "smallest margin",
                "first unstable",
            ],
            rows,
        )
        lines += [
            "",
            "Temperatures: the largest over the trajectory (prescribed: of T_0 + T_ref tau at "
            "the ramp's top). M_f 0: buckled; nan: stable up to the search's top.",
            "",
        ]
    lines += [
        "The computed field is hot in front and cool behind, mostly a uniform rise plus a "
        "chordwise gradient, which the free plate takes up with little stress; the prescribed "
        "profile is self-equilibrated edge heating. So the computed field, though far hotter "
        "(its t_ref_equivalent several times the prescribed T_ref), lowers the flutter Mach "
        "much less (docs/model.md §13).",
        "",
        "## Files",
        "",
        *(f"- `{p.name}`" for p in files),
        "",
        *(f"![{p.stem}]({p.name})" for p in files if p.suffix == ".png"),
        "",
    ]
    path = out / "report.md"
    path.write_text("\n".join(lines))
    return path


@dataclass
class HeatingStudy:
    """What ``run_heating_study`` computed and wrote."""

    out: Path
    cases: list[HeatingCase]
    files: list[Path]
    report: Path

    def case(self, scenario: str, plate: str) -> HeatingCase:
        return next(c for c in self.cases if c.scenario.name == scenario and c.plate == plate)


HEATING_PLATES = ("square", "taper_075_sweep_5")
"""The plates of the thesis' Fig. 15 (:data:`hsvcs.analysis.fig15.PLATES`)."""


def run_heating_study(
    out: str | Path,
    scenarios: Sequence[HeatingScenario] | None = None,
    plates: Sequence[str] = HEATING_PLATES,
    n_modes: int | None = None,
    progress: bool = True,
    n_cells: int | None = None,
    max_substep: float | None = None,
    integrator: Callable[[Any], Any] | None = None,
) -> HeatingStudy:
    """``hsvcs study heating``: every plate along every scenario (default
    :func:`heating_scenarios`) with computed and prescribed heating; writes per scenario
    ``heating_trajectory_<s>.csv``, ``heating_<s>_<plate>.csv`` and ``heating_<s>.png``, then
    ``heating_summary.csv`` and ``report.md`` into ``out``; ``integrator``: as
    :func:`heating_case`'s."""
    from .plots import save
    from .progress import progress_bar

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    scens = tuple(heating_scenarios() if scenarios is None else scenarios)
    jobs = [(s, p) for s in scens for p in plates]
    bar = progress_bar(jobs, desc="heating study", unit="case", disable=not progress)
    cases: list[HeatingCase] = []
    files: list[Path] = []
    with warnings.catch_warnings():
        # the cold flutter points lie beyond M tau_w = 1 (as in the thesis study)
        warnings.simplefilter("ignore", PistonTheoryWarning)
        for s, p in bar:
            bar.set_postfix_str(f"{s.name} {p}")
            cases.append(heating_case(s, p, n_modes, n_cells, max_substep, integrator))
    for s in scens:
        sc = [c for c in cases if c.scenario is s]
        files.append(write_trajectory(s, out / f"heating_trajectory_{s.name}.csv"))
        files += [write_case(c, out / f"heating_{s.name}_{c.plate}.csv") for c in sc]
        files.append(save(heating_study_figure(s, sc), out / f"heating_{s.name}.png"))
    files.append(_write_csv(out / "heating_summary.csv", SUMMARY_COLUMNS, summary_rows(cases)))
    return HeatingStudy(out, cases, files, _heating_report(out, cases, files, n_modes))
