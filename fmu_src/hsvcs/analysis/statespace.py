"""Linearized state-space model at an operating point, for control design.

``x_t = A x + B u``, ``y = C x + D u`` with ``x = [q; q_t]`` (mass-normalized
modal coordinates and rates), ``u = [alpha, alpha_dot, alpha_ddot, h_dot,
h_ddot]`` (rad, rad/s, rad/s^2, m/s, m/s^2; h down positive, alpha nose up)
and ``y = [tip_displacement, Q[1..n], lift, pivot_moment]`` (m, N/kg^(1/2), N,
N m): ``Q[k]`` is the generalized force on mass-normalized mode k (modes with
``phi^T M phi = 1``, so ``q`` is in m kg^(1/2)), not a force in N.
Export as ``.npz`` or as a ``control.StateSpace`` (python-control, optional).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..model.aero import warn_validity
from ..model.limits import A_INF, DELTA_T, MACH_INPUT, Q_INF
from ..model.system import INPUT_NAMES, ReducedModel, output_names


@dataclass(frozen=True)
class StateSpaceModel:
    """A, B, C, D with the names of states, inputs and outputs and the operating point."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    state_names: tuple[str, ...]
    input_names: tuple[str, ...]
    output_names: tuple[str, ...]
    operating_point: dict[str, float] = field(default_factory=dict)

    @property
    def poles(self) -> np.ndarray:
        """Eigenvalues of A [1/s]."""
        return np.linalg.eigvals(self.A)

    def save_npz(self, path: str | Path) -> Path:
        """Write A, B, C, D, the names and the operating point to ``path`` (.npz)."""
        path = Path(path)
        np.savez(
            path,
            A=self.A,
            B=self.B,
            C=self.C,
            D=self.D,
            state_names=np.array(self.state_names),
            input_names=np.array(self.input_names),
            output_names=np.array(self.output_names),
            operating_point_keys=np.array(list(self.operating_point)),
            operating_point_values=np.array(list(self.operating_point.values()), dtype=float),
        )
        return path if path.suffix == ".npz" else path.with_suffix(path.suffix + ".npz")

    @classmethod
    def load_npz(cls, path: str | Path) -> StateSpaceModel:
        with np.load(path) as z:
            op = dict(
                zip(
                    z["operating_point_keys"].tolist(),
                    z["operating_point_values"].tolist(),
                    strict=True,
                )
            )
            return cls(
                z["A"],
                z["B"],
                z["C"],
                z["D"],
                tuple(z["state_names"].tolist()),
                tuple(z["input_names"].tolist()),
                tuple(z["output_names"].tolist()),
                op,
            )

    def to_control(self):
        """The model as a ``control.StateSpace`` with named signals (needs python-control)."""
        try:
            import control
        except ImportError:  # pragma: no cover - depends on the environment
            raise ImportError(
                "to_control needs the python-control package: pip install 'hsvcs[control]'"
            ) from None
        return control.ss(
            self.A,
            self.B,
            self.C,
            self.D,
            states=list(self.state_names),
            inputs=list(self.input_names),
            outputs=list(self.output_names),
            name="hsvcs",
        )


def linearize(
    model: ReducedModel, mach: float, q_inf: float, a_inf: float, t_ref: float
) -> StateSpaceModel:
    """State-space model at Mach [-], q_inf [Pa], a_inf [m/s] and T_ref [K], each checked
    by :mod:`hsvcs.model.limits` (RangeError); outside piston theory's validity range a
    :class:`hsvcs.model.aero.PistonTheoryWarning`."""
    mach = MACH_INPUT.check("mach", mach)
    q_inf = Q_INF.check("q_inf", q_inf)
    a_inf = A_INF.check("a_inf", a_inf)
    t_ref = DELTA_T.check("t_ref", t_ref)
    warn_validity(mach, model.config.airfoil.thickness_ratio, model.alpha, model.theory)
    A, B, C, D = model.state_space(mach, q_inf, a_inf, t_ref)
    n = model.n
    states = tuple(f"q_modal[{k}]" for k in range(1, n + 1)) + tuple(
        f"q_modal_dot[{k}]" for k in range(1, n + 1)
    )
    op = {
        "mach": float(mach),
        "q_inf": float(q_inf),
        "a_inf": float(a_inf),
        "t_ref": float(t_ref),
    }
    return StateSpaceModel(A, B, C, D, states, INPUT_NAMES, output_names(n), op)
