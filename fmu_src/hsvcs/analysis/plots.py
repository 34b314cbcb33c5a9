"""Figures people would rather look at than read (matplotlib).

Every figure is a :class:`matplotlib.figure.Figure` on its own Agg canvas: no
pyplot, no global backend change, nothing happens at import. Temperatures are
T_ref in K on every axis; the figures that reproduce the thesis (Figs. 10-13) add a
secondary degF axis (``degf_axis``, converted here, at the edge). Layouts are
constrained and titles wrapped to the figure's width (:func:`suptitle`), so nothing is
cut off; legends sit outside the data.
"""

from __future__ import annotations

import textwrap
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from ..model.basis import deflection_basis
from ..model.structure import natural_modes
from ..model.surface import SurfaceMatrices
from ..model.units import K_TO_DEGF

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure
    from matplotlib.text import Text

    from .flutter import InstabilityResult, Loci


def new_figure(
    figsize: tuple[float, float], layout: Literal["constrained", "tight"] | None = None
) -> Figure:
    """A figure attached to its own Agg canvas (no pyplot state); ``layout``: matplotlib's
    layout engine ("constrained": room for titles, labels and outside legends)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, layout=layout)
    FigureCanvasAgg(fig)
    return fig


TITLE_WIDTH = 0.96
"""Widest a title may be, as a fraction of the figure's width."""


def suptitle(fig: Figure, title: str, fontsize: float = 9) -> Text:
    """``fig.suptitle(title)``, its lines wrapped at spaces until it is at most
    :data:`TITLE_WIDTH` of the figure wide (it is centred on the figure)."""
    text = fig.suptitle(title, fontsize=fontsize)
    renderer = fig.canvas.get_renderer()  # type: ignore[attr-defined]
    lines = title.splitlines()
    width = max((len(line) for line in lines), default=0)
    while text.get_window_extent(renderer).width > TITLE_WIDTH * fig.bbox.width and width > 10:
        width -= max(1, width // 10)
        text.set_text("\n".join(textwrap.fill(line, width) for line in lines))
    return text


def degf_axis(ax: Axes, label: str = "T_ref [degF] (thesis axis)") -> None:
    """A secondary x axis on top in degF for an axis of T_ref [K] (a temperature
    difference: degF = 1.8 K, no offset)."""
    to_f: Callable[[Any], Any] = lambda k: np.asarray(k) * K_TO_DEGF
    to_k: Callable[[Any], Any] = lambda f: np.asarray(f) / K_TO_DEGF
    sec = ax.secondary_xaxis("top", functions=(to_f, to_k))
    sec.set_xlabel(label)


def save(fig: Figure, path: str | Path, dpi: int = 110) -> Path:
    """Write ``fig`` as PNG to ``path`` (parent folders created); returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    return path


def _finish(
    fig: Figure, axes: Sequence[Axes], path: str | Path, title: str | None, dpi: int
) -> Path:
    """Grid on ``axes``, the title (if any), saved to ``path``."""
    for ax in axes:
        ax.grid(True, alpha=0.3)
    if title:
        suptitle(fig, title)
    return save(fig, path, dpi=dpi)


def mark_outside(
    ax: Axes, x: np.ndarray, y: np.ndarray, outside: np.ndarray, label: bool = True
) -> None:
    """Hollow red rings on the points outside piston theory's range (docs/model.md §10)."""
    outside = np.asarray(outside, dtype=bool)
    if outside.any():
        ax.plot(
            np.asarray(x)[outside],
            np.asarray(y)[outside],
            "o",
            mfc="none",
            mec="r",
            ms=7,
            label="outside piston theory's range" if label else None,
        )


def mode_grid(surface: SurfaceMatrices, n: int = 41) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(x, y, phi) on an n x n grid of the planform: phi (n_ritz, n, n) basis values."""
    pf = surface.planform
    xi, eta = np.meshgrid(np.linspace(0, 1, n), np.linspace(0, 1, n), indexing="ij")
    x = pf.span * xi
    y = pf.leading_edge(x) + pf.chord(x) * eta
    phi = deflection_basis(pf, surface.config.discretization.terms, x.ravel(), y.ravel()).v
    return x, y, phi.reshape(-1, n, n)


def plot_modes(
    surface: SurfaceMatrices, path: str | Path, t_refs: Sequence[float] = (0.0,), n_modes: int = 4
) -> Path:
    """Contours of the first ``n_modes`` mode shapes (normalized to unit peak) of the
    plate heated to each T_ref [K] in ``t_refs``; one row per temperature."""
    x, y, phi = mode_grid(surface)
    rows = len(t_refs)
    fig = new_figure((3.0 * n_modes, 3.2 * rows), layout="constrained")
    axes = fig.subplots(rows, n_modes, squeeze=False)
    outline = surface.planform.outline()
    for r, dt in enumerate(t_refs):
        omega, vec = natural_modes(surface.ritz.K + dt * surface.ritz.KT1, surface.ritz.M, n_modes)
        for k in range(n_modes):
            ax = axes[r, k]
            w = np.tensordot(vec[:, k], phi, 1)
            w = w / w.flat[np.abs(w).argmax()]
            cs = ax.contourf(y, x, w, levels=np.linspace(-1, 1, 21), cmap="RdBu_r")
            ax.contour(y, x, w, levels=[0.0], colors="k", linewidths=0.8)
            ax.plot(outline[:, 1], outline[:, 0], "k-", lw=1)
            f = omega[k] / (2 * np.pi)
            ax.set_title(f"mode {k + 1}: {f:.2f} Hz\nT_ref = {dt:g} K", fontsize=9)
            ax.set_aspect("equal")
            ax.set_xlabel("y (chordwise, flow ->) [m]")
            if k == 0:
                ax.set_ylabel("x (span) [m]")
    fig.colorbar(cs, ax=axes, shrink=0.6, label="w / max|w|")
    suptitle(
        fig,
        f"{surface.config.name}: mode shapes ({surface.config.heating.profile} "
        f"heating profile, amplitude {surface.config.heating.amplitude:g})",
        fontsize=12,
    )
    return save(fig, path)


def plot_frequencies(
    t_ref_k: np.ndarray,
    freqs_hz: np.ndarray,
    labels: Sequence[str],
    path: str | Path,
    title: str = "",
    degf: bool = False,
) -> Path:
    """Frequencies [Hz] against T_ref [K] (``degf``: with the thesis' degF axis on top,
    Figs. 10-11).

    ``freqs_hz`` has shape (n_curves, n_temps, n_modes); one colour per curve."""
    fig = new_figure((6.5, 4.5), layout="constrained")
    ax = fig.subplots()
    for i, label in enumerate(labels):
        for k in range(freqs_hz.shape[2]):
            ax.plot(
                t_ref_k,
                freqs_hz[i, :, k],
                color=f"C{i}",
                ls=["-", "--", ":", "-."][k % 4],
                label=f"{label}, mode {k + 1}",
            )
    return _save_temperature_plot(fig, ax, path, title, "Frequency [Hz]", degf=degf, legend_size=7)


def _save_temperature_plot(
    fig: Figure,
    ax: Axes,
    path: str | Path,
    title: str,
    ylabel: str,
    degf: bool = False,
    legend_size: int = 8,
) -> Path:
    """Labels (T_ref [K] on x; ``degf``: the thesis' degF axis on top), grid, legend and
    title of a plot against temperature; save it as PNG."""
    ax.set_xlabel("temperature rise T_ref [K]")
    ax.set_ylabel(ylabel)
    if degf:
        degf_axis(ax)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=legend_size)
    if title:
        suptitle(fig, title)
    return save(fig, path)


def plot_flutter_mach(
    t_ref_k: np.ndarray,
    curves: Sequence[tuple[str, np.ndarray]],
    path: str | Path,
    title: str = "",
    reference: Sequence[tuple[str, np.ndarray]] = (),
    outside: Sequence[np.ndarray] = (),
    degf: bool = False,
    companions: Sequence[tuple[str, np.ndarray]] = (),
) -> Path:
    """Flutter Mach against T_ref [K] (``degf``: with the thesis' degF axis on top,
    Figs. 12-13).

    ``curves``: (label, Mach per temperature; NaN where buckled/stable) drawn
    solid; ``reference`` curves are drawn thin and dashed; ``outside``: per curve,
    True where the point lies outside piston theory's range (ringed in red);
    ``companions``: per curve, a second one (another theory) dashed in its colour."""
    fig = new_figure((6.5, 4.5), layout="constrained")
    ax = fig.subplots()
    for i, (label, mach) in enumerate(curves):
        ax.plot(t_ref_k, mach, color=f"C{i}", marker="o", ms=3, lw=1.4, label=label)
        if i < len(outside):
            mark_outside(ax, t_ref_k, mach, outside[i], label=i == 0)
    for i, (label, mach) in enumerate(companions):
        ax.plot(t_ref_k, mach, color=f"C{i}", ls="--", marker="s", ms=2.5, lw=1.2, label=label)
    for label, mach in reference:
        ax.plot(t_ref_k, mach, color="0.5", ls="--", lw=1.0, label=label)
    ax.set_xlim(t_ref_k[0], t_ref_k[-1])
    return _save_temperature_plot(fig, ax, path, title, "Flutter Mach number", degf=degf)


def plot_planform(surface: SurfaceMatrices, path: str | Path) -> Path:
    """Planform with the coordinate system, pivot line, tip output point and the
    FMU's inputs and outputs (for the README)."""
    pf, cfg = surface.planform, surface.config
    fig = new_figure((8.5, 5.2), layout="constrained")
    ax = fig.subplots()
    out = pf.outline()
    ax.fill(out[:, 1], out[:, 0], color="#dde8f3", ec="k", lw=1.5)
    yp = cfg.pivot
    ax.axvline(yp, color="C3", ls="--", lw=1)
    ax.text(yp + 0.05, -0.35, "pivot line y = y_p", color="C3", fontsize=8)
    xs = np.linspace(0, pf.span, 2)
    f = cfg.planform.sweep_reference
    ax.plot(pf.leading_edge(xs) + f * pf.chord(xs), xs, color="C2", lw=1, ls=":")
    ax.text(
        float(pf.leading_edge(0.5 * pf.span) + f * pf.chord(0.5 * pf.span)) + 0.05,
        0.5 * pf.span,
        f"swept line\n(chord fraction {f:g})",
        color="C2",
        fontsize=8,
    )
    xt, yt = pf.tip_midchord
    ax.plot([yt], [xt], "ko")
    ax.annotate(
        "tip_displacement\n(tip mid-chord, w up)",
        (yt, xt),
        (pf.root_chord + 0.4, xt + 0.1),
        arrowprops={"arrowstyle": "->"},
        fontsize=8,
    )
    ax.plot([0, pf.root_chord], [0, 0], color="k", lw=4)
    ax.text(0.0, -0.25, "clamped root x = 0", fontsize=8)
    ax.annotate("", (1.2, -0.9), (-0.2, -0.9), arrowprops={"arrowstyle": "->", "lw": 2})
    ax.text(-0.2, -1.15, "free stream U = M a_inf (+y)", fontsize=8)
    ax.annotate("", (-0.9, 1.0), (-0.9, 0.0), arrowprops={"arrowstyle": "->"})
    ax.annotate("", (-0.1, 0.0), (-0.9, 0.0), arrowprops={"arrowstyle": "->"})
    ax.text(-1.3, 1.08, "x (span)", fontsize=8)
    ax.text(-0.35, 0.08, "y", fontsize=8)
    ax.text(
        pf.root_chord + 0.6,
        2.4,
        "FMU inputs\n alpha, alpha_dot, alpha_ddot (rigid pitch, nose up)\n"
        " h_dot, h_ddot (rigid plunge, down)\n mach, q_inf, a_inf (free stream)\n"
        " delta_T (heating T_ref, K)\n\nFMU outputs\n tip_displacement, lift, pivot_moment\n"
        " Q[k], q_modal[k] (cold modes)\n stability_margin, buckled",
        fontsize=8,
        va="top",
        family="monospace",
    )
    ax.set_aspect("equal")
    ax.set_xlim(-1.4, pf.root_chord + 5.2)
    ax.set_ylim(-1.4, pf.span + 0.5)
    ax.set_xlabel("y [m]")
    ax.set_ylabel("x [m]")
    suptitle(
        fig,
        f"{cfg.name}: r = {pf.taper:g}, sweep {np.degrees(pf.sweep):g} deg, "
        f"span {pf.span:g} m, root chord {pf.root_chord:g} m",
    )
    return save(fig, path, dpi=100)


def plot_loci(
    result: Loci,
    path: str | Path,
    *,
    title: str | None = None,
    instability: InstabilityResult | None = None,
    xlabel: str = "Mach number",
    dpi: int = 120,
) -> Path:
    """Three-panel V-g style PNG of every branch (column) of ``result`` against Mach:
    Re(lambda) [1/s], the same zoomed about Re = 0, and the frequency [Hz]; one legend
    entry per branch (its frequency at the first Mach). ``instability``: the critical
    point, marked on every panel. One legend for the figure, below the panels (never over
    a curve)."""
    fig = new_figure((7.5, 9.5), layout="constrained")
    ax1, ax0, ax2 = fig.subplots(3, 1, sharex=True)
    m = result.machs
    for j in range(result.eigenvalues.shape[1]):
        label = f"branch {j + 1} ({result.frequency_hz[0, j]:.4g} Hz at M = {m[0]:.3g})"
        (line,) = ax1.plot(m, result.real[:, j], lw=1.2, label=label)
        ax0.plot(m, result.real[:, j], lw=1.2, color=line.get_color())
        ax2.plot(m, result.frequency_hz[:, j], lw=1.2, color=line.get_color())
    # zoom: the growth-rate range of the least damped branches over the window
    g = np.sort(result.real, axis=1)[:, -2:]
    span = float(np.nanmax(np.abs(g))) if g.size else 1.0
    ax0.set_ylim(-0.25 * span - 1e-12, 0.25 * span + 1e-12)
    for ax in (ax1, ax0):
        ax.axhline(0.0, color="k", lw=0.6)
    ax1.set_ylabel("Re(lambda) [1/s]")
    ax0.set_ylabel("Re(lambda) [1/s], zoom")
    ax2.set_ylabel("frequency [Hz]")
    ax2.set_xlabel(xlabel)
    if instability is not None and instability.mach is not None:
        mf, ff = instability.mach, instability.frequency_hz
        text = f"{instability.kind} at M = {mf:.4g}, {ff:.4g} Hz"
        for ax in (ax1, ax0, ax2):
            ax.axvline(mf, color="r", ls="--", lw=0.8)
        ax0.plot([mf], [0.0], "r*", ms=12, label=text)
        ax2.plot([mf], [ff], "r*", ms=12)
    handles, labels = ax1.get_legend_handles_labels()
    h0, l0 = ax0.get_legend_handles_labels()
    fig.legend(handles + h0, labels + l0, loc="outside lower center", ncol=2, fontsize=7)
    return _finish(fig, (ax1, ax0, ax2), path, title, dpi)


def plot_vg(
    result: Any,
    path: str | Path,
    *,
    title: str | None = None,
    g_line: float = 0.03,
    dpi: int = 120,
) -> Path:
    """V-g and V-f of tracked branches (:class:`hsvcs.analysis.vg.VgResult`): damping
    g = 2 Re / |Im| [-] and frequency [Hz] of every branch against the parameter (Mach, or
    q_inf [Pa]), one colour per branch labelled by the cold mode it starts from; each
    branch's Re = 0 crossing marked (star), the g = 0 and g = ``g_line`` lines drawn."""
    fig = new_figure((8.0, 8.5), layout="constrained")
    ax_g, ax_f = fig.subplots(2, 1, sharex=True)
    x = result.values
    g = np.where(np.isfinite(result.damping_g), result.damping_g, np.nan)
    f = result.frequency_hz
    n = g.shape[1]
    cmap = "tab20" if n > 10 else "tab10"
    from matplotlib import colormaps

    colors = colormaps[cmap].resampled(max(n, 2))
    for j, k in enumerate(result.cold_modes):
        c = colors(j % colors.N)
        ax_g.plot(x, g[:, j], lw=1.1, color=c, label=f"mode {int(k) + 1} ({f[0, j]:.4g} Hz)")
        ax_f.plot(x, f[:, j], lw=1.1, color=c)
    for cr in result.crossings:
        c = colors(cr.branch % colors.N)
        ax_g.plot([cr.value], [0.0], "*", ms=11, color=c, mec="k", mew=0.6)
        ax_f.plot([cr.value], [cr.frequency_hz], "*", ms=11, color=c, mec="k", mew=0.6)
    first = result.first_crossing
    if first is not None:
        for ax in (ax_g, ax_f):
            ax.axvline(first.value, color="r", ls="--", lw=0.8)
    ax_g.axhline(0.0, color="k", lw=0.7)
    ax_g.axhline(g_line, color="r", lw=0.9, ls=":", label=f"g = {g_line:g}")
    finite = g[np.isfinite(g)]
    lo = max(float(finite.min()) if finite.size else -0.1, -1.0)
    hi = min(max(float(finite.max()) if finite.size else 0.0, 2 * g_line), 1.0)
    pad = 0.05 * (hi - lo)
    ax_g.set_ylim(lo - pad, hi + pad)
    ax_g.set_ylabel("damping g = 2 Re / |Im| [-]")
    ax_f.set_ylabel("frequency [Hz]")
    ax_f.set_xlabel("Mach number" if result.parameter == "mach" else "dynamic pressure q_inf [Pa]")
    fig.legend(loc="outside right upper", fontsize=7)
    return _finish(fig, (ax_g, ax_f), path, title, dpi)


def plot_envelope(
    env: Any,
    path: str | Path,
    *,
    margin: Any = None,
    trajectory_q: np.ndarray | None = None,
    dpi: int = 110,
) -> Path:
    """The flutter boundary (:class:`hsvcs.analysis.envelope.Envelope`) in Mach-altitude and
    Mach-q, one curve per T_ref [K], with a trajectory
    (:class:`hsvcs.analysis.boundary.TrajectoryMargin`) overlaid and its margin against time
    (points with a negative margin in red)."""
    panels = 3 if margin is not None else 2
    fig = new_figure((5.0 * panels, 4.8), layout="constrained")
    axes = fig.subplots(1, panels)
    ax_h, ax_q = axes[0], axes[1]
    for i, t in enumerate(env.t_ref_k):
        c = f"C{i % 10}"
        ax_h.plot(
            env.mach[i], env.altitude_m / 1e3, color=c, marker="o", ms=2.5, label=f"T_ref = {t:g} K"
        )
        ax_q.plot(env.mach[i], env.q_pa[i], color=c, marker="o", ms=2.5)
        mark_outside(ax_h, env.mach[i], env.altitude_m / 1e3, env.outside_piston[i], label=i == 0)
    if margin is not None:
        bad = margin.margin < 0
        ax_h.plot(margin.mach, margin.altitude_m / 1e3, "k-", lw=1.2, label="trajectory")
        if bad.any():
            ax_h.plot(
                margin.mach[bad], margin.altitude_m[bad] / 1e3, "rx", ms=6, label="margin < 0"
            )
        if trajectory_q is not None:
            ax_q.plot(margin.mach, trajectory_q, "k-", lw=1.2)
            ax_q.plot(margin.mach[bad], trajectory_q[bad], "rx", ms=6)
        ax_m = axes[2]
        m = np.where(np.isfinite(margin.margin), margin.margin, np.nan)
        ax_m.plot(margin.time_s, m, "k.-", lw=1.0)
        ax_m.plot(margin.time_s[bad], m[bad], "rx", ms=6)
        ax_m.axhline(0.0, color="r", lw=0.8)
        ax_m.set_xlabel("time [s]")
        ax_m.set_ylabel("flutter margin M_flutter / M - 1 [-]")
        ax_m.set_title("margin along the trajectory (at its own T_ref)", fontsize=9)
        ax_m.grid(True, alpha=0.3)
    ax_h.set_xlabel("Mach number")
    ax_h.set_ylabel("altitude [km]")
    ax_q.set_xlabel("Mach number")
    ax_q.set_ylabel("dynamic pressure q_inf [Pa]")
    ax_q.set_yscale("log")
    for ax in (ax_h, ax_q):
        ax.grid(True, alpha=0.3)
    fig.legend(loc="outside lower center", ncol=min(6, len(env.t_ref_k) + 3), fontsize=7)
    suptitle(
        fig,
        f"{env.model_name}: flutter boundary (unstable to the right of a curve; stable up to "
        f"Mach {env.mach_max:g} where it ends)",
    )
    return save(fig, path, dpi=dpi)
