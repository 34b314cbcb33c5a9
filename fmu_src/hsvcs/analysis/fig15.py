"""Thesis Fig. 15: tip displacement in the Fig. 14-15 manoeuvre, simulated with the FMU.

The scenario (:func:`hsvcs.analysis.manoeuvre.thesis_fig15`): Mach 12 at 85,000 ft for
20 s, rigid pitch ``alpha = 2 deg sin(2 pi 0.5 t)`` and plunge
``h = 0.5 m sin(2 pi 0.25 t)`` (down positive) with their exact derivatives,
and a linear heating ramp of T_ref from 0 to 300 degF (166.67 K) over the 20 s,
chordwise profile ``tau = 1.35 (2 eta - 1)^2``. The shipped square plate
(``square``) and tapered swept plate (``taper_075_sweep_5``) run through the
built ``HSVControlSurface.fmu`` with ``fmpy.simulate_fmu`` (the FMU's ``config``
parameter selects the plate), inputs held over each communication step.

The tip response is mostly the quasi-static answer to the slow manoeuvre
(0.25-0.5 Hz, far below the plate's modes); the elastic oscillation is its
part above :data:`HIGHPASS_HZ` (zero-phase Butterworth high-pass). At Mach 12
the p-method puts the square plate's flutter at T_ref = 157 K, 18.9 s into the
ramp: its oscillation decays until then and grows after it, steeply but from a
very small amplitude, so the growth shows in the last second. The tapered swept
plate stays stable over the whole ramp.

:func:`simulate` is the scripted run (``examples/thesis_fig15.py`` is a thin
CLI over :func:`run` and :func:`write`, and so is the Fig. 15 step of
``hsvcs study thesis``). fmpy and matplotlib are imported only when used.
"""

from __future__ import annotations

import csv
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..model.config import load_config
from ..model.units import FT_TO_M, K_TO_DEGF
from .manoeuvre import SIGNALS, Manoeuvre, thesis_fig15

__all__ = [
    "PLATES",
    "DEFAULT_FMU",
    "HIGHPASS_HZ",
    "ensure_fmu",
    "fmu_step",
    "simulate",
    "Fig15Result",
    "run",
    "write",
    "describe",
]

DEFAULT_FMU = Path("models") / "HSVControlSurface.fmu"
"""Where ``hsvcs build-fmu`` (``python build_fmu.py``) writes the FMU, relative to the
working directory (the checkout root for the README's commands)."""

PLATES: dict[str, str] = {
    "square": "r = 1, theta = 0",
    "taper_075_sweep_5": "r = 0.75, theta = 5 deg",
}
"""Plates of Fig. 15: shipped configuration name -> thesis label."""

HIGHPASS_HZ = 4.0
"""Corner [Hz] separating the elastic oscillation from the quasi-static response."""


def ensure_fmu(fmu: str | Path | None = None) -> Path:
    """Path of the FMU (default :data:`DEFAULT_FMU`). When it is missing and the working
    directory holds ``build_fmu.py`` (a source checkout), that script builds it there;
    otherwise FileNotFoundError says how to build it."""
    path = Path(fmu) if fmu is not None else DEFAULT_FMU
    if path.is_file():
        return path
    builder = Path("build_fmu.py")
    if not builder.is_file():
        raise FileNotFoundError(
            f"no FMU at '{path}': build it with `hsvcs build-fmu --dest {path}` "
            f"(`python build_fmu.py` in a source checkout), or pass its path"
        )
    r = subprocess.run(
        [sys.executable, str(builder), "--dest", str(path)], capture_output=True, text=True
    )
    if r.returncode != 0 or not path.is_file():
        raise RuntimeError(
            f"building the FMU with {builder} failed: "
            f"{(r.stderr or r.stdout).strip().splitlines()[-1:]}"
        )
    return path


def fmu_step(fmu: str | Path) -> float:
    """Communication step [s] of the FMU's DefaultExperiment (its modelDescription.xml)."""
    from fmpy import read_model_description

    exp = read_model_description(str(fmu), validate=False).defaultExperiment
    if exp is None or exp.stepSize is None:
        raise ValueError(f"{fmu}: modelDescription.xml has no DefaultExperiment stepSize")
    return float(exp.stepSize)


def input_signals(manoeuvre: Manoeuvre, step: float) -> np.ndarray:
    """The nine FMU inputs at ``t = k step`` over the manoeuvre, as fmpy's structured input."""
    n = int(round(manoeuvre.duration / step))
    t = step * np.arange(n + 1)
    values = manoeuvre.inputs(t)
    sig = np.zeros(t.size, dtype=[("time", float)] + [(k, float) for k in SIGNALS])
    sig["time"] = t
    for k in SIGNALS:
        sig[k] = values[k]
    return sig


def simulate(
    config: str | Path | None = None,
    fmu: str | Path | None = None,
    manoeuvre: Manoeuvre | None = None,
    step: float | None = None,
    n_modes: int | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Tip displacement [m] against time [s] of one plate through the FMU (fmpy).

    ``config``: the FMU's ``config`` parameter (a TOML path or a shipped name;
    None = its default square plate); ``manoeuvre`` default :func:`thesis_fig15`;
    the inputs are sampled at ``t = k step`` [s] (default: the FMU's
    DefaultExperiment step) and held over each step (fmpy sets them at every
    communication point); ``n_modes`` overrides the retained modes.
    """
    import fmpy

    path = ensure_fmu(fmu)
    step = fmu_step(path) if step is None else float(step)
    man = manoeuvre or thesis_fig15()
    sig = input_signals(man, step)
    start: dict[str, object] = {}
    if config is not None:
        start["config"] = str(config)
    if n_modes is not None:
        start["n_modes"] = int(n_modes)
    res = fmpy.simulate_fmu(
        str(path),
        start_time=0.0,
        stop_time=float(sig["time"][-1]),
        step_size=step,
        output_interval=step,
        input=sig,
        output=["tip_displacement"],
        start_values=start,
    )
    return np.asarray(res["time"], dtype=float), np.asarray(res["tip_displacement"], dtype=float)


def oscillation(time: np.ndarray, tip: np.ndarray, corner_hz: float = HIGHPASS_HZ) -> np.ndarray:
    """Elastic oscillation [m]: ``tip`` high-passed at ``corner_hz`` (4th-order
    Butterworth, zero phase) on the uniform time grid ``time`` [s]."""
    from scipy.signal import butter, sosfiltfilt

    fs = 1.0 / float(time[1] - time[0])
    return sosfiltfilt(butter(4, corner_hz, "highpass", fs=fs, output="sos"), tip)


@dataclass(frozen=True)
class Fig15Result:
    """Tip displacement [m] of each plate of :data:`PLATES` against ``time`` [s]."""

    time: np.ndarray
    tip: dict[str, np.ndarray]
    manoeuvre: Manoeuvre
    step: float
    critical_time: dict[str, float | None]
    """Time [s] at which the ramp reaches the p-method's critical T_ref at the
    manoeuvre's Mach and altitude (None: stable over the ramp)."""

    def oscillation(self, name: str) -> np.ndarray:
        return oscillation(self.time, self.tip[name])

    def envelope(self, signal: np.ndarray, t0: float, t1: float) -> float:
        """max |signal| over t0 < t <= t1 [s]."""
        w = (self.time > t0) & (self.time <= t1)
        return float(np.abs(signal[w]).max())

    def growth_onset(self, name: str, window: float = 0.1) -> float | None:
        """Start [s] of the window of least oscillation over the second half of the run, where
        the elastic oscillation stops decaying; None if it does not grow after it (by 2x)."""
        osc = self.oscillation(name)
        t_end = float(self.time[-1])
        starts = np.arange(0.5 * t_end, t_end - window + 1e-9, window)
        env = np.array([self.envelope(osc, s, s + window) for s in starts])
        k = int(np.argmin(env))
        return float(starts[k]) if env[k:].max() > 2.0 * env[k] else None

    def rms(self, name: str) -> float:
        return float(np.sqrt(np.mean(self.tip[name] ** 2)))


def _critical_time(name: str, manoeuvre: Manoeuvre, n_modes: int | None = None) -> float | None:
    """Time [s] at which the heating ramp reaches the p-method's critical T_ref of plate
    ``name`` at the manoeuvre's (constant) Mach and altitude; None: never, or not constant."""
    from ..model.system import load_model
    from .boundary import critical_t_ref

    m = manoeuvre
    if m.mach_start != m.mach_end or m.altitude_start != m.altitude_end:
        return None
    model = load_model(name, n_modes=n_modes)
    crit = critical_t_ref(model, m.mach_start, m.altitude_start)
    lo, hi = m.t_ref_start, m.t_ref_end
    if crit.t_ref_k is None or hi == lo or not min(lo, hi) <= crit.t_ref_k <= max(lo, hi):
        return None
    return m.duration * (crit.t_ref_k - lo) / (hi - lo)


def run(
    fmu: str | Path | None = None,
    manoeuvre: Manoeuvre | None = None,
    step: float | None = None,
    n_modes: int | None = None,
) -> Fig15Result:
    """Simulate both plates of :data:`PLATES` (:func:`ensure_fmu`; ``step`` [s]
    default the FMU's DefaultExperiment step)."""
    man = manoeuvre or thesis_fig15()
    path = ensure_fmu(fmu)
    step = fmu_step(path) if step is None else float(step)
    tips: dict[str, np.ndarray] = {}
    crit: dict[str, float | None] = {}
    time = np.zeros(0)
    for name in PLATES:  # the FMU ships the configurations: its config parameter takes names
        time, tips[name] = simulate(name, path, man, step, n_modes)
        crit[name] = _critical_time(name, man, n_modes)
    return Fig15Result(time, tips, man, step, crit)


def caption(result: Fig15Result) -> str:
    """Scenario in one line: flight condition, temperature profile, manoeuvre amplitudes."""
    m = result.manoeuvre
    return (
        f"Mach {m.mach_start:g} at {m.altitude_start / FT_TO_M:,.0f} ft; T_ref "
        f"{m.t_ref_start * K_TO_DEGF:g}-{m.t_ref_end * K_TO_DEGF:g} degF "
        f"({m.t_ref_start:g}-{m.t_ref_end:.2f} K) linear over {m.duration:g} s, "
        f"{load_config(next(iter(PLATES))).heating.describe()};\nalpha = "
        + (f"{np.degrees(m.alpha_mean):g} deg + " if m.alpha_mean else "")
        + f"{np.degrees(m.alpha_amplitude):g} deg sin(2 pi {m.alpha_frequency:g} t), "
        f"h = {m.plunge_amplitude:g} m sin(2 pi {m.plunge_frequency:g} t); FMU, "
        f"step {result.step:g} s, inputs held per step"
    )


def _plot(result: Fig15Result, path: Path) -> Path:
    """Two panels in mm: the tip displacement, and its elastic oscillation over the last 4 s."""
    from .plots import new_figure, save, suptitle

    t = result.time
    t_zoom = max(0.0, float(t[-1]) - 4.0)
    fig = new_figure((9.0, 7.4), layout="constrained")
    ax1, ax2 = fig.subplots(2, 1)
    for name, label in PLATES.items():
        (line,) = ax1.plot(t, 1e3 * result.tip[name], lw=0.8, label=label)
        w = t >= t_zoom
        ax2.plot(
            t[w], 1e3 * result.oscillation(name)[w], lw=0.8, color=line.get_color(), label=label
        )
        tc = result.critical_time[name]
        if tc is not None:
            for ax in (ax1, ax2):
                ax.axvline(
                    tc,
                    color=line.get_color(),
                    ls=":",
                    lw=1.0,
                    label=f"p-method crossing, {label}: {tc:.2f} s",
                )
    ax1.set_xlabel("time [s]")
    ax1.set_ylabel("tip displacement [mm]")
    ax2.set_xlabel("time [s]")
    ax2.set_ylabel(f"oscillation > {HIGHPASS_HZ:g} Hz [mm]")
    ax2.set_title(
        f"elastic oscillation (tip high-passed at {HIGHPASS_HZ:g} Hz), last "
        f"{float(t[-1]) - t_zoom:g} s",
        fontsize=9,
    )
    for ax in (ax1, ax2):
        ax.legend(loc="upper left", fontsize=8)
        ax.grid(alpha=0.3)
    suptitle(
        fig,
        "Fig. 15 - tip displacement (elastic, tip mid-chord, up positive)\n" + caption(result),
    )
    return save(fig, path, dpi=120)


def write(result: Fig15Result, out: str | Path) -> tuple[Path, Path]:
    """``fig15_tip_displacement.csv`` and ``.png`` in ``out``; returns their paths."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    sig = result.manoeuvre.inputs(result.time)
    names = list(PLATES)
    csv_path = out / "fig15_tip_displacement.csv"
    cols = [
        result.time,
        sig["delta_T"],
        sig["delta_T"] * K_TO_DEGF,
        sig["alpha"],
        *(result.tip[n] for n in names),
        *(result.oscillation(n) for n in names),
    ]
    with csv_path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(
            [
                "time_s",
                "t_ref_k",
                "t_ref_degf",
                "alpha_rad",
                *(f"tip_{n}_m" for n in names),
                *(f"oscillation_{n}_m" for n in names),
            ]
        )
        for row in zip(*cols, strict=True):
            w.writerow([f"{v:.10g}" for v in row])
    return csv_path, _plot(result, out / "fig15_tip_displacement.png")


def describe(result: Fig15Result) -> tuple[str, ...]:
    """Markdown lines of the observations: peaks, RMS, growth against the p-method."""
    t_end = float(result.time[-1])
    lines = [caption(result).replace("\n", " ") + ".", ""]
    rows = []
    for name, label in PLATES.items():
        osc = result.oscillation(name)
        tc, onset = result.critical_time[name], result.growth_onset(name)
        rows.append(
            f"| {label} | {np.abs(result.tip[name]).max() * 1e3:.2f} | "
            f"{result.rms(name) * 1e3:.2f} | "
            f"{result.envelope(osc, t_end - 2, t_end - 1) * 1e3:.3g} | "
            f"{result.envelope(osc, t_end - 1, t_end) * 1e3:.3g} | "
            f"{'stable over the ramp' if tc is None else f'{tc:.2f} s'} | "
            f"{'none' if onset is None else f'from {onset:.1f} s'} |"
        )
    lines += [
        "| plate | peak tip [mm] | RMS tip [mm] | oscillation, second-to-last s [mm] | "
        "oscillation, last s [mm] | p-method crossing | oscillation grows |",
        "|---|---|---|---|---|---|---|",
        *rows,
        "",
        f"Oscillation: the tip high-passed at {HIGHPASS_HZ:g} Hz (the manoeuvre is at "
        "0.25-0.5 Hz, the plate's modes above 9 Hz). The square plate's oscillation decays "
        "until the heating reaches the p-method's critical T_ref and grows after it; the "
        "tapered swept plate stays stable and deflects less.",
    ]
    return tuple(lines)
