"""Computed heating coupled to the plate (docs/model.md §13): the chordwise field of
:mod:`hsvcs.heating` drives the thermal stiffness, buckling and flutter.

KT is linear in the temperature rise dT(eta) = T(eta) - T_0 above the stress-free
temperature T_0 (= ``initial_wall_temperature``), so with the Legendre coefficients
c_j of dT (exact projection of the cell averages, :func:`hsvcs.thermal.cell_projection`)
``KT = sum_j c_j KT_j`` (:func:`hsvcs.surface.chordwise_stiffness`, projected on the
model's modes). The default degree N_F + 3 represents every field's KT exactly.

:class:`ThermalCoupling` is the interface a time-stepping caller uses (the CLI
``heating`` command here; the FMU's aerodynamic mode):
``field, c = coupling.step(field, dt, mach, q_inf, a_inf, alpha)`` gives the new field
and its KT coefficients c_j [K]; ``coupling.stiffness(field)`` (modal KT [1/s^2]) and
:meth:`ThermalCoupling.outputs` the rest.
:func:`heating_history` runs a whole trajectory with the flutter margin at every row.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, replace

import numpy as np

from .aero import PistonTheoryWarning
from .edgeflow import DetachedShockError
from .heating import DEFAULT_CELLS, MAX_SUBSTEP, PlateThermal
from .limits import ALPHA, ALTITUDE, MACH_INPUT, InputError, Range, RangeError, check_array
from .quadrature import cell_integrals
from .surface import chordwise_stiffness
from .system import ReducedModel
from .thermal import assemble_stiffness, cell_projection

__all__ = ["ThermalCoupling", "HeatingHistory", "heating_history"]


@dataclass(frozen=True)
class ThermalCoupling:
    """A reduced model with its chordwise thermal model and KT basis.

    ``projection`` (degree + 1, n_cells): Legendre coefficients of a cell field;
    ``modal_kt`` (degree + 1, n, n) [1/s^2 per K]: the KT_j in the model's modes;
    ``profile_weights`` (n_cells,): integral over each cell of the configured
    prescribed profile tau(eta) (for :meth:`t_ref_equivalent`), ``profile_norm``
    = integral tau^2 d eta.
    """

    model: ReducedModel
    thermal: PlateThermal
    degree: int
    projection: np.ndarray
    modal_kt: np.ndarray
    profile_weights: np.ndarray
    profile_norm: float

    @classmethod
    def of(
        cls, model: ReducedModel, n_cells: int = DEFAULT_CELLS, degree: int | None = None
    ) -> ThermalCoupling:
        """Build the coupling of ``model`` on ``n_cells`` chordwise cells (Legendre
        ``degree`` default N_F + 3, exact)."""
        thermal = PlateThermal.from_config(model.config, n_cells)
        cs = chordwise_stiffness(model.surface, degree)
        edges, tau = thermal.edges_eta, model.config.heating.tau_of_eta
        weights = cell_integrals(edges, tau)
        norm = float(cell_integrals(edges, lambda e: tau(e) ** 2).sum())
        return cls(
            model,
            thermal,
            cs.degree,
            cell_projection(edges, cs.degree),
            cs.project(model.modes),
            weights,
            norm,
        )

    def initial_state(self) -> np.ndarray:
        """The uniform, stress-free initial field [K]."""
        return self.thermal.initial_state()

    def step(
        self, field: np.ndarray, dt: float, mach: float, q_inf: float, a_inf: float, alpha: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """Advance the field [K] by ``dt`` [s] at the held flight condition (Mach, q_inf [Pa],
        a_inf [m/s], alpha [rad] nose up): returns the new field and its KT coefficients
        c_j [K] (``KT = sum_j c_j modal_kt[j]``). The FMU's aerodynamic mode calls this
        once per communication step."""
        new = self.thermal.advance(field, dt, mach, q_inf, a_inf, alpha)
        return new, self.coefficients(new)

    def coefficients(self, field: np.ndarray) -> np.ndarray:
        """Legendre coefficients c_j [K] of dT = field - T_0: dT ~ sum_j c_j P_j(2 eta - 1)."""
        return self.projection @ (np.asarray(field, dtype=float) - self.thermal.initial_temperature)

    def stiffness(self, field: np.ndarray) -> np.ndarray:
        """Modal thermal stiffness KT [1/s^2] of the field: sum_j c_j KT_j."""
        return assemble_stiffness(self.coefficients(field), self.modal_kt)

    def t_ref_equivalent(self, field: np.ndarray) -> float:
        """T_ref [K] of the L2 projection of dT on the configured prescribed profile
        tau(eta): integral dT tau d eta / integral tau^2 d eta."""
        dT = np.asarray(field, dtype=float) - self.thermal.initial_temperature
        return float(self.profile_weights @ dT / self.profile_norm)

    def buckled(self, field: np.ndarray) -> bool:
        """True when K + KT(field) of the reduced model is not positive definite."""
        K = self.model.ops.K + self.stiffness(field)
        try:  # a Cholesky factor exists iff positive definite (5x cheaper than eigvalsh)
            np.linalg.cholesky(0.5 * (K + K.T))
        except np.linalg.LinAlgError:
            return True
        return False

    def model_at(self, field: np.ndarray) -> ReducedModel:
        """The reduced model whose KT1 is KT(field): at T_ref = 1 K it is the heated plate
        (so every T_ref-based analysis, e.g. :func:`hsvcs.boundary.flutter_point`, applies)."""
        return replace(self.model, ops=replace(self.model.ops, KT1=self.stiffness(field)))

    def outputs(self, field: np.ndarray) -> dict[str, float]:
        """t_wall_max_k, t_wall_mean_k, t_leading_edge_k, t_ref_equivalent_k [K]."""
        f = np.asarray(field, dtype=float)
        return {
            "t_wall_max_k": float(f.max()),
            "t_wall_mean_k": float(f.mean()),
            "t_leading_edge_k": float(self.thermal.at_eta(f, np.array([0.0]))[0]),
            "t_ref_equivalent_k": self.t_ref_equivalent(f),
        }


@dataclass(frozen=True)
class HeatingHistory:
    """The field and the stability along a trajectory; arrays over its rows.

    fields (n_rows, n_cells) [K]; kind, flutter_mach, frequency_hz, margin as in
    :class:`hsvcs.boundary.TrajectoryMargin` (flutter_mach 0 where buckled, NaN where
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


def _flight(mach: float, altitude: float, gamma: float) -> tuple[float, float]:
    """(q_inf [Pa], a_inf [m/s]) from the standard atmosphere, q = gamma p M^2 / 2."""
    from .atmosphere import standard_atmosphere  # not at import: the FMU imports this module

    p, _, a, _ = standard_atmosphere(float(altitude))
    return 0.5 * gamma * float(p) * mach * mach, float(a)


def heating_history(
    coupling: ThermalCoupling,
    time_s: np.ndarray,
    mach: np.ndarray,
    altitude_m: np.ndarray,
    alpha_rad: np.ndarray | None = None,
    max_substep: float = MAX_SUBSTEP,
    mach_max: float | None = None,
    flutter: bool = True,
) -> HeatingHistory:
    """Integrate the field along a trajectory and evaluate it at every row.

    Between rows the condition varies linearly in time (Mach, altitude, alpha);
    each ROS2 step (at most ``max_substep`` [s]) holds the condition of its
    mid-time, q_inf and a_inf from the standard atmosphere at that altitude
    (as ``hsvcs margin``). The field starts uniform at T_0 at the first row.
    With ``flutter``, the flutter Mach of the heated plate at every row is the
    p-method of :func:`hsvcs.boundary.flutter_point` on :meth:`ThermalCoupling.model_at`,
    searched to at least 1.5 x the largest flight Mach (and ``mach_max``, default
    :data:`hsvcs.boundary.MACH_MAX`).
    """
    # the flutter machinery is imported here, not with the module: the FMU's aerodynamic
    # heating imports ThermalCoupling and needs numpy and scipy only
    from .boundary import MACH_MAX, flutter_margin, flutter_point

    t = check_array("time_s", time_s, TIME).ravel()
    M = check_array("mach", mach, MACH_INPUT).ravel()
    h = check_array("altitude_m", altitude_m, ALTITUDE).ravel()
    al = np.zeros_like(t) if alpha_rad is None else check_array("alpha_rad", alpha_rad, ALPHA)
    al = np.ravel(al)
    if not (t.size == M.size == h.size == al.size) or t.size == 0:
        raise RangeError("time_s, mach, altitude_m and alpha_rad must be non-empty, same length")
    back = np.flatnonzero(np.diff(t) < 0)
    if back.size:
        i = int(back[0]) + 1
        raise RangeError(
            f"time_s[{i}] = {t[i]:g} s is before time_s[{i - 1}] = {t[i - 1]:g} s "
            "(allowed: non-decreasing times)"
        )
    th = coupling.thermal
    gamma = coupling.model.config.discretization.gamma
    field = coupling.initial_state()
    fields = [field]
    for i in range(t.size - 1):
        span = t[i + 1] - t[i]
        n = max(1, math.ceil(span / max_substep - 1e-12)) if span > 0 else 0
        for k in range(n):
            s = (k + 0.5) / n
            Mk, hk, ak = (v[i] + s * (v[i + 1] - v[i]) for v in (M, h, al))
            q, a = _flight(Mk, hk, gamma)
            try:
                cond = th.condition(Mk, q, a, ak)
            except DetachedShockError as exc:
                raise InputError(f"trajectory between rows {i + 1} and {i + 2}: {exc}") from None
            field = th.step(field, span / n, cond)
        fields.append(field)
    F = np.array(fields)
    outs = [coupling.outputs(f) for f in F]
    outputs = {k: np.array([o[k] for o in outs]) for k in outs[0]}
    buckled = np.array([coupling.buckled(f) for f in F])
    mach_max = max(MACH_MAX if mach_max is None else mach_max, 1.5 * float(M.max()))
    kinds, mf, fr, mg = [], [], [], []
    outside: list[str] = []
    for i in range(t.size if flutter else 0):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            pt = flutter_point(coupling.model_at(F[i]), 1.0, float(h[i]), mach_max=mach_max)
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
