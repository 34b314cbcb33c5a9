"""Reference scenarios of the FMU in the FMI cross-check format (issue 10).

A :class:`Scenario` is a co-simulation experiment of ``HSVControlSurface.fmu``:
the nine inputs as functions of time, the parameters, start, stop and the
communication step ``h``, and up to ten recorded outputs. Its reference
outputs are computed here *independently of the FMU*: directly from
:meth:`hsvcs.model.system.ReducedModel.state_space` and the exact solution of the
linear system with the inputs held over each step (never through
``hsvcs.fmu.slave`` or the steppers of ``hsvcs.analysis.response``).

What a conforming co-simulation host records, and so what the reference is
(checked for fmpy 0.3.32, libcosim through libcosimpy 0.0.6 and ecos through
ecospy 0.7.2): the host sets the inputs ``u_k = u(t_k)`` (linear interpolation
of ``_in.csv`` at ``t_k``; the files hold a sample at every communication
point, so this is the scenario's value), calls ``doStep(t_k, h)`` and then
reads the outputs, which it records at ``t_{k+1}``. The FMU holds ``u_k`` over
``[t_k, t_k + h]`` (zero-order hold) and its outputs feed the inputs through
(``D``), so the sample recorded at ``t_{k+1}`` is

    y(t_{k+1}) = C(c_k) x_{k+1} + D(c_k) u_k,   x_{k+1} = Phi_k x_k + Gamma_k u_k,

with the flight condition ``c_k = (mach, q_inf, a_inf, delta_T)(t_k)`` and
``[Phi_k Gamma_k] = [I 0] expm([[A, B], [0, 0]] h)`` at ``c_k``; the first
sample is ``y(t_0) = C(c_0) x_0 + D(c_0) u_0`` with ``x_0 = 0`` (inputs set
before the end of initialization). ``stability_margin`` recorded at
``t_{k+1}`` is ``-max Re eig A(c_k)``. The recorded output at ``t_{k+1}``
therefore sees the inputs of ``t_k``, not those of ``t_{k+1}``.

The matrix exponential and the recursion run in extended precision
(``numpy.longdouble``, 64-bit mantissa on x86-64: a Taylor series with scaling
and squaring); the same recursion in float64 with ``scipy.linalg.expm`` gives
the error estimate stated in each scenario's ReadMe (the float64 solution's
deviation, an upper bound of the extended-precision reference's own error by a
factor of about 2000). ``stability_margin`` is an eigenvalue in float64; its
error estimate is the first-order bound ``eps ||A_b||_F / s`` with ``A_b`` the
balanced ``A`` (as LAPACK balances) and ``s`` the eigenvalue's condition.

Files per scenario, shipped in ``hsvcs/data/scenarios/<name>/`` and inside
each FMU under ``extra/hsvcs/scenarios/<name>/`` (:func:`add_scenarios_to_fmu`):
``<name>_in.csv``, ``<name>_ref.csv``, ``<name>_ref.opt``, ``ReadMe.txt`` and
``scenario.json`` (parameters, outputs, tolerances, error estimates). The
cross-check tree names them ``<Model>_in.csv`` etc. with
``<Model> = HSVControlSurface_<name>``.

Regenerate with ``python -m hsvcs.validation.scenarios`` (writes the package data).
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
import zipfile
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..analysis.manoeuvre import SIGNALS, ascent, thesis_fig15

__all__ = [
    "Scenario",
    "SCENARIOS",
    "OUTPUTS",
    "DATA_DIR",
    "FMU_SCENARIO_DIR",
    "reference",
    "write_scenario",
    "write_all",
    "ScenarioFiles",
    "package_scenarios",
    "fmu_scenarios",
    "add_scenarios_to_fmu",
    "read_csv",
    "write_csv",
    "REL_TOL",
]

DATA_DIR = Path(__file__).resolve().parents[1] / "data" / "scenarios"
"""Scenario files shipped in the package (one folder per scenario)."""

FMU_SCENARIO_DIR = "extra/hsvcs/scenarios"
"""Folder inside an .fmu archive that :func:`add_scenarios_to_fmu` writes."""

REL_TOL = 1e-6
"""check-fmu tolerance: |y - y_ref| <= REL_TOL * max|y_ref| per signal."""

OUTPUTS: tuple[str, ...] = (
    "tip_displacement",
    "lift",
    "pivot_moment",
    "Q[1]",
    "Q[2]",
    "q_modal[1]",
    "q_modal[2]",
    "q_modal[3]",
    "stability_margin",
)
"""Recorded outputs (the cross-check rules allow at most 10)."""

# Mach 12 at 85,000 ft (ISO 2533, ambiance 1.3.1: p = 2219.246 Pa, a = 298.995 m/s)
_P_85KFT = 2219.246438652357
_A_85KFT = 298.9950086736704
_MACH = 12.0
_Q_12 = 0.5 * 1.4 * _P_85KFT * _MACH**2


def _constant_flight(t: np.ndarray, t_ref: float) -> dict[str, np.ndarray]:
    one = np.ones_like(t)
    return {
        "mach": _MACH * one,
        "q_inf": _Q_12 * one,
        "a_inf": _A_85KFT * one,
        "delta_T": t_ref * one,
    }


def _pitch_step(t: np.ndarray) -> dict[str, np.ndarray]:
    """alpha = 0.02 rad from t = 0 (the FMU starts at rest), Mach 12, 85,000 ft, 50 K."""
    z = np.zeros_like(t)
    return {
        "alpha": 0.02 + z,
        "alpha_dot": z,
        "alpha_ddot": z,
        "h_dot": z,
        "h_ddot": z,
        **_constant_flight(t, 50.0),
    }


_FLUTTER_DT = 157.0  # K: 0.15 K below the square plate's flutter T_ref at Mach 12 (157.15 K)
_PULSE_S = 0.05  # s, duration of the pitch pulse
_PULSE_RAD = math.radians(0.1)


def _near_flutter(t: np.ndarray) -> dict[str, np.ndarray]:
    """A smooth pitch pulse alpha = A sin^2(pi t / tau) (0 <= t <= tau) with its exact
    derivatives, then free response, at Mach 12, 85,000 ft and T_ref = 157 K."""
    w = math.pi / _PULSE_S
    on = (t >= 0.0) & (t <= _PULSE_S)
    z = np.zeros_like(t)
    return {
        "alpha": np.where(on, _PULSE_RAD * np.sin(w * t) ** 2, 0.0),
        "alpha_dot": np.where(on, _PULSE_RAD * w * np.sin(2 * w * t), 0.0),
        "alpha_ddot": np.where(on, 2 * _PULSE_RAD * w * w * np.cos(2 * w * t), 0.0),
        "h_dot": z,
        "h_ddot": z,
        **_constant_flight(t, _FLUTTER_DT),
    }


def _manoeuvre(m) -> Callable[[np.ndarray], dict[str, np.ndarray]]:
    return lambda t: m.inputs(t)


@dataclass(frozen=True)
class Scenario:
    """A reference experiment: inputs u(t) (all nine FMU inputs, SI), parameters, times [s]."""

    name: str
    title: str
    description: str
    signals: Callable[[np.ndarray], Mapping[str, np.ndarray]] = field(repr=False)
    stop: float
    step: float
    start: float = 0.0
    parameters: Mapping[str, Any] = field(default_factory=lambda: {"config": "square"})
    outputs: tuple[str, ...] = OUTPUTS

    @property
    def n_steps(self) -> int:
        n = round((self.stop - self.start) / self.step)
        if not math.isclose(self.start + n * self.step, self.stop, rel_tol=1e-12, abs_tol=1e-12):
            raise ValueError(
                f"scenario {self.name!r}: stop - start = {self.stop - self.start!r} s "
                f"is not a multiple of step = {self.step!r} s"
            )
        return n

    def times(self) -> np.ndarray:
        """Communication points t_k = start + k h [s], as fmpy computes them."""
        return self.start + np.arange(self.n_steps + 1) * self.step

    def input_table(self) -> tuple[np.ndarray, np.ndarray]:
        """(t, U): U[k, j] = input SIGNALS[j] at t_k, rounded through repr (as in _in.csv)."""
        t = self.times()
        s = self.signals(t)
        U = np.column_stack(
            [np.broadcast_to(np.asarray(s[k], dtype=float), t.shape) for k in SIGNALS]
        )
        return t, U


SCENARIOS: dict[str, Scenario] = {
    s.name: s
    for s in (
        Scenario(
            "fig15",
            "Thesis Fig. 15 manoeuvre",
            "Square plate at Mach 12, 85,000 ft for 20 s: pitch 2 deg sin(2 pi 0.5 t), plunge "
            "0.5 m sin(2 pi 0.25 t) with exact derivatives, T_ref ramping 0 -> 166.67 K "
            "(300 degF); the plate flutters from T_ref = 157.15 K (t = 18.86 s).",
            _manoeuvre(thesis_fig15()),
            stop=20.0,
            step=1e-2,
        ),
        Scenario(
            "pitch_step",
            "Pitch step response",
            "Square plate at rest, alpha = 0.02 rad from t = 0 (alpha_dot = 0), Mach 12, "
            "85,000 ft, T_ref = 50 K, 2 s.",
            _pitch_step,
            stop=2.0,
            step=1e-3,
        ),
        Scenario(
            "ascent",
            "Moving-condition ascent",
            "Square plate climbing from 22 km at Mach 8 to 85,000 ft at Mach 12 in 20 s (q_inf "
            "and a_inf of the standard atmosphere), heating 0 -> 150 K, with the Fig. 15 pitch "
            "and plunge harmonics: mach, q_inf, a_inf and delta_T change every step.",
            _manoeuvre(ascent()),
            stop=20.0,
            step=1e-2,
        ),
        Scenario(
            "near_flutter",
            "Heated plate near flutter",
            "Square plate at Mach 12, 85,000 ft, T_ref = 157 K (0.15 K below flutter: "
            "stability margin 0.037 1/s, 11.9 Hz), excited by a 0.05 s pitch pulse of 0.1 deg "
            "(sin^2 with exact derivatives); the lightly damped response decays over 10 s, "
            "so errors in the model or its stepping persist and grow in relative terms.",
            _near_flutter,
            stop=10.0,
            step=5e-3,
        ),
    )
}


# ---------------------------------------------------------------------------
# Reference solution
# ---------------------------------------------------------------------------


def model_for(parameters: Mapping[str, Any]):
    """The ReducedModel that an FMU with these parameters runs (config and overrides)."""
    from ..model.system import load_model

    p = dict(parameters)
    cfg = str(p.pop("config", "") or "")
    return load_model(cfg or None, **p)  # a file path or a shipped name (hsvcs/data)


def _expm_ld(M: np.ndarray) -> np.ndarray:
    """exp(M) in numpy.longdouble: Taylor series of degree 18 after scaling to ||M/2^s||_1 <= 1/4,
    then s squarings (truncation < 1e-22 relative; the rounding is that of longdouble)."""
    M = np.asarray(M, dtype=np.longdouble)
    norm = float(np.abs(M).sum(axis=0).max())
    s = max(0, int(math.ceil(math.log2(norm / 0.25)))) if norm > 0 else 0
    X = M / np.longdouble(2.0) ** s
    n = M.shape[0]
    E = np.eye(n, dtype=np.longdouble)
    term = np.eye(n, dtype=np.longdouble)
    for j in range(1, 19):
        term = term @ X / np.longdouble(j)
        E = E + term
    for _ in range(s):
        E = E @ E
    return E


def _step_matrix(A: np.ndarray, B: np.ndarray, h: float, extended: bool) -> np.ndarray:
    """[Phi | Gamma] of the held-input step h [s]: top rows of expm([[A, B], [0, 0]] h).
    The input columns are scaled to unit 1-norm first (exact: Gamma is linear in B)."""
    ns, ni = B.shape
    sc = np.abs(B).sum(axis=0)
    sc[sc == 0.0] = 1.0
    M = np.zeros((ns + ni, ns + ni))
    M[:ns, :ns] = A * h
    M[:ns, ns:] = (B / sc) * h
    if extended:
        E = _expm_ld(M)[:ns]
        E[:, ns:] *= sc.astype(np.longdouble)
    else:
        import scipy.linalg

        E = scipy.linalg.expm(M)[:ns]
        E[:, ns:] *= sc
    return E


def _margin(A: np.ndarray) -> tuple[float, float]:
    """(-max Re eig A [1/s], first-order error bound eps ||A_b||_F / s of that eigenvalue [1/s],
    A_b the balanced A, s the eigenvalue's condition)."""
    import scipy.linalg

    Ab = scipy.linalg.matrix_balance(A, permute=False)[0]  # as LAPACK's geev balances
    w, vl, vr = scipy.linalg.eig(Ab, left=True, right=True)
    i = int(np.argmax(w.real))
    s = abs(np.vdot(vl[:, i], vr[:, i])) / (np.linalg.norm(vl[:, i]) * np.linalg.norm(vr[:, i]))
    return float(-w[i].real), float(np.finfo(float).eps * np.linalg.norm(Ab) / max(s, 1e-300))


def _output_rows(n: int, names: Sequence[str]) -> list[tuple[str, int]]:
    """Per output name: ('y', row of [C D]) or ('x', state index) or ('margin', -1)."""
    rows = []
    for nm in names:
        if nm == "tip_displacement":
            rows.append(("y", 0))
        elif nm == "lift":
            rows.append(("y", n + 1))
        elif nm == "pivot_moment":
            rows.append(("y", n + 2))
        elif nm.startswith("Q[") and nm.endswith("]"):
            k = int(nm[2:-1])
            rows.append(("y", k) if k <= n else ("zero", 0))
        elif nm.startswith("q_modal[") and nm.endswith("]"):
            k = int(nm[8:-1])
            rows.append(("x", k - 1) if k <= n else ("zero", 0))
        elif nm == "stability_margin":
            rows.append(("margin", -1))
        else:
            raise ValueError(
                f"output {nm!r} is not a reference output: allowed tip_displacement, "
                f"lift, pivot_moment, Q[k], q_modal[k], stability_margin"
            )
    return rows


@dataclass
class Reference:
    """Reference outputs on the communication points and their error estimates."""

    time: np.ndarray  # (N+1,) s
    values: dict[str, np.ndarray]  # name -> (N+1,)
    error: dict[str, float]  # name -> estimated max abs error (same unit)


def reference(
    scn: Scenario, model=None, extended: bool = True, n_steps: int | None = None
) -> Reference:
    """Exact held-input response of ``scn`` as a conforming host records it (module docstring).

    ``extended``: longdouble matrix exponential and recursion (else float64 with scipy's
    expm); the error estimate compares with the float64 solution when extended.
    ``n_steps``: only the first n steps (tests).
    """
    model = model_for(scn.parameters) if model is None else model
    t, U = scn.input_table()
    N = scn.n_steps if n_steps is None else min(int(n_steps), scn.n_steps)
    t, U = t[: N + 1], U[: N + 1]
    n = model.n
    rows = _output_rows(n, scn.outputs)
    ix = {k: i for i, k in enumerate(SIGNALS)}
    u = U[:, [ix[k] for k in SIGNALS[:5]]]
    cond = U[:, [ix["mach"], ix["q_inf"], ix["a_inf"], ix["delta_T"]]]

    dts = [np.longdouble, float] if extended else [float]
    xs = {dt: np.zeros(2 * n, dtype=dt) for dt in dts}
    ys = {dt: np.zeros((N + 1, len(rows)), dtype=dt) for dt in dts}
    margin_err = 0.0
    key = None
    cache: dict[tuple, np.ndarray] = {}

    def record(k: int, CD: np.ndarray, marg: float, uk: np.ndarray) -> None:
        for dt in dts:
            z = np.concatenate([xs[dt], uk.astype(dt)])
            y = CD.astype(dt) @ z
            for j, (kind, r) in enumerate(rows):
                ys[dt][k, j] = (
                    y[r]
                    if kind == "y"
                    else xs[dt][r]
                    if kind == "x"
                    else marg
                    if kind == "margin"
                    else 0.0
                )

    for k in range(N + 1):
        ck = tuple(float(v) for v in cond[k])
        if ck != key:
            A, B, C, D = model.state_space(*ck)
            CD = np.hstack([C, D])
            marg, me = _margin(A)
            margin_err = max(margin_err, me)
            key, cache = ck, {}
        # sample at t_k: the state x_k with the inputs that were held over the last step
        # (u_{k-1} under c_{k-1}); at t_0 the initial inputs u_0 under c_0
        if k == 0:
            record(0, CD, marg, u[0])
        if k == N:
            break
        h = float(t[k + 1] - t[k])
        for dt in dts:
            ext = dt is np.longdouble
            ck2 = (h, ext)
            if ck2 not in cache:
                cache[ck2] = _step_matrix(A, B, h, ext)
            E = cache[ck2]
            xs[dt] = E @ np.concatenate([xs[dt], u[k].astype(dt)])
        record(k + 1, CD, marg, u[k])

    main = ys[dts[0]].astype(float)
    values = {nm: main[:, j] for j, nm in enumerate(scn.outputs)}
    err: dict[str, float] = {}
    for j, (nm, (kind, _)) in enumerate(zip(scn.outputs, rows, strict=False)):
        if kind == "margin":
            err[nm] = margin_err
        elif extended:
            d = np.abs(ys[float][:, j] - ys[np.longdouble][:, j]).max()
            err[nm] = float(d)
        else:
            err[nm] = math.nan
    return Reference(t, values, err)


# ---------------------------------------------------------------------------
# Files
# ---------------------------------------------------------------------------


def _fmt(v: float) -> str:
    return repr(float(v))


def write_csv(path: Path, names: Sequence[str], columns: Sequence[np.ndarray]) -> Path:
    """CSV by the cross-check rules: quoted names in the first line, C float literals
    (shortest round-trip repr), time first, no trailing separators."""
    path = Path(path)
    cols = [np.asarray(c, dtype=float) for c in columns]
    with path.open("w", newline="\n") as fh:
        fh.write(",".join(f'"{n}"' for n in names) + "\n")
        for row in zip(*cols, strict=False):
            fh.write(",".join(_fmt(v) for v in row) + "\n")
    return path


def read_csv(path: str | Path) -> tuple[list[str], np.ndarray]:
    """(names, data[rows, cols]) of a cross-check CSV (quoted or bare names)."""
    with Path(path).open() as fh:
        header = fh.readline().strip()
        names = [h.strip().strip('"') for h in header.split(",")]
        data = np.loadtxt(fh, delimiter=",", ndmin=2)
    if data.shape[1] != len(names):
        raise ValueError(f"{path}: {data.shape[1]} columns, {len(names)} names")
    return names, data


def _opt_text(scn: Scenario) -> str:
    return (
        f"StartTime, {scn.start!r}\nStopTime, {scn.stop!r}\nStepSize, {scn.step!r}\n"
        f"RelTol, {REL_TOL!r}\n"
    )


def _readme(scn: Scenario, ref: Reference, model_name: str = "<Model>") -> str:
    peak = {k: float(np.abs(v).max()) for k, v in ref.values.items()}
    lines = [
        f"{model_name}: {scn.title} (hsvcs reference scenario '{scn.name}')",
        "",
        scn.description,
        "",
        f"Communication step {scn.step:g} s from {scn.start:g} s to {scn.stop:g} s "
        f"({scn.n_steps} steps); parameters: "
        + (", ".join(f"{k} = {v!r}" for k, v in scn.parameters.items()) or "none")
        + " (config 'square' is the plate of the FMU's default config '': the cross-check runs "
        "with the FMU's default parameters give the same result).",
        "",
        "Inputs (_in.csv): all nine inputs at every communication point, so linear "
        "interpolation at t_k returns the scenario's value u(t_k); the FMU holds the inputs "
        "set at t_k over [t_k, t_k + h].",
        "",
        "Reference (_ref.csv): exact solution of the FMU's linear model (hsvcs.model.system."
        "ReducedModel.state_space) with the inputs held over each step, as a conforming host "
        "records it: the sample at t_{k+1} is taken after doStep(t_k, h) with the inputs "
        "u(t_k) still set, y(t_{k+1}) = C x(t_{k+1}) + D u(t_k) (the loads and Q[k] feed "
        "through from the inputs); the first sample is y(t_0) = D u(t_0). stability_margin at "
        "t_{k+1} is -max Re eig A at the condition of t_k. Computed independently of the FMU's "
        "code: a longdouble matrix exponential of [[A, B], [0, 0]] h per step.",
        "",
        "Estimated error of the reference (max abs; fraction of the signal's peak):",
    ]
    for k in scn.outputs:
        e = ref.error[k]
        frac = e / peak[k] if peak[k] > 0 else 0.0
        lines.append(f"  {k:18s} {e:.2e}  ({frac:.1e} of peak {peak[k]:.6g})")
    lines += [
        "(float64 recursion minus the longdouble reference, which bounds the reference's own "
        "error with a margin of about 2000; stability_margin, a float64 eigenvalue: first-order "
        "bound eps ||A_b||_F / s, A_b the balanced A and s the eigenvalue's condition; a tight "
        "solve_ivp agrees within 1e-9 of the peak on the first steps.)",
        "",
        f"hsvcs check-fmu tolerance: |y - y_ref| <= {REL_TOL:g} x max|y_ref| per signal at "
        "every sample. The cross-check band of fmpy (10 % of the range) also applies to the "
        "tree of the FMI cross-check format.",
        "",
    ]
    return "\n".join(lines)


def write_scenario(
    scn: Scenario, out_dir: str | Path, model_name: str | None = None, ref: Reference | None = None
) -> Path:
    """Write <M>_in.csv, <M>_ref.csv, <M>_ref.opt, ReadMe.txt and scenario.json into out_dir
    (<M> = model_name, default the scenario's name)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    m = model_name or scn.name
    ref = reference(scn) if ref is None else ref
    t, U = scn.input_table()
    write_csv(out / f"{m}_in.csv", ["time", *SIGNALS], [t, *U.T])
    write_csv(
        out / f"{m}_ref.csv",
        ["time", *scn.outputs],
        [ref.time, *(ref.values[k] for k in scn.outputs)],
    )
    (out / f"{m}_ref.opt").write_text(_opt_text(scn))
    (out / "ReadMe.txt").write_text(_readme(scn, ref, m))
    peak = {k: float(np.abs(v).max()) for k, v in ref.values.items()}
    meta = {
        "name": scn.name,
        "title": scn.title,
        "description": scn.description,
        "parameters": dict(scn.parameters),
        "start": scn.start,
        "stop": scn.stop,
        "step": scn.step,
        "outputs": list(scn.outputs),
        "rel_tol": REL_TOL,
        "peak": peak,
        "reference_error": ref.error,
    }
    (out / "scenario.json").write_text(json.dumps(meta, indent=1) + "\n")
    return out


def write_all(out_root: str | Path = DATA_DIR, names: Iterable[str] | None = None) -> list[Path]:
    """Regenerate the scenario files (default: the package data)."""
    return [write_scenario(SCENARIOS[n], Path(out_root) / n) for n in (names or SCENARIOS)]


# ---------------------------------------------------------------------------
# Finding the files (package, FMU)
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class ScenarioFiles:
    """One scenario's files on disk: ``folder/<stem>_in.csv`` etc. and scenario.json."""

    folder: Path
    stem: str

    @property
    def meta(self) -> dict[str, Any]:
        return json.loads((self.folder / "scenario.json").read_text())

    @property
    def name(self) -> str:
        return self.meta["name"]

    def path(self, suffix: str) -> Path:
        """suffix: '_in.csv', '_ref.csv', '_ref.opt'."""
        return self.folder / f"{self.stem}{suffix}"

    def copy_as(self, dest: str | Path, model_name: str) -> Path:
        """Copy into dest as <model_name>_in.csv, _ref.csv, _ref.opt and ReadMe.txt."""
        d = Path(dest)
        d.mkdir(parents=True, exist_ok=True)
        for suf in ("_in.csv", "_ref.csv", "_ref.opt"):
            shutil.copyfile(self.path(suf), d / f"{model_name}{suf}")
        text = (
            (self.folder / "ReadMe.txt").read_text().replace(self.stem + ":", model_name + ":", 1)
        )
        (d / "ReadMe.txt").write_text(text)
        return d


def _scan(root: Path) -> dict[str, ScenarioFiles]:
    out = {}
    for meta in sorted(root.glob("*/scenario.json")):
        name = json.loads(meta.read_text())["name"]
        out[name] = ScenarioFiles(meta.parent, name)
    return out


def package_scenarios() -> dict[str, ScenarioFiles]:
    """The scenarios shipped in the package, by name."""
    return _scan(DATA_DIR)


def fmu_scenarios(fmu: str | Path, dest: str | Path) -> dict[str, ScenarioFiles]:
    """Extract the scenarios an FMU carries (under FMU_SCENARIO_DIR) into dest; {} if none."""
    dest = Path(dest)
    with zipfile.ZipFile(fmu) as z:
        members = [
            m for m in z.namelist() if m.startswith(FMU_SCENARIO_DIR + "/") and not m.endswith("/")
        ]
        for m in members:
            target = dest / m[len(FMU_SCENARIO_DIR) + 1 :]
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_bytes(z.read(m))
    return _scan(dest) if members else {}


#: where hsvcs.build's copy of the package puts the scenario files inside an FMU (unused
#: at run time; :func:`add_scenarios_to_fmu` drops them, the copy under extra/ is the one)
EMBEDDED_SCENARIO_DIR = "resources/_hsvcs_fmu/data/scenarios"


def add_scenarios_to_fmu(
    fmu_path: str | Path, names: Iterable[str] | None = None, source: str | Path = DATA_DIR
) -> list[str]:
    """Add the shipped scenario files to an existing .fmu (zip) under
    ``extra/hsvcs/scenarios/<name>/`` (replacing any there, and dropping the unused copy in
    the embedded package, EMBEDDED_SCENARIO_DIR); returns the names added."""
    fmu_path = Path(fmu_path)
    found = _scan(Path(source))
    names = list(found) if names is None else list(names)
    missing = [n for n in names if n not in found]
    if missing:
        raise ValueError(f"scenario(s) {missing} not found in {source}: allowed {sorted(found)}")
    tmp = fmu_path.with_suffix(".fmu.tmp")
    drop = (FMU_SCENARIO_DIR + "/", EMBEDDED_SCENARIO_DIR + "/")
    with zipfile.ZipFile(fmu_path) as zin, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            if not item.filename.startswith(drop):
                zout.writestr(item, zin.read(item.filename))
        for n in names:
            f = found[n]
            for p in sorted(f.folder.iterdir()):
                if p.is_file():
                    zout.write(p, f"{FMU_SCENARIO_DIR}/{n}/{p.name}")
    tmp.replace(fmu_path)
    return names


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="Regenerate the reference scenario files.")
    ap.add_argument("names", nargs="*", help=f"scenarios (default all: {', '.join(SCENARIOS)})")
    ap.add_argument("--out", default=str(DATA_DIR), help="output root (default: package data)")
    args = ap.parse_args(argv)
    for n in args.names or SCENARIOS:
        if n not in SCENARIOS:
            raise SystemExit(f"unknown scenario {n!r}: allowed {', '.join(SCENARIOS)}")
        import time

        t0 = time.perf_counter()
        p = write_scenario(SCENARIOS[n], Path(args.out) / n)
        size = sum(f.stat().st_size for f in p.iterdir())
        print(f"wrote {p} ({size / 1e3:.0f} kB) in {time.perf_counter() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
