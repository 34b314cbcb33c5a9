"""Computed heating coupled to the plate (docs/model.md §13): the chordwise field of
:mod:`hsvcs.model.heating` drives the thermal stiffness, buckling and flutter.

KT is linear in the temperature rise dT(eta) = T(eta) - T_0 above the stress-free
temperature T_0 (= ``initial_wall_temperature``), so with the Legendre coefficients
c_j of dT (exact projection of the cell averages, :func:`hsvcs.model.thermal.cell_projection`)
``KT = sum_j c_j KT_j`` (:func:`hsvcs.model.surface.chordwise_stiffness`, projected on the
model's modes). The default degree N_F + 3 represents every field's KT exactly.

:class:`ThermalCoupling` is the interface a time-stepping caller uses (the CLI
``heating`` command; the FMU's aerodynamic mode):
``field, c = coupling.step(field, dt, mach, q_inf, a_inf, alpha)`` gives the new field
and its KT coefficients c_j [K]; ``coupling.stiffness(field)`` (modal KT [1/s^2]) and
:meth:`ThermalCoupling.outputs` the rest.
:func:`hsvcs.analysis.heating_history.heating_history` runs a whole trajectory with the
flutter margin at every row.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .heating import DEFAULT_CELLS, PlateThermal
from .quadrature import cell_integrals
from .surface import chordwise_stiffness
from .system import ReducedModel
from .thermal import assemble_stiffness, cell_projection

__all__ = ["ThermalCoupling"]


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
        (so every T_ref-based analysis, e.g. :func:`hsvcs.analysis.boundary.flutter_point`,
        applies)."""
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
