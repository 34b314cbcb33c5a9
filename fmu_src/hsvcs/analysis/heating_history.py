"""Computed heating along a trajectory (docs/model.md §13): the chordwise field of
:class:`hsvcs.model.coupling.ThermalCoupling` integrated row to row, with the buckling
state and the flutter margin of the heated plate at every row (``hsvcs heating``,
``hsvcs margin --heating aerodynamic``, ``hsvcs study heating``).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Iterator
from dataclasses import dataclass

import numpy as np

from ..model.aero import PistonTheoryWarning
from ..model.atmosphere import standard_atmosphere
from ..model.coupling import ThermalCoupling
from ..model.edgeflow import EdgeFlowError
from ..model.heating import MAX_SUBSTEP
from ..model.limits import ALPHA, ALTITUDE, MACH_INPUT, InputError, Range, RangeError, check_array
from .boundary import MACH_MAX, MACH_MIN, check_times, flutter_margin, flutter_point

__all__ = [
    "FieldAdvance",
    "HeatingHistory",
    "heating_history",
    "python_advance",
    "trajectory_steps",
]

FieldAdvance = Callable[[np.ndarray, np.ndarray], np.ndarray]
"""``advance(field, steps)``: the field [K] (n_cells,) after one ROS2 step per row of
``steps`` (k, 5) = h [s], Mach, q_inf [Pa], a_inf [m/s], alpha [rad] nose up, the condition
held over its step (:func:`trajectory_steps`); raises
:class:`hsvcs.model.edgeflow.EdgeFlowError` (a detached shock, subsonic flow behind a
front-face shock, an expansion to vacuum) where the edge flow has none."""


@dataclass(frozen=True)
class HeatingHistory:
    """The field and the stability along a trajectory; arrays over its rows.

    fields (n_rows, n_cells) [K]; kind, flutter_mach, frequency_hz, margin as in
    :class:`hsvcs.analysis.boundary.TrajectoryMargin` (flutter_mach 0 where buckled, NaN where
    stable up to ``mach_max``; margin -1 where buckled, +inf where stable).
    """

    time_s: np.ndarray
    mach: np.ndarray
    altitude_m: np.ndarray
    alpha_rad: np.ndarray
    fields: np.ndarray
    outputs: dict[str, np.ndarray]
    buckled: np.ndarray
    kind: list[str]
    flutter_mach: np.ndarray
    frequency_hz: np.ndarray
    margin: np.ndarray
    mach_max: float


TIME = Range(unit="s")


def python_advance(coupling: ThermalCoupling) -> FieldAdvance:
    """The reference :data:`FieldAdvance` of ``coupling``: per row
    :meth:`hsvcs.model.heating.PlateThermal.condition`, then one
    :meth:`~hsvcs.model.heating.PlateThermal.step`."""
    th = coupling.thermal

    def advance(field: np.ndarray, steps: np.ndarray) -> np.ndarray:
        for h, mach, q, a, alpha in np.asarray(steps, dtype=float).tolist():
            field = th.step(field, h, th.condition(mach, q, a, alpha))
        return field

    return advance


def trajectory_steps(
    coupling: ThermalCoupling,
    t: np.ndarray,
    mach: np.ndarray,
    altitude: np.ndarray,
    alpha: np.ndarray,
    max_substep: float = MAX_SUBSTEP,
) -> Iterator[np.ndarray]:
    """Per span between rows, its ROS2 steps as rows (h [s], Mach, q_inf [Pa], a_inf [m/s],
    alpha [rad]) of a :data:`FieldAdvance`: ceil(span / ``max_substep``) equal steps (none
    for a zero span), each at the condition of its mid-time, linear in time between the
    rows, q_inf and a_inf from the standard atmosphere at that altitude."""
    gamma = coupling.model.config.discretization.gamma
    counts = [max(1, math.ceil(d / max_substep - 1e-12)) if d > 0 else 0 for d in np.diff(t)]
    # the mid-time fractions of every step, the atmosphere in one vectorized call (1 ms a call)
    i = np.repeat(np.arange(len(counts)), counts).astype(int)
    n = np.repeat(np.array(counts, dtype=float), counts)
    s = (np.concatenate([np.arange(c) for c in counts] or [np.zeros(0)]) + 0.5) / n
    hs = altitude[i] + s * (altitude[i + 1] - altitude[i])
    p_all, a_all = np.zeros(0), np.zeros(0)
    if hs.size:
        p_all, _, a_all, _ = standard_atmosphere(hs)
    Mk = mach[i] + s * (mach[i + 1] - mach[i])
    rows = np.column_stack(
        [
            (t[i + 1] - t[i]) / n,
            Mk,
            0.5 * gamma * np.asarray(p_all, dtype=float) * Mk * Mk,
            np.asarray(a_all, dtype=float),
            alpha[i] + s * (alpha[i + 1] - alpha[i]),
        ]
    )
    start = 0
    for c in counts:
        yield rows[start : start + c]
        start += c


def heating_history(
    coupling: ThermalCoupling,
    time_s: np.ndarray,
    mach: np.ndarray,
    altitude_m: np.ndarray,
    alpha_rad: np.ndarray | None = None,
    max_substep: float = MAX_SUBSTEP,
    mach_max: float | None = None,
    flutter: bool = True,
    advance: FieldAdvance | None = None,
) -> HeatingHistory:
    """Integrate the field along a trajectory and evaluate it at every row.

    Between rows the condition varies linearly in time (Mach, altitude, alpha);
    each ROS2 step (at most ``max_substep`` [s]) holds the condition of its
    mid-time, q_inf and a_inf from the standard atmosphere at that altitude
    (as ``hsvcs margin``). The field starts uniform at T_0 at the first row.
    With ``flutter``, the flutter Mach of the heated plate at every row is the
    p-method of :func:`hsvcs.analysis.boundary.flutter_point` on :meth:`ThermalCoupling.model_at`,
    searched to at least 1.5 x the largest flight Mach (and ``mach_max``, default
    :data:`hsvcs.analysis.boundary.MACH_MAX`). With local piston theory and ``alpha_rad``
    given, each row's flutter point takes its edge flow at that row's alpha (in place of
    the model's own incidence), as the heating does. ``advance`` steps the field
    (:data:`FieldAdvance`; default :func:`python_advance`, the reference): the CLI passes
    the compiled one (:class:`hsvcs.fmu.compiled.CompiledThermal`) where it exists.
    """
    t = check_times("time_s", time_s)
    M = check_array("mach", mach, MACH_INPUT).ravel()
    h = check_array("altitude_m", altitude_m, ALTITUDE).ravel()
    al = np.zeros_like(t) if alpha_rad is None else check_array("alpha_rad", alpha_rad, ALPHA)
    al = np.ravel(al)
    if not (t.size == M.size == h.size == al.size) or t.size == 0:
        raise RangeError("time_s, mach, altitude_m and alpha_rad must be non-empty, same length")
    step = python_advance(coupling) if advance is None else advance
    field = coupling.initial_state()
    fields = [field]
    for i, rows in enumerate(trajectory_steps(coupling, t, M, h, al, max_substep)):
        try:
            field = step(field, rows)
        except EdgeFlowError as exc:
            raise InputError(f"trajectory between rows {i + 1} and {i + 2}: {exc}") from None
        fields.append(field)
    F = np.array(fields)
    outs = [coupling.outputs(f) for f in F]
    outputs = {k: np.array([o[k] for o in outs]) for k in outs[0]}
    buckled = np.array([coupling.buckled(f) for f in F])
    mach_max = max(MACH_MAX if mach_max is None else mach_max, 1.5 * float(M.max()))
    kinds, mf, fr, mg = [], [], [], []
    outside: list[str] = []
    guess: float | None = None  # the previous row's flutter Mach (continuation, speed only)
    per_row_alpha = alpha_rad is not None and coupling.model.theory == "local"
    for i in range(t.size if flutter else 0):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            mi = coupling.model_at(F[i])
            if per_row_alpha:
                mi = mi.at_incidence(float(al[i]))
            pt = flutter_point(mi, 1.0, float(h[i]), mach_max=mach_max, mach_guess=guess)
        guess = pt.mach if pt.mach is not None and pt.mach >= MACH_MIN else None
        for w in caught:  # "T_ref = 1 K" is the computed field at this row
            if not isinstance(w.message, PistonTheoryWarning):
                text = str(w.message).replace("T_ref = 1 K", f"the field at t = {t[i]:g} s")
                warnings.warn(text, w.category, stacklevel=2)
        if pt.piston_theory_issues:
            outside.append(f"t = {t[i]:g} s: {pt.piston_theory_issues[0]}")
        kinds.append(pt.kind)
        m = 0.0 if pt.kind == "buckled" else (math.nan if pt.mach is None else pt.mach)
        mf.append(m)
        fr.append(math.nan if pt.frequency_hz is None else pt.frequency_hz)
        mg.append(flutter_margin(pt.kind, pt.mach, float(M[i])))
    if outside:
        warnings.warn(
            PistonTheoryWarning(
                f"{coupling.model.config.name}: at {len(outside)} of {t.size} rows the critical "
                f"Mach lies outside piston theory's range, e.g. {outside[0]} (docs/model.md §10)",
                len(outside),
                t.size,
                outside[0],
            ),
            stacklevel=2,
        )
    return HeatingHistory(
        t,
        M,
        h,
        al,
        F,
        outputs,
        buckled,
        kinds,
        np.array(mf),
        np.array(fr),
        np.array(mg),
        mach_max,
    )
