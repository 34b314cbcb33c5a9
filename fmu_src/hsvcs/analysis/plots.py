"""Figures people would rather look at than read (matplotlib).

Every figure is a :class:`matplotlib.figure.Figure` on its own Agg canvas: no
pyplot, no global backend change, nothing happens at import. Temperatures are
T_ref in K inside; plots that reproduce the thesis may show degF on their axes
(converted here, at the edge).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..model.basis import deflection_basis
from ..model.structure import natural_modes
from ..model.surface import SurfaceMatrices
from ..model.units import K_TO_DEGF

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from .flutter import InstabilityResult, Loci


def new_figure(figsize: tuple[float, float]) -> Figure:
    """A figure attached to its own Agg canvas (no pyplot state)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize)
    FigureCanvasAgg(fig)
    return fig


def save(fig: Figure, path: str | Path, dpi: int = 110) -> Path:
    """Write ``fig`` as PNG to ``path`` (parent folders created); returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    return path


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
    fig = new_figure((3.0 * n_modes, 3.2 * rows))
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
            ax.set_title(
                f"mode {k + 1}: {f:.2f} Hz\nT_ref = {dt:g} K ({dt * K_TO_DEGF:g} degF)", fontsize=9
            )
            ax.set_aspect("equal")
            ax.set_xlabel("y (chordwise, flow ->) [m]")
            if k == 0:
                ax.set_ylabel("x (span) [m]")
    fig.colorbar(cs, ax=axes, shrink=0.6, label="w / max|w|")
    fig.suptitle(
        f"{surface.config.name}: mode shapes ({surface.config.heating.profile} "
        f"heating profile, amplitude {surface.config.heating.amplitude:g})"
    )
    return save(fig, path)


def plot_frequencies(
    t_ref_k: np.ndarray,
    freqs_hz: np.ndarray,
    labels: Sequence[str],
    path: str | Path,
    title: str = "",
) -> Path:
    """Frequencies [Hz] against T_ref, axis in degF like the thesis (Figs. 10-11).

    ``freqs_hz`` has shape (n_curves, n_temps, n_modes); one colour per curve."""
    fig = new_figure((6.5, 4.5))
    ax = fig.subplots()
    for i, label in enumerate(labels):
        for k in range(freqs_hz.shape[2]):
            ax.plot(
                t_ref_k * K_TO_DEGF,
                freqs_hz[i, :, k],
                color=f"C{i}",
                ls=["-", "--", ":", "-."][k % 4],
                label=f"{label}, mode {k + 1}",
            )
    return _save_temperature_plot(
        fig, ax, path, title, "Change in temperature T_ref [degF]", "Frequency [Hz]", legend_size=7
    )


def _save_temperature_plot(
    fig: Figure,
    ax: Axes,
    path: str | Path,
    title: str,
    xlabel: str,
    ylabel: str,
    legend_size: int = 8,
) -> Path:
    """Labels, grid, legend and title of a degF-axis plot; save it as PNG and close it."""
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=legend_size)
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    return save(fig, path)


def plot_flutter_mach(
    t_ref_k: np.ndarray,
    curves: Sequence[tuple[str, np.ndarray]],
    path: str | Path,
    title: str = "",
    reference: Sequence[tuple[str, np.ndarray]] = (),
    outside: Sequence[np.ndarray] = (),
) -> Path:
    """Flutter Mach against T_ref [K], axis in degF like the thesis (Figs. 12-13).

    ``curves``: (label, Mach per temperature; NaN where buckled/stable) drawn
    solid; ``reference`` curves are drawn thin and dashed; ``outside``: per curve,
    True where the point lies outside piston theory's range (ringed in red)."""
    fig = new_figure((6.5, 4.5))
    ax = fig.subplots()
    for i, (label, mach) in enumerate(curves):
        ax.plot(t_ref_k * K_TO_DEGF, mach, color=f"C{i}", marker="o", ms=3, lw=1.4, label=label)
        if i < len(outside):
            mark_outside(ax, t_ref_k * K_TO_DEGF, mach, outside[i], label=i == 0)
    for label, mach in reference:
        ax.plot(t_ref_k * K_TO_DEGF, mach, color="0.5", ls="--", lw=1.0, label=label)
    ax.set_xlim(t_ref_k[0] * K_TO_DEGF, t_ref_k[-1] * K_TO_DEGF)
    return _save_temperature_plot(
        fig, ax, path, title, "Temperature increase T_ref [degF]", "Flutter Mach number"
    )


def plot_planform(surface: SurfaceMatrices, path: str | Path) -> Path:
    """Planform with the coordinate system, pivot line, tip output point and the
    FMU's inputs and outputs (for the README)."""
    pf, cfg = surface.planform, surface.config
    fig = new_figure((8.5, 5.2))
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
    ax.set_title(
        f"{cfg.name}: r = {pf.taper:g}, sweep {np.degrees(pf.sweep):g} deg, "
        f"span {pf.span:g} m, root chord {pf.root_chord:g} m",
        fontsize=9,
    )
    fig.tight_layout()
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
    point, marked on every panel."""
    fig = new_figure((7.5, 9.0))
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
        ax2.plot([mf], [ff], "r*", ms=12, label=text)
        ax0.legend(loc="best", fontsize=8)
    ax1.legend(loc="lower left", fontsize=7, ncol=2)
    for ax in (ax1, ax0, ax2):
        ax.grid(True, alpha=0.3)
    if title:
        ax1.set_title(title, fontsize=9)
    fig.tight_layout()
    return save(fig, path, dpi=dpi)
