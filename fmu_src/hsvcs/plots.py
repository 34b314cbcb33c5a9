"""Figures people would rather look at than read (matplotlib, Agg backend).

Temperatures are T_ref in K inside; plots that reproduce the thesis may show
degF on their axes (converted here, at the edge).
"""
from __future__ import annotations

from pathlib import Path
from typing import Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .basis import deflection_basis  # noqa: E402
from .structure import natural_modes  # noqa: E402
from .surface import SurfaceMatrices  # noqa: E402
from .units import K_TO_DEGF  # noqa: E402,F401  (re-exported for the plotting modules)



def mode_grid(surface: SurfaceMatrices, n: int = 41) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(x, y, phi) on an n x n grid of the planform: phi (n_ritz, n, n) basis values."""
    pf = surface.planform
    xi, eta = np.meshgrid(np.linspace(0, 1, n), np.linspace(0, 1, n), indexing="ij")
    x = pf.span * xi
    y = pf.leading_edge(x) + pf.chord(x) * eta
    phi = deflection_basis(pf, surface.config.discretization.terms, x.ravel(), y.ravel()).v
    return x, y, phi.reshape(-1, n, n)


def plot_modes(surface: SurfaceMatrices, path: str | Path, delta_ts: Sequence[float] = (0.0,),
               n_modes: int = 4) -> Path:
    """Contours of the first ``n_modes`` mode shapes (normalized to unit peak) of the
    plate heated to each T_ref [K] in ``delta_ts``; one row per temperature."""
    x, y, phi = mode_grid(surface)
    rows = len(delta_ts)
    fig, axes = plt.subplots(rows, n_modes, figsize=(3.0 * n_modes, 3.2 * rows), squeeze=False)
    outline = surface.planform.outline()
    for r, dt in enumerate(delta_ts):
        omega, vec = natural_modes(surface.ritz.K + dt * surface.ritz.KT1, surface.ritz.M, n_modes)
        for k in range(n_modes):
            ax = axes[r, k]
            w = np.tensordot(vec[:, k], phi, 1)
            w = w / w.flat[np.abs(w).argmax()]
            cs = ax.contourf(y, x, w, levels=np.linspace(-1, 1, 21), cmap="RdBu_r")
            ax.contour(y, x, w, levels=[0.0], colors="k", linewidths=0.8)
            ax.plot(outline[:, 1], outline[:, 0], "k-", lw=1)
            f = omega[k] / (2 * np.pi)
            ax.set_title(f"mode {k + 1}: {f:.2f} Hz\nT_ref = {dt:g} K "
                         f"({dt * K_TO_DEGF:g} degF)", fontsize=9)
            ax.set_aspect("equal")
            ax.set_xlabel("y (chordwise, flow ->) [m]")
            if k == 0:
                ax.set_ylabel("x (span) [m]")
    fig.colorbar(cs, ax=axes, shrink=0.6, label="w / max|w|")
    fig.suptitle(f"{surface.config.name}: mode shapes ({surface.config.heating.profile} "
                 f"heating profile, amplitude {surface.config.heating.amplitude:g})")
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_frequencies(temps_k: np.ndarray, freqs_hz: np.ndarray, labels: Sequence[str],
                     path: str | Path, title: str = "") -> Path:
    """Frequencies [Hz] against T_ref, axis in degF like the thesis (Figs. 10-11).

    ``freqs_hz`` has shape (n_curves, n_temps, n_modes); one colour per curve."""
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    for i, label in enumerate(labels):
        for k in range(freqs_hz.shape[2]):
            ax.plot(temps_k * K_TO_DEGF, freqs_hz[i, :, k], color=f"C{i}",
                    ls=["-", "--", ":", "-."][k % 4], label=f"{label}, mode {k + 1}")
    return _save_temperature_plot(fig, ax, path, title, "Change in temperature T_ref [degF]",
                                  "Frequency [Hz]", legend_size=7)


def _save_temperature_plot(fig, ax, path: str | Path, title: str, xlabel: str, ylabel: str,
                           legend_size: int = 8) -> Path:
    """Labels, grid, legend and title of a degF-axis plot; save it as PNG and close it."""
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=legend_size)
    ax.set_title(title, fontsize=9)
    path = Path(path)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_flutter_mach(temps_k: np.ndarray, curves: Sequence[tuple[str, np.ndarray]],
                      path: str | Path, title: str = "",
                      reference: Sequence[tuple[str, np.ndarray]] = ()) -> Path:
    """Flutter Mach against T_ref [K], axis in degF like the thesis (Figs. 12-13).

    ``curves``: (label, Mach per temperature; NaN where buckled/stable) drawn
    solid; ``reference`` curves are drawn thin and dashed."""
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    for i, (label, mach) in enumerate(curves):
        ax.plot(temps_k * K_TO_DEGF, mach, color=f"C{i}", marker="o", ms=3, lw=1.4, label=label)
    for label, mach in reference:
        ax.plot(temps_k * K_TO_DEGF, mach, color="0.5", ls="--", lw=1.0, label=label)
    ax.set_xlim(temps_k[0] * K_TO_DEGF, temps_k[-1] * K_TO_DEGF)
    return _save_temperature_plot(fig, ax, path, title, "Temperature increase T_ref [degF]",
                                  "Flutter Mach number")


def plot_planform(surface: SurfaceMatrices, path: str | Path) -> Path:
    """Planform with the coordinate system, pivot line, tip output point and the
    FMU's inputs and outputs (for the README)."""
    pf, cfg = surface.planform, surface.config
    fig, ax = plt.subplots(figsize=(8.5, 5.2))
    out = pf.outline()
    ax.fill(out[:, 1], out[:, 0], color="#dde8f3", ec="k", lw=1.5)
    yp = cfg.pivot
    ax.axvline(yp, color="C3", ls="--", lw=1)
    ax.text(yp + 0.05, -0.35, "pivot line y = y_p", color="C3", fontsize=8)
    xs = np.linspace(0, pf.span, 2)
    f = cfg.planform.sweep_reference
    ax.plot(pf.leading_edge(xs) + f * pf.chord(xs), xs, color="C2", lw=1, ls=":")
    ax.text(float(pf.leading_edge(0.5 * pf.span) + f * pf.chord(0.5 * pf.span)) + 0.05,
            0.5 * pf.span, f"swept line\n(chord fraction {f:g})", color="C2", fontsize=8)
    xt, yt = pf.tip_midchord
    ax.plot([yt], [xt], "ko")
    ax.annotate("tip_displacement\n(tip mid-chord, w up)", (yt, xt), (pf.root_chord + 0.4, xt + 0.1),
                arrowprops={"arrowstyle": "->"}, fontsize=8)
    ax.plot([0, pf.root_chord], [0, 0], color="k", lw=4)
    ax.text(0.0, -0.25, "clamped root x = 0", fontsize=8)
    ax.annotate("", (1.2, -0.9), (-0.2, -0.9), arrowprops={"arrowstyle": "->", "lw": 2})
    ax.text(-0.2, -1.15, "free stream U = M a_inf (+y)", fontsize=8)
    ax.annotate("", (-0.9, 1.0), (-0.9, 0.0), arrowprops={"arrowstyle": "->"})
    ax.annotate("", (-0.1, 0.0), (-0.9, 0.0), arrowprops={"arrowstyle": "->"})
    ax.text(-1.3, 1.08, "x (span)", fontsize=8)
    ax.text(-0.35, 0.08, "y", fontsize=8)
    ax.text(pf.root_chord + 0.6, 2.4,
            "FMU inputs\n alpha, alpha_dot, alpha_ddot (rigid pitch, nose up)\n"
            " h_dot, h_ddot (rigid plunge, down)\n mach, q_inf, a_inf (free stream)\n"
            " delta_T (heating T_ref, K)\n\nFMU outputs\n tip_displacement, lift, pivot_moment\n"
            " Q[k], q_modal[k] (cold modes)\n stability_margin, buckled",
            fontsize=8, va="top", family="monospace")
    ax.set_aspect("equal")
    ax.set_xlim(-1.4, pf.root_chord + 5.2)
    ax.set_ylim(-1.4, pf.span + 0.5)
    ax.set_xlabel("y [m]")
    ax.set_ylabel("x [m]")
    ax.set_title(f"{cfg.name}: r = {pf.taper:g}, sweep {np.degrees(pf.sweep):g} deg, "
                 f"span {pf.span:g} m, root chord {pf.root_chord:g} m", fontsize=9)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
