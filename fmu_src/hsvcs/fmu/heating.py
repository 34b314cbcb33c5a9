"""The FMU's temperature field and wall-temperature outputs (docs/fmu.md, "Aerodynamic
heating"), for its two ``heating`` modes:

- ``prescribed`` (:class:`ProfileTemperatures`): dT(eta) = delta_T tau(eta) above the
  stress-free temperature T_0, so the wall temperatures are T_0 + delta_T times four
  numbers of the profile (its largest or smallest value, its mean, its leading-edge
  value); ``delta_T_equivalent`` is delta_T itself. The native FMU uses the same numbers.
- ``aerodynamic`` (:class:`AerodynamicHeating`): the chordwise field of
  :class:`hsvcs.model.coupling.ThermalCoupling` is part of the FMU state. It is advanced every
  ``thermal_step`` seconds of simulated time (at least every communication step), over
  the time elapsed since its last update, at the flight condition of the step that
  completes the interval; the structure sees KT of the field of the last update,
  ``KT = sum_j c_j KT_j``. The update is a pure function of the state and the inputs,
  so a restored state continues bit for bit.

Independent of FMI.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..model.config import SurfaceConfig
from ..model.quadrature import cell_integrals
from ..model.system import ReducedModel, thermal_pieces

__all__ = ["ProfileTemperatures", "AerodynamicHeating", "HEATING_WARNINGS"]

#: cells of the profile's mean (8 Gauss points each: exact for a polynomial profile of
#: degree <= 15, and for a piecewise linear one to 1e-6 of its range)
_CELLS = 400

#: warnings of the aerodynamic mode, once per episode like the validity monitor's
HEATING_WARNINGS: dict[str, str] = {
    "delta_T_ignored": (
        "input 'delta_T' = {delta_T!r} K is ignored: parameter 'heating' = 'aerodynamic' "
        "computes the temperature field from the flight (docs/fmu.md)"
    ),
    "field_buckled": (
        "the computed temperature field (T_wall_max = {t_max:.6g} K, delta_T_equivalent = "
        "{t_eq:.6g} K) buckles the plate at t = {time!r} s: buckled = true. The linear model "
        "is not meaningful past buckling"
    ),
}


#: why a step (or the start values) of the aerodynamic mode is refused: ``why`` is
#: :data:`hsvcs.model.edgeflow.DETACHED_MESSAGE`
DETACHED_INPUTS = (
    "inputs 'mach' = {mach!r}, 'alpha' = {alpha!r} rad: {why}; heating = 'aerodynamic' "
    "needs attached shocks (docs/model.md §13)"
)
#: the episode suffix of :meth:`AerodynamicHeating.update_warnings`
ONCE = " (reported once until the condition clears)."


@dataclass(frozen=True)
class ProfileTemperatures:
    """Wall temperatures of the prescribed field T_0 + delta_T tau(eta) [K].

    ``tau_max``, ``tau_min``: extremes of tau over the chord; ``tau_mean``: its mean
    (integral over eta); ``tau_leading_edge``: tau(0).
    """

    t0: float
    tau_max: float
    tau_min: float
    tau_mean: float
    tau_leading_edge: float

    @classmethod
    def of(cls, config: SurfaceConfig) -> ProfileTemperatures:
        prof = config.heating
        mean = float(cell_integrals(np.linspace(0.0, 1.0, _CELLS + 1), prof.tau_of_eta).sum())
        # extremes: the edges, the profile's own nodes (piecewise linear) and a fine grid
        pts = np.unique(np.concatenate([np.linspace(0.0, 1.0, 4001), np.asarray(prof.eta)]))
        tau = prof.tau_of_eta(pts)
        return cls(
            config.thermal.initial_wall_temperature,
            float(tau.max()),
            float(tau.min()),
            mean,
            float(prof.tau_of_eta(np.array([0.0]))[0]),
        )

    def outputs(self, delta_T: float) -> tuple[float, float, float, float]:
        """(T_wall_max, T_wall_mean, T_leading_edge, delta_T_equivalent) [K]."""
        top = self.tau_max if delta_T >= 0.0 else self.tau_min
        return (
            self.t0 + delta_T * top,
            self.t0 + delta_T * self.tau_mean,
            self.t0 + delta_T * self.tau_leading_edge,
            delta_T,
        )


class AerodynamicHeating:
    """The computed temperature field of one FMU instance (module docstring).

    ``interval`` [s]: the ``thermal_step`` parameter. The state is :attr:`field` [K]
    (n_cells,), :attr:`elapsed` [s] since the last update and :attr:`warned`.
    """

    def __init__(self, model: ReducedModel, interval: float) -> None:
        # imported here: the prescribed mode does not load the thermal model (and its
        # scipy.optimize), which keeps the FMU's import and interpreter finalization lean
        from ..model.coupling import ThermalCoupling
        from ..model.edgeflow import detachment

        self._detachment = detachment
        self.coupling = ThermalCoupling.of(model)
        self.interval = float(interval)
        self.thickness_ratio = model.config.airfoil.thickness_ratio
        #: the state-space pieces of the KT_j: [A | B] gets sum_j c_j pieces[j]
        self.pieces = thermal_pieces(self.coupling.modal_kt, model.affine.AB0.shape[1])
        self._detach: tuple[tuple[float, float], str | None] | None = None
        self._condition: tuple[tuple[float, ...], Any] | None = None  # the last edge flow
        self.warned: dict[str, bool] = dict.fromkeys(HEATING_WARNINGS, False)
        self.reset()

    # -- state ----------------------------------------------------------------------
    def reset(self) -> None:
        """The uniform field at the stress-free temperature, nothing elapsed."""
        self.commit(self.coupling.initial_state(), 0.0)
        self.warned = dict.fromkeys(HEATING_WARNINGS, False)

    def commit(self, field: np.ndarray, elapsed: float) -> None:
        """Make ``field`` [K] and ``elapsed`` [s] the state."""
        self.field = np.asarray(field, dtype=float)
        self.elapsed = float(elapsed)
        #: Legendre coefficients c_j [K] of the field's rise (the stepper's thermal key)
        self.coefficients = tuple(self.coupling.coefficients(self.field).tolist())
        self._outputs: tuple[float, float, float, float] | None = None
        self._buckled: bool | None = None

    def state(self) -> dict[str, Any]:
        return {"field": self.field.tolist(), "elapsed": self.elapsed, "warned": dict(self.warned)}

    def restore(self, s: Mapping[str, Any]) -> None:
        """Restore :meth:`state`; raises ValueError if the field does not fit."""
        field = np.array(s["field"], dtype=float)
        if field.shape != self.field.shape:
            raise ValueError(f"the FMU state's temperature field has {field.size} cells")
        self.commit(field, float(s["elapsed"]))
        self.warned = {k: bool(s["warned"].get(k, False)) for k in HEATING_WARNINGS}

    # -- the step -------------------------------------------------------------------
    def check(self, mach: float, alpha: float) -> str | None:
        """Why the edge flow of (mach, alpha [rad]) cannot be computed (a detached shock
        on a front face), or None; cheap, cached for a held condition."""
        key = (mach, alpha)
        if self._detach is None or self._detach[0] != key:
            why = self._detachment(mach, alpha, self.thickness_ratio)
            if why is not None:
                why = DETACHED_INPUTS.format(mach=mach, alpha=alpha, why=why)
            self._detach = (key, why)
        return self._detach[1]

    def advance(
        self, h: float, mach: float, q_inf: float, a_inf: float, alpha: float
    ) -> tuple[np.ndarray | None, float]:
        """(field, elapsed) after a communication step h [s] at the held inputs: a new
        field if the update is due (None otherwise). Does not change the state; raises
        an InputError (DetachedShockError) if the edge flow cannot be computed."""
        elapsed = self.elapsed + h
        if elapsed < self.interval * (1.0 - 1e-12):
            return None, elapsed
        key = (mach, q_inf, a_inf, alpha)
        th = self.coupling.thermal
        if self._condition is None or self._condition[0] != key:  # a pure function of key
            self._condition = (key, th.condition(mach, q_inf, a_inf, alpha))
        return th.advance_at(self.field, elapsed, self._condition[1]), 0.0

    # -- outputs --------------------------------------------------------------------
    def outputs(self) -> tuple[float, float, float, float]:
        """(T_wall_max, T_wall_mean, T_leading_edge, delta_T_equivalent) [K]."""
        if self._outputs is None:
            o = self.coupling.outputs(self.field)
            self._outputs = (
                o["t_wall_max_k"],
                o["t_wall_mean_k"],
                o["t_leading_edge_k"],
                o["t_ref_equivalent_k"],
            )
        return self._outputs

    def buckled(self) -> bool:
        """True when the field buckles the reduced model (K + KT not positive definite)."""
        if self._buckled is None:
            self._buckled = self.coupling.buckled(self.field)
        return self._buckled

    # -- warnings -------------------------------------------------------------------
    def update_warnings(self, delta_T: float, time: float, log: Callable[[str], None]) -> bool:
        """Log each warning whose episode starts now (delta_T set, field buckled);
        True if any was logged. Replaces :attr:`warned` (never mutates it)."""
        now = {"delta_T_ignored": delta_T != 0.0, "field_buckled": self.buckled()}
        if not any(now.values()) and not any(self.warned.values()):
            return False
        logged = False
        for k, on in now.items():
            if on and not self.warned[k]:
                t_max, _, _, t_eq = self.outputs()
                text = HEATING_WARNINGS[k].format(
                    delta_T=delta_T, t_max=t_max, t_eq=t_eq, time=time
                )
                log(text + ONCE)
                logged = True
        self.warned = now
        return logged
