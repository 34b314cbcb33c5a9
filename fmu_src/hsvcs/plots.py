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

K_TO_DEGF = 1.8  # a temperature difference of 1 K is 1.8 degF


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
