"""Aerodynamic heating of the plate and its chordwise temperature field (docs/model.md §13).

* Convective flux per face by Eckert's reference-temperature method on the edge
  states of :mod:`hsvcs.model.edgeflow`: ``T* = T_e [1 + 0.032 M_e^2 + 0.58 (T_w/T_e - 1)]``,
  ``rho* = p_e / (R T*)``, Sutherland ``mu* = 1.458e-6 T*^1.5 / (T* + 110.4)``,
  ``Re*_x = rho* u_e x / mu*``, laminar ``St* = 0.332 Re*_x^-1/2 Pr^-2/3``, turbulent
  ``St* = 0.0296 Re*_x^-1/5 Pr^-2/3`` (Pr = 0.71), recovery temperature
  ``T_aw = T_e (1 + r (gamma - 1)/2 M_e^2)`` with ``r = Pr^1/2`` (laminar) or ``Pr^1/3``
  (turbulent), ``q = rho* u_e c_p St* (T_aw - T_w)`` [W/m^2]. Turbulent where the edge
  Reynolds number ``rho_e u_e x / mu_e`` of the face reaches ``transition_reynolds``;
  ``x = eta c_mean`` from the leading edge on every face.
* Radiation ``eps sigma (T_w^4 - T_inf^4)`` from each of the two faces.
* The field T(eta, t) [K]: one temperature through the thickness, finite volumes of
  equal width in eta (cell averages), ``rho c h_p dT/dt = k h_p d2T/dx2 + q_upper +
  q_lower - 2 eps sigma (T^4 - T_inf^4)``, adiabatic edges. The convective flux of a
  cell is the exact integral of ``q(x)`` over the cell at the cell's temperature
  (the laminar ``x^-1/2`` singularity at the leading edge is integrable), split
  exactly at mid-chord and at the transition point, so the heat input converges as
  the grid is refined.
* Time integration: the two-stage, L-stable, linearly implicit Rosenbrock method
  ROS2 (Verwer, Spee, Blom & Hundsdorfer, SIAM J. Sci. Comput. 20, 1999), second
  order for any Jacobian approximation; the Jacobian is the exact tridiagonal
  conduction operator plus the analytic diagonal derivative of the surface fluxes, so each
  stage is one tridiagonal solve. The flight condition is held over a step.

Cost (the FMU calls :meth:`PlateThermal.condition` and :meth:`PlateThermal.step` in its
step loop; ``benchmarks/thermal_step.py``): ``condition`` flattens the convective flux of
all (face, regime, cell) pairs with a nonzero weight into one set of terms, so a flux
and its slope are a few array operations whatever the number of faces; the stage matrix
(times rho c h_p) is symmetric tridiagonal, factored once per step by LAPACK ``dptsv``
and reused for the second stage (``dpttrs``); a matrix that is not positive definite
falls back to the general banded solve.

:class:`PlateThermal` is the thermal model of one configuration; its
:meth:`PlateThermal.advance` is what a time-stepping caller (the CLI's
``heating`` command, the FMU) calls once per step.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import NamedTuple

import numpy as np
import scipy.linalg
from scipy.linalg.lapack import dptsv, dpttrs

from .config import SurfaceConfig
from .edgeflow import (
    CP_AIR,
    FACES,
    GAMMA,
    R_AIR,
    GasState,
    at_dynamic_pressure,
    unit_face_states,
)
from .limits import Range

__all__ = [
    "SIGMA",
    "PRANDTL",
    "DEFAULT_CELLS",
    "MAX_SUBSTEP",
    "sutherland_viscosity",
    "reference_temperature",
    "recovery_temperature",
    "eckert_heat_flux",
    "transition_length",
    "mean_chord",
    "FaceFluxes",
    "HeatingCondition",
    "PlateThermal",
]

SIGMA = 5.670374419e-8
"""Stefan-Boltzmann constant [W/(m^2 K^4)] (CODATA 2018, exact)."""
PRANDTL = 0.71
"""Prandtl number of air [-], constant."""
DEFAULT_CELLS = 400
"""Default number of chordwise finite volumes."""
MAX_SUBSTEP = 0.25
"""Default largest ROS2 step [s] inside :meth:`PlateThermal.advance`."""

_REGIMES = {False: (0.332, 0.5), True: (0.0296, 0.2)}  # (C, n): St* = C Re*^-n Pr^-2/3
_CELLS = Range(2, None, integer=True)
_ROS2_GAMMA = 1.0 + 1.0 / math.sqrt(2.0)


def sutherland_viscosity(temperature: np.ndarray | float) -> np.ndarray:
    """Dynamic viscosity of air [Pa s] at ``temperature`` [K] (Sutherland's law)."""
    t = np.asarray(temperature, dtype=float)
    return 1.458e-6 * t**1.5 / (t + 110.4)


def reference_temperature(edge: GasState, wall_temperature: np.ndarray | float) -> np.ndarray:
    """Eckert's reference temperature T* [K] for the edge state and wall temperature [K]."""
    te = edge.temperature
    return te * (
        1.0 + 0.032 * edge.mach**2 + 0.58 * (np.asarray(wall_temperature, dtype=float) / te - 1.0)
    )


def recovery_temperature(edge: GasState, turbulent: bool) -> float:
    """Adiabatic-wall temperature T_aw [K], recovery factor Pr^(1/3) turbulent, Pr^(1/2)
    laminar."""
    r = PRANDTL ** (1.0 / 3.0 if turbulent else 0.5)
    return edge.temperature * (1.0 + r * 0.5 * (GAMMA - 1.0) * edge.mach**2)


def _coefficient(edge: GasState, wall_temperature: np.ndarray, turbulent: bool) -> np.ndarray:
    """A [W/m^2 m^n] with q = A x^-n: the x-independent part of Eckert's flux."""
    c, n = _REGIMES[turbulent]
    ts = reference_temperature(edge, wall_temperature)
    rho_u = edge.pressure / (R_AIR * ts) * edge.velocity
    mu = sutherland_viscosity(ts)
    taw = recovery_temperature(edge, turbulent)
    return (
        c * PRANDTL ** (-2.0 / 3.0) * CP_AIR * rho_u ** (1.0 - n) * mu**n * (taw - wall_temperature)
    )


def _coefficient_slope(
    edge: GasState, wall_temperature: np.ndarray, turbulent: bool
) -> tuple[np.ndarray, np.ndarray]:
    """(A, dA/dT_w) of :func:`_coefficient`, the slope analytic:
    A = B(T*) (T_aw - T_w), d ln B / d T* = -(1 - n) / T* + n (1.5 / T* - 1 / (T* + 110.4)),
    dT*/dT_w = 0.58."""
    c, n = _REGIMES[turbulent]
    ts = reference_temperature(edge, wall_temperature)
    rho_u = edge.pressure / (R_AIR * ts) * edge.velocity
    mu = 1.458e-6 * ts**1.5 / (ts + 110.4)
    drive = recovery_temperature(edge, turbulent) - wall_temperature
    a = c * PRANDTL ** (-2.0 / 3.0) * CP_AIR * rho_u ** (1.0 - n) * mu**n * drive
    dlnb = -(1.0 - n) / ts + n * (1.5 / ts - 1.0 / (ts + 110.4))
    return a, a * 0.58 * dlnb - a / drive


def eckert_heat_flux(
    edge: GasState, x: np.ndarray | float, wall_temperature: np.ndarray | float, turbulent: bool
) -> np.ndarray:
    """Local convective heat flux into the wall [W/m^2] at running length x [m] > 0."""
    tw = np.asarray(wall_temperature, dtype=float)
    return _coefficient(edge, tw, turbulent) * np.asarray(x, dtype=float) ** -_REGIMES[turbulent][1]


def transition_length(edge: GasState, transition_reynolds: float) -> float:
    """Running length [m] at which the edge Reynolds number rho_e u_e x / mu_e reaches
    ``transition_reynolds``."""
    t = edge.temperature
    mu = 1.458e-6 * t**1.5 / (t + 110.4)  # sutherland_viscosity, in scalar arithmetic
    mass_flux = edge.density * edge.velocity
    return math.inf if mass_flux <= 0.0 else transition_reynolds * mu / mass_flux


def mean_chord(cfg: SurfaceConfig) -> float:
    """c_mean = planform area / span [m] = c_r (1 + r) / 2 for the trapezoid."""
    return 0.5 * cfg.planform.root_chord * (1.0 + cfg.planform.taper)


@dataclass(frozen=True)
class FaceFluxes:
    """One face's edge state and its cell weights: the flux into cell i at wall
    temperature T_i is ``A_lam(T_i) w_lam[i] + A_turb(T_i) w_turb[i]``, where
    ``w = (1 / dx) integral_cell x^-n dx`` over the cell's laminar / turbulent part
    of the face [m^-n]."""

    name: str
    edge: GasState
    w_laminar: np.ndarray
    w_turbulent: np.ndarray

    @cached_property
    def _spans(self) -> list[tuple[bool, slice, np.ndarray]]:
        """(turbulent, cells, weights) of the regimes present on this face."""
        out = []
        for turbulent, w in ((False, self.w_laminar), (True, self.w_turbulent)):
            on = np.flatnonzero(w)
            if on.size:
                sl = slice(int(on[0]), int(on[-1]) + 1)
                out.append((turbulent, sl, w[sl]))
        return out

    def flux(self, wall_temperature: np.ndarray, slope: bool = False) -> np.ndarray:
        """Cell-averaged convective flux of this face [W/m^2] (zero outside the face);
        with ``slope``, shape (2, n): the flux and its derivative d/dT_w [W/(m^2 K)]."""
        out = np.zeros((2, wall_temperature.size) if slope else wall_temperature.shape)
        for turbulent, sl, w in self._spans:
            if slope:
                a, da = _coefficient_slope(self.edge, wall_temperature[sl], turbulent)
                out[0, sl] += a * w
                out[1, sl] += da * w
            else:
                out[sl] += _coefficient(self.edge, wall_temperature[sl], turbulent) * w
        return out


# per regime (laminar, turbulent): (c Pr^-2/3 c_p 1.458e-6^n, n, r (gamma - 1) / 2)
_SPAN_FACTORS = tuple(
    (
        c * PRANDTL ** (-2.0 / 3.0) * CP_AIR * 1.458e-6**n,
        n,
        PRANDTL ** (1.0 / 3.0 if turbulent else 0.5) * 0.5 * (GAMMA - 1.0),
    )
    for turbulent, (c, n) in sorted(_REGIMES.items())
)


def _span_table(edges: Sequence[GasState]) -> np.ndarray:
    """(7, 2 len(edges)): per face, laminar then turbulent, the constants of Eckert's
    coefficient :func:`_coefficient` multiplied out as
    ``A(T_w) = K T*^p1 (T* + 110.4)^p2 (T_aw - T_w)``, ``T* = T*_0 + 0.58 T_w``: rows
    T*_0 [K], K, p1 = 2.5 n - 1, p2 = -n, T_aw [K], 0.58 p1, 0.58 p2."""
    rows: list[float] = []
    for edge in edges:
        te, m2 = edge.temperature, edge.mach**2
        t0 = te * (1.0 + 0.032 * m2 - 0.58)
        mass_flux = edge.pressure * edge.velocity / R_AIR  # rho* u_e T* [kg K/(m^2 s)]
        for k, n, r in _SPAN_FACTORS:
            p1 = 2.5 * n - 1.0
            rows += (
                t0,
                k * mass_flux ** (1.0 - n),
                p1,
                -n,
                te * (1.0 + r * m2),
                0.58 * p1,
                -0.58 * n,
            )
    return np.array(rows).reshape(-1, 7).T


class _FluxTerms(NamedTuple):
    """Every nonzero (face, regime, cell) term of the convective flux, flattened in that
    order: the flux into cell ``cell[j]`` is the sum over the terms j of
    ``scale[j] T*^p1[j] (T* + 110.4)^p2[j] (recovery[j] - T_w)``, ``T* = offset[j] +
    0.58 T_w`` [K], ``scale`` = K times the cell weight of :class:`FaceFluxes`."""

    n_cells: int
    cell: np.ndarray  # (m,) cell index of each term
    offset: np.ndarray  # (m,) T*_0 [K]
    scale: np.ndarray  # (m,) K w [W/m^2 K^-(p1 + p2 + 1)]
    p1: np.ndarray  # (m,) exponent of T* [-]
    p2: np.ndarray  # (m,) exponent of T* + 110.4 [-]
    recovery: np.ndarray  # (m,) T_aw [K]
    s1: np.ndarray  # (m,) 0.58 p1 [1]
    s2: np.ndarray  # (m,) 0.58 p2 [1]

    @classmethod
    def of(cls, faces: Sequence[FaceFluxes]) -> _FluxTerms:
        """The terms of ``faces``."""
        weights = np.array([w for f in faces for w in (f.w_laminar, f.w_turbulent)])
        n = weights.shape[1]
        nz = (weights != 0.0).ravel().nonzero()[0]
        span = nz // n
        table = _span_table([f.edge for f in faces])
        return cls.gather(n, table, nz - span * n, span, weights.take(nz))

    @classmethod
    def gather(
        cls, n_cells: int, table: np.ndarray, cell: np.ndarray, span: np.ndarray, w: np.ndarray
    ) -> _FluxTerms:
        """The terms of cells ``cell`` with weights ``w`` [m^-n] on the spans ``span``
        (columns of the :func:`_span_table` ``table``)."""
        t0, k, p1, p2, taw, s1, s2 = table.take(span, axis=1)
        return cls(n_cells, cell, t0, k * w, p1, p2, taw, s1, s2)

    def _powers(self, wall_temperature: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(T_w [K], T* [K], B = scale T*^p1 (T* + 110.4)^p2 [W/(m^2 K)]) per term."""
        tw = wall_temperature[self.cell]
        ts = tw * 0.58
        ts += self.offset
        b = np.log(ts)
        b *= self.p1
        e = ts + 110.4
        e = np.log(e, out=e)
        e *= self.p2
        b += e
        b = np.exp(b, out=b)
        b *= self.scale
        return tw, ts, b

    def flux(self, wall_temperature: np.ndarray) -> np.ndarray:
        """Cell-averaged convective flux of all faces [W/m^2], (n_cells,)."""
        tw, _, b = self._powers(wall_temperature)
        a = np.subtract(self.recovery, tw, out=tw)
        a *= b
        return np.bincount(self.cell, a, self.n_cells)

    def flux_slope(self, wall_temperature: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The flux of :meth:`flux` and its derivative d/dT_w [W/(m^2 K)],
        ``dA/dT_w = 0.58 (p1 / T* + p2 / (T* + 110.4)) A - A / (T_aw - T_w)``."""
        tw, ts, b = self._powers(wall_temperature)
        a = np.subtract(self.recovery, tw, out=tw)
        a *= b
        da = self.s1 / ts
        ts += 110.4
        da += np.divide(self.s2, ts, out=ts)
        da *= a
        da -= b
        n = self.n_cells
        return np.bincount(self.cell, a, n), np.bincount(self.cell, da, n)


@dataclass(frozen=True)
class HeatingCondition:
    """The flight condition's part of the thermal right-hand side (faces and T_inf [K])."""

    faces: tuple[FaceFluxes, ...]
    t_inf: float
    _terms: _FluxTerms | None = dataclasses.field(
        default=None, repr=False, compare=False, kw_only=True
    )
    """The faces' fluxes as flat terms; None: computed from ``faces``."""

    def __post_init__(self) -> None:
        if self._terms is None:
            object.__setattr__(self, "_terms", _FluxTerms.of(self.faces))

    @property
    def terms(self) -> _FluxTerms:
        """The convective flux of :attr:`faces` as flat terms (what the time step uses)."""
        assert self._terms is not None  # set in __post_init__
        return self._terms

    def convective(self, wall_temperature: np.ndarray, slope: bool = False) -> np.ndarray:
        """Sum of both faces' cell-averaged convective fluxes [W/m^2] (with ``slope``,
        stacked with its derivative d/dT_w [W/(m^2 K)], shape (2, n))."""
        tw = np.asarray(wall_temperature, dtype=float)
        return np.array(self.terms.flux_slope(tw)) if slope else self.terms.flux(tw)


@dataclass(frozen=True)
class _Grid:
    """The arrays of a :class:`PlateThermal` that no flight condition changes.

    Each face's weights are computed on ``half = n_cells // 2 + 1`` cells only, the
    first ones (front faces) or the last ones (rear faces): a face covers half the
    chord, so the cells outside have zero weight with half a cell to spare."""

    m: tuple[float, float]  # 1 - n of the laminar, turbulent regime [-]
    weight_factor: np.ndarray  # (2, 1) 1 / (m dx) [1/m]
    face_powers: np.ndarray  # (faces, 2, half + 1) x^m of each face's cell edges [m^m]
    face_cell: np.ndarray  # (faces * 2 * half,) cell of each (face, regime, cell) position
    face_span: np.ndarray  # (the same) its span 2 face + regime
    face_scatter: np.ndarray  # (the same) its flat index in (faces, 2, n_cells)
    kh_dx2: float  # k h_p / dx^2 [W/(m^2 K)]
    conduction_diagonal: np.ndarray  # (n_cells,) k h_p / dx^2 (1, 2, ..., 2, 1) [W/(m^2 K)]
    heat_capacity: float  # rho c h_p [J/(m^2 K)]
    radiation: float  # 2 eps sigma [W/(m^2 K^4)]
    ones: np.ndarray  # (n_cells - 1,)

    @classmethod
    def of(cls, th: PlateThermal) -> _Grid:
        """The arrays of ``th``."""
        n, nf = th.n_cells, len(FACES)
        half = n // 2 + 1
        m = (1.0 - _REGIMES[False][1], 1.0 - _REGIMES[True][1])
        xe = th.edges_eta * th.chord
        powers = np.stack([xe**mi for mi in m])  # as float ** float: x^0.5 is sqrt(x)
        start = [0 if name.endswith("front") else n - half for name in FACES]
        cell = np.array(start)[:, None, None] + np.arange(half)
        cell = np.broadcast_to(cell, (nf, 2, half))
        span = np.broadcast_to(np.arange(2 * nf).reshape(nf, 2, 1), (nf, 2, half))
        kh_dx2 = th.conductivity * th.thickness / th.dx**2
        diag = np.full(n, 2.0 * kh_dx2)
        diag[0] = diag[-1] = kh_dx2
        return cls(
            m,
            1.0 / (np.array(m)[:, None] * th.dx),
            np.stack([powers[:, s : s + half + 1] for s in start]),
            cell.ravel(),
            span.ravel(),
            (span * n + cell).ravel(),
            kh_dx2,
            diag,
            th.heat_capacity,
            2.0 * th.emissivity * SIGMA,
            np.ones(n - 1),
        )


@dataclass(frozen=True)
class PlateThermal:
    """Chordwise thermal model of one plate on ``n_cells`` equal finite volumes in eta.

    Lengths [m], temperatures [K]; ``chord`` is c_mean. Build with :meth:`from_config`.
    """

    chord: float
    thickness: float  # h_p [m]
    thickness_ratio: float  # tau_w [-]
    density: float  # rho [kg/m^3]
    specific_heat: float  # c [J/(kg K)]
    conductivity: float  # k [W/(m K)]
    emissivity: float  # eps [-]
    initial_temperature: float  # T_0 [K], also stress-free
    transition_reynolds: float  # [-]
    n_cells: int = DEFAULT_CELLS

    @classmethod
    def from_config(cls, cfg: SurfaceConfig, n_cells: int = DEFAULT_CELLS) -> PlateThermal:
        """The thermal model of a configuration (its ``[thermal]`` section)."""
        th = cfg.thermal
        return cls(
            mean_chord(cfg),
            cfg.planform.plate_thickness,
            cfg.airfoil.thickness_ratio,
            cfg.material.density,
            th.specific_heat,
            th.conductivity,
            th.emissivity,
            th.initial_wall_temperature,
            th.transition_reynolds,
            _CELLS.check("n_cells", n_cells),
        )

    @property
    def edges_eta(self) -> np.ndarray:
        """Cell edges in eta, (n_cells + 1,)."""
        return np.linspace(0.0, 1.0, self.n_cells + 1)

    @property
    def centres_eta(self) -> np.ndarray:
        """Cell centres in eta, (n_cells,)."""
        e = self.edges_eta
        return 0.5 * (e[1:] + e[:-1])

    @property
    def dx(self) -> float:
        """Cell width [m]."""
        return self.chord / self.n_cells

    @property
    def heat_capacity(self) -> float:
        """rho c h_p [J/(m^2 K)] per unit planform area."""
        return self.density * self.specific_heat * self.thickness

    def initial_state(self) -> np.ndarray:
        """The uniform initial field T_0 [K], (n_cells,)."""
        return np.full(self.n_cells, self.initial_temperature)

    @cached_property
    def _grid(self) -> _Grid:
        """The arrays of this grid that no flight condition changes."""
        return _Grid.of(self)

    def condition(
        self, mach: float, q_inf: float, a_inf: float, alpha: float = 0.0
    ) -> HeatingCondition:
        """Edge flow and cell weights at a flight condition: Mach [-], q_inf [Pa],
        a_inf [m/s], alpha [rad] nose up. Raises DetachedShockError for a detached shock."""
        # one edge-flow evaluation per condition, shared with local piston theory
        unit = unit_face_states(mach, a_inf, alpha, self.thickness_ratio)
        states = at_dynamic_pressure(unit, q_inf)
        g = self._grid
        half = 0.5 * self.chord
        lam, turb = g.m
        # x^m (m = 1 - n) at the ends of the span [a, b] [m] of every (face, regime):
        # laminar [lo, x_t], turbulent [x_t, hi]
        ends = []
        for name, st in zip(FACES, states, strict=True):
            lo, hi = (0.0, half) if name.endswith("front") else (half, self.chord)
            xt = min(max(transition_length(st, self.transition_reynolds), lo), hi)
            ends.append(((lo**lam, xt**lam), (xt**turb, hi**turb)))
        # w = (b'^m - a'^m) / (m dx) with [a', b'] the cell clipped to the span; x^m is
        # increasing, so the clip is done on the powers of the cell edges
        e = np.array(ends)
        w = np.minimum(np.maximum(g.face_powers, e[..., :1]), e[..., 1:])
        w = np.subtract(w[..., 1:], w[..., :-1])
        w *= g.weight_factor
        full = np.zeros((len(FACES), 2, self.n_cells))
        full.ravel()[g.face_scatter] = w.ravel()
        nz = (w != 0.0).ravel().nonzero()[0]
        terms = _FluxTerms.gather(
            self.n_cells,
            _span_table(states),
            g.face_cell.take(nz),
            g.face_span.take(nz),
            w.take(nz),
        )
        faces = tuple(
            FaceFluxes(name, st, full[i, 0], full[i, 1])
            for i, (name, st) in enumerate(zip(FACES, states, strict=True))
        )
        return HeatingCondition(faces, a_inf * a_inf / (GAMMA * R_AIR), _terms=terms)

    def net_flux(self, field: np.ndarray, cond: HeatingCondition) -> np.ndarray:
        """Convection into both faces minus radiation from both [W/m^2], per cell."""
        return cond.convective(field) - 2.0 * self.emissivity * SIGMA * (field**4 - cond.t_inf**4)

    def _conduction(self, field: np.ndarray) -> np.ndarray:
        """k h_p d2T/dx2 [W/m^2] with adiabatic edges."""
        d = np.zeros(self.n_cells + 1)  # T_i - T_(i-1) at the cell faces, 0 at both edges
        np.subtract(field[1:], field[:-1], out=d[1:-1])
        lap = np.subtract(d[1:], d[:-1])
        lap *= self._grid.kh_dx2
        return lap

    def rate(self, field: np.ndarray, cond: HeatingCondition) -> np.ndarray:
        """dT/dt [K/s] of every cell."""
        return (self._conduction(field) + self.net_flux(field, cond)) / self.heat_capacity

    def _heating(
        self, field: np.ndarray, convective: np.ndarray, t_inf4: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """rho c h_p dT/dt [W/m^2] from the field [K] and its convective flux [W/m^2],
        and T^2 [K^2]."""
        t2 = field * field
        out = t2 * t2
        out -= t_inf4
        out *= -self._grid.radiation
        out += convective
        out += self._conduction(field)
        return out, t2

    def step(self, field: np.ndarray, h: float, cond: HeatingCondition) -> np.ndarray:
        """One ROS2 step of length h [s] (held condition)."""
        g, terms = self._grid, cond.terms
        field = np.asarray(field, dtype=float)
        gh = _ROS2_GAMMA * h
        t_inf4 = cond.t_inf**4
        # the stages, times rho c h_p: (rho c h_p I - gh (K + D)) k = rho c h_p f, with
        # K the conduction operator and D = diag(d(net flux)/dT) [W/(m^2 K)]: symmetric,
        # tridiagonal, positive definite unless the flux slope is strongly positive
        q, dq = terms.flux_slope(field)
        rhs, t2 = self._heating(field, q, t_inf4)
        diag = t2 * field
        diag *= 4.0 * g.radiation
        diag -= dq
        diag += g.conduction_diagonal
        diag *= gh
        diag += g.heat_capacity
        off = g.ones * (-gh * g.kh_dx2)
        d, e, k1, info = dptsv(diag, off, rhs, overwrite_d=1, overwrite_e=1, overwrite_b=1)
        if info:  # not positive definite: the general banded solve
            return self._step_banded(field, h, cond)
        k2 = k1 * h
        k2 += field
        k2, _ = self._heating(k2, terms.flux(k2), t_inf4)
        k2 -= (2.0 * g.heat_capacity) * k1
        k2, _ = dpttrs(d, e, k2, overwrite_b=1)
        k1 *= 1.5 * h
        k2 *= 0.5 * h
        k2 += k1
        k2 += field
        if not math.isfinite(k2.sum()):
            raise ValueError(
                "the thermal step met a field or flight condition that is not finite "
                f"(T_inf = {cond.t_inf!r} K, field {np.abs(field).max()!r} K at most)"
            )
        return k2

    def _step_banded(self, field: np.ndarray, h: float, cond: HeatingCondition) -> np.ndarray:
        """:meth:`step` by two general banded solves, for a system that is not positive
        definite (I - gh J with J = conduction + d(net flux)/dT, over rho c h_p)."""
        g = self._grid
        q, dq = cond.terms.flux_slope(field)
        gh = _ROS2_GAMMA * h
        ab = np.zeros((3, self.n_cells))
        ab[0, 1:] = ab[2, :-1] = -gh * g.kh_dx2 / g.heat_capacity
        ab[1] = 1.0 + gh * (g.conduction_diagonal - dq + 4.0 * g.radiation * field**3) / (
            g.heat_capacity
        )
        rate = self._heating(field, q, cond.t_inf**4)[0] / g.heat_capacity
        k1 = scipy.linalg.solve_banded((1, 1), ab, rate)
        k2 = scipy.linalg.solve_banded((1, 1), ab, self.rate(field + h * k1, cond) - 2.0 * k1)
        return field + h * (1.5 * k1 + 0.5 * k2)

    def advance(
        self,
        field: np.ndarray,
        dt: float,
        mach: float,
        q_inf: float,
        a_inf: float,
        alpha: float = 0.0,
        max_substep: float = MAX_SUBSTEP,
    ) -> np.ndarray:
        """The field [K] after ``dt`` [s] at a held flight condition (Mach, q_inf [Pa],
        a_inf [m/s], alpha [rad]), in ceil(dt / max_substep) equal ROS2 steps."""
        if dt <= 0.0:
            return np.array(field, dtype=float)
        return self.advance_at(field, dt, self.condition(mach, q_inf, a_inf, alpha), max_substep)

    def advance_at(
        self,
        field: np.ndarray,
        dt: float,
        cond: HeatingCondition,
        max_substep: float = MAX_SUBSTEP,
    ) -> np.ndarray:
        """:meth:`advance` at a condition of :meth:`condition` (which a caller holding the
        flight condition can keep)."""
        n = max(1, math.ceil(dt / max_substep - 1e-12))
        out = np.array(field, dtype=float)
        for _ in range(n):
            out = self.step(out, dt / n, cond)
        return out

    def at_eta(self, field: np.ndarray, eta: np.ndarray) -> np.ndarray:
        """The field [K] at chord fractions eta: linear between cell centres, constant
        in the outer half cells (adiabatic edges)."""
        return np.interp(np.asarray(eta, dtype=float), self.centres_eta, field)
