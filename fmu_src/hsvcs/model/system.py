"""The reduced model and the linear system at a flight condition (docs/model.md §7, §8).

``M q_tt + (CS + CA) q_t + (K + T_ref KT1 + KA) q = QI + QA`` projected on the first
``n_modes`` mass-normalized cold modes, with the structural (modal) damping
``CS = diag(2 zeta_k omega_k)`` of ``[damping] zeta`` (NASTRAN's g = 2 zeta).
State ``x = [q; q_t]`` (2n), inputs
``u = [alpha, alpha_dot, alpha_ddot, h_dot, h_ddot]`` (rad, rad/s, rad/s^2,
m/s, m/s^2), outputs ``y = [tip_displacement, Q_1..Q_n, lift, pivot_moment]``
(m, N/kg^(1/2), N, N m).  The modes are mass-normalized (M = I up to rounding),
so ``q`` is in m kg^(1/2) and the generalized force ``Q_k = phi_k^T (QI + QA)``
of ``q_k'' + ... = Q_k`` in N/kg^(1/2).  Building a condition costs a few
small matrix sums.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from .aero import PistonForces, PistonOperators, local_weights, order_coefficients
from .config import AUTO, AUTO_MODES_RTOL, ConfigError, SurfaceConfig, load_config
from .limits import Range
from .structure import natural_modes
from .surface import Operators, SurfaceMatrices, build_surface
from .thermal import buckling_t_ref

INPUT_NAMES = ("alpha", "alpha_dot", "alpha_ddot", "h_dot", "h_ddot")
INPUT_UNITS = ("rad", "rad/s", "rad/s2", "m/s", "m/s2")
U_ALPHA, U_ALPHA_DOT, U_ALPHA_DDOT, U_H_DOT, U_H_DDOT = range(len(INPUT_NAMES))
"""Columns of B and D (the inputs u, INPUT_NAMES order)."""


def output_rows(n: int) -> tuple[int, slice, slice]:
    """Rows of C and D (:func:`output_names`): tip_displacement, Q[1..n], (lift, pivot_moment)."""
    return 0, slice(1, n + 1), slice(n + 1, n + 3)


def _rigid_forcing(
    F: np.ndarray, speed: float, alpha_forcing: np.ndarray | None = None
) -> np.ndarray:
    """The aerodynamic forcing ``F @ [h_dot + U alpha, alpha_dot]`` as columns of u (the
    ``FA`` or ``FL`` rows of :class:`PistonForces`; U = ``speed``); with ``alpha_forcing``
    (local piston theory) the alpha column is that instead of ``U F[:, 0]``."""
    out = np.zeros((F.shape[0], len(INPUT_NAMES)))
    out[:, U_ALPHA] = speed * F[:, 0] if alpha_forcing is None else alpha_forcing
    out[:, U_ALPHA_DOT] = F[:, 1]
    out[:, U_H_DOT] = F[:, 0]
    return out


def output_names(n: int) -> tuple[str, ...]:
    """Names of the outputs y of :meth:`ReducedModel.state_space`."""
    return ("tip_displacement", *(f"Q[{k}]" for k in range(1, n + 1)), "lift", "pivot_moment")


@dataclass(frozen=True)
class ReducedModel:
    """A surface reduced onto ``n`` cold modes (or its full Ritz basis, in modal form).

    The modes are mass-normalized by construction (:func:`reduce` takes them from
    ``scipy.linalg.eigh(K, M)``, which returns ``Phi^T M Phi = I``), so the modal mass
    ``ops.M`` is the identity up to rounding: the state-space matrices use I in its
    place and never invert it. ``ops.M`` stays available (e.g. to check this).
    """

    surface: SurfaceMatrices
    modes: np.ndarray  # (n_ritz, n) mass-normalized cold mode shapes
    omega: np.ndarray  # (n,) cold circular frequencies [rad/s]
    ops: Operators  # modal operators (M = I, K = diag(omega^2))
    damping: np.ndarray | None = None  # (n,) structural damping 2 zeta_k |omega_k| [1/s]
    n_modes_setting: int | str | None = None  # the n_modes it was reduced with (0, N, "auto")
    alpha: float = 0.0  # mean incidence [rad] of local piston theory's edge flow (at_incidence)

    @property
    def theory(self) -> str:
        """``[aerodynamics] theory``: "classical" or "local" (docs/model.md §6)."""
        return self.config.aerodynamics.theory

    def at_incidence(self, alpha: float) -> ReducedModel:
        """The same model with its edge flow at mean incidence ``alpha`` [rad] (local piston
        theory; the classical theory does not depend on it). Shares the operators."""
        if alpha == self.alpha:
            return self
        return replace(self, alpha=float(alpha))

    @property
    def structural_damping(self) -> np.ndarray:
        """CS = diag(2 zeta_k |omega_k|) in modal coordinates [1/s] (n, n); zero without
        ``[damping]``."""
        c = np.zeros(self.n) if self.damping is None else self.damping
        return np.diag(c)

    @property
    def damping_ratio(self) -> np.ndarray:
        """zeta_k [-] of the retained modes (``[damping] zeta``)."""
        return self.config.damping.ratios(self.n)

    @property
    def config(self) -> SurfaceConfig:
        return self.surface.config

    @property
    def n(self) -> int:
        """Number of modal coordinates."""
        return self.ops.n

    @cached_property
    def buckling_t_ref(self) -> float | None:
        """Smallest T_ref [K] at which this reduced model buckles (None: never); computed once."""
        return buckling_t_ref(self.ops.K, self.ops.KT1)

    def structural_stiffness(self, t_ref: float) -> np.ndarray:
        """K + T_ref KT1 in modal coordinates [1/s^2] (mass-normalized modes: M = I)."""
        return self.ops.K + t_ref * self.ops.KT1

    def aero(
        self,
        mach: float | np.ndarray,
        q_inf: float | np.ndarray,
        a_inf: float | np.ndarray,
        order: int | None = None,
        alpha: float | np.ndarray | None = None,
    ) -> PistonForces:
        """Piston-theory operators at a condition, rows named CA, KA, FA (generalized
        forces) and CL, KL, FL (lift, pivot moment); see PistonOperators.at. With
        ``theory = "local"`` and no explicit ``order``: local piston theory at mean
        incidence ``alpha`` [rad] (default :attr:`alpha`), PistonOperators.local_at."""
        d = self.config.discretization
        if order is None and self.theory == "local":
            return self.ops.aero.local_at(
                mach,
                q_inf,
                a_inf,
                self.alpha if alpha is None else alpha,
                self.config.airfoil.thickness_ratio,
            )
        return self.ops.aero.at(mach, q_inf, a_inf, order or d.piston_order, d.gamma)

    def state_matrix(
        self,
        mach: float | np.ndarray,
        q_inf: float | np.ndarray,
        a_inf: float | np.ndarray,
        t_ref: float | np.ndarray,
        order: int | None = None,
    ) -> np.ndarray:
        """First-order state matrix A = [[0, I], [-(K + T KT1 + KA), -(CS + CA)]] (M = I).

        Arguments broadcast; the result has shape (*broadcast, 2n, 2n), so a
        whole Mach sweep is one call (used by the p-method).
        """
        return self._state_matrix(self.aero(mach, q_inf, a_inf, order), t_ref)

    def _state_matrix(self, f: PistonForces, t_ref: float | np.ndarray) -> np.ndarray:
        """A from the aerodynamic operators of :meth:`aero` (broadcasting)."""
        n = self.n
        dt = np.asarray(t_ref, dtype=float)[..., None, None]
        Kt = self.ops.K + dt * self.ops.KT1 + f.KA
        shape = np.broadcast_shapes(Kt.shape[:-2], f.CA.shape[:-2])
        A = np.zeros((*shape, 2 * n, 2 * n))
        A[..., :n, n:] = np.eye(n)
        A[..., n:, :n] = -Kt
        A[..., n:, n:] = -f.CA
        if self.damping is not None:
            idx = np.arange(n, 2 * n)
            A[..., idx, idx] -= self.damping
        return A

    def thermal_state_matrix(self) -> np.ndarray:
        """dA/dT_ref [1/(s^2 K)]: A(T_ref) = A(0) + T_ref * this (KT is linear in T_ref, and
        B, C, D of :meth:`state_space` do not depend on T_ref). Only the lower-left block,
        -KT1 (M = I), is non-zero."""
        return thermal_pieces(self.ops.KT1, 2 * self.n)

    def state_space(
        self, mach: float, q_inf: float, a_inf: float, t_ref: float, order: int | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(A, B, C, D) of the linear system at a condition, SI (module docstring)."""
        n, nu = self.n, len(INPUT_NAMES)
        f = self.aero(mach, q_inf, a_inf, order)
        speed = mach * a_inf
        # generalized forces QI + QA per input: aerodynamic forcing and inertial relief
        fa = None if f.alpha_forcing is None else f.alpha_forcing[..., : self.n]
        fl = None if f.alpha_forcing is None else f.alpha_forcing[..., self.n :]
        Bq = _rigid_forcing(f.FA, speed, fa)
        Bq[:, U_ALPHA_DDOT] = self.ops.inertial[:, 1]
        Bq[:, U_H_DDOT] = self.ops.inertial[:, 0]
        A = self._state_matrix(f, t_ref)
        B = np.vstack([np.zeros((n, nu)), Bq])
        tip, Q, loads = output_rows(n)
        C = np.zeros((n + 3, 2 * n))
        D = np.zeros((n + 3, nu))
        C[tip, :n] = self.ops.tip
        D[Q] = Bq
        C[loads, :n] = -f.KL
        C[loads, n:] = -f.CL
        D[loads] = _rigid_forcing(f.FL, speed, fl)
        return A, B, C, D

    @cached_property
    def affine(self) -> AffineStateSpace:
        """The state space as an affine function of T_ref and the piston-theory scalars
        (computed once; see :class:`AffineStateSpace`)."""
        return AffineStateSpace.of(self)


@dataclass(frozen=True)
class AffineStateSpace:
    """The system of :meth:`ReducedModel.state_space` as an affine function of
    T_ref and a few scalar functions of the flight condition:

        [A | B](T, s) = AB0 + T ABT + sum_j s_j ABj,     [C | D](s) = CD0 + sum_j s_j CDj,

    with, for each piston-theory power p whose order coefficient k_p is non-zero,
    a stiffness scalar ``4 q k_p M^(p-1)`` [Pa] and a damping scalar
    ``4 q k_p M^(p-2) / a_inf`` [Pa s/m] (docs/model.md, "Piston theory"). A
    condition then costs a weighted sum of precomputed arrays, which is what the
    FMUs' stepper (:mod:`hsvcs.fmu.stepper`) and the native FMU use.

    Shapes: ``AB*`` (2n, 2n + 5), ``ABj`` (m, 2n, 2n + 5), ``CD*`` (n + 3, 2n + 5),
    ``CDj`` (m, n + 3, 2n + 5); rows of C/D as :func:`output_names`, columns
    ``[x; u]`` with u in INPUT_NAMES order.
    """

    AB0: np.ndarray
    ABT: np.ndarray
    ABj: np.ndarray
    CD0: np.ndarray
    CDj: np.ndarray
    powers: tuple[int, ...]  # p of each (stiffness, damping) pair of scalars
    k: tuple[float, ...]  # order coefficients k_p of those powers
    theory: str = "classical"
    thickness_ratio: float = 0.0  # tau_w (local theory: the halves of the chord)

    @property
    def n_scalars(self) -> int:
        return self.ABj.shape[0]

    def scalars(self, mach: float, q_inf: float, a_inf: float, alpha: float = 0.0) -> list[float]:
        """The m scalar functions of the flight condition, stiffness then damping ones
        for each power p: [4 q k_p M^(p-1), 4 q k_p M^(p-2) / a_inf, ...].

        Local theory (``alpha`` [rad]: the mean incidence of the edge flow): for p = 0, 1
        the weights of S = sum rho_e a_e u_e [Pa], D = sum rho_e a_e [Pa s/m] and the
        steady secant dp / alpha [Pa/rad] (:func:`hsvcs.model.aero.local_weights`)."""
        if self.theory == "local":
            w = local_weights(mach, q_inf, a_inf, alpha, self.thickness_ratio)
            return [float(w[row, p]) for p in self.powers for row in (1, 0, 2)]
        out = []
        for p, kp in zip(self.powers, self.k, strict=False):
            c = 4.0 * q_inf * kp * mach ** (p - 1)
            out += [c, c / (mach * a_inf)]
        return out

    @classmethod
    def of(cls, model: ReducedModel) -> AffineStateSpace:
        n, ops = model.n, model.ops
        d = model.config.discretization
        local = model.theory == "local"
        k_all = (1.0, 1.0, 0.0) if local else order_coefficients(d.piston_order, d.gamma)
        powers = tuple(p for p in range(3) if k_all[p] != 0.0)
        # classical: (stiffness, damping) per power; local: (S, D, steady secant) per power
        kinds = ("stiffness_q", "damping", "steady") if local else ("stiffness", "damping")
        ns, nc = 2 * n, 2 * n + len(INPUT_NAMES)
        tip, Q, loads = output_rows(n)
        AB0 = np.zeros((ns, nc))
        AB0[:n, n:ns] = np.eye(n)
        AB0[n:, :n] = -ops.K
        AB0[n:, n:ns] = -model.structural_damping
        AB0[n:, ns + U_ALPHA_DDOT] = ops.inertial[:, 1]
        AB0[n:, ns + U_H_DDOT] = ops.inertial[:, 0]
        ABT = thermal_pieces(ops.KT1, nc)
        CD0 = np.zeros((n + 3, nc))
        CD0[tip, :n] = ops.tip
        CD0[Q, ns + U_ALPHA_DDOT] = ops.inertial[:, 1]
        CD0[Q, ns + U_H_DDOT] = ops.inertial[:, 0]
        ABj, CDj = [], []
        for p in powers:
            for scalar in kinds:
                forces = _per_scalar(ops.aero.modal, p, scalar)  # generalized forces QA
                ab = np.zeros((ns, nc))
                ab[n:] = forces
                cd = np.zeros((n + 3, nc))
                cd[Q, ns:] = forces[:, ns:]  # Q: the rigid-input forcing only
                cd[loads] = _per_scalar(ops.aero.loads, p, scalar)
                ABj.append(ab)
                CDj.append(cd)
        return cls(
            AB0,
            ABT,
            np.array(ABj),
            CD0,
            np.array(CDj),
            powers,
            tuple(float(k_all[p]) for p in powers),
            model.theory,
            model.config.airfoil.thickness_ratio,
        )


def thermal_pieces(kt: np.ndarray, n_columns: int) -> np.ndarray:
    """The rows of [A | B] (or A, ``n_columns`` = 2n) per unit of a modal thermal stiffness
    ``kt`` (..., n, n) [1/s^2 per K]: -kt in the lower-left block (M = I), zero elsewhere
    (B, C and D do not depend on the temperature). ``ABT`` is that of KT1."""
    kt = np.asarray(kt, dtype=float)
    n = kt.shape[-1]
    out = np.zeros((*kt.shape[:-2], 2 * n, n_columns))
    out[..., n:, :n] = -kt
    return out


def _per_scalar(op: PistonOperators, p: int, scalar: str) -> np.ndarray:
    """The rows of ``op`` (generalized forces or loads) of power ``p`` per unit of its
    ``scalar``, as a map of ``[x; u]``: the stiffness scalar 4 q k_p M^(p-1) multiplies
    ``-stiffness q + forcing[:, 0] U alpha``, the damping scalar 4 q k_p M^(p-2) / a_inf
    multiplies ``-damping q_t + forcing @ [h_dot, alpha_dot]``. Local theory splits the
    stiffness one: ``stiffness_q`` (S) multiplies ``-stiffness q`` alone and ``steady`` (the
    secant dp / alpha) multiplies ``forcing[:, 0] alpha``."""
    n = op.n
    g = np.zeros((op.damping.shape[1], 2 * n + len(INPUT_NAMES)))
    u = 2 * n  # first input column
    if scalar == "stiffness_q":
        g[:, :n] = -op.stiffness[p]
    elif scalar == "steady":
        g[:, u + U_ALPHA] = op.forcing[p][:, 0]
    elif scalar == "stiffness":
        g[:, :n] = -op.stiffness[p]
        g[:, u + U_ALPHA] = op.forcing[p][:, 0]  # U alpha
    else:
        g[:, n : 2 * n] = -op.damping[p]
        g[:, u + U_ALPHA_DOT] = op.forcing[p][:, 1]
        g[:, u + U_H_DOT] = op.forcing[p][:, 0]
    return g


#: a mode whose tip deflection is below this fraction of its largest deflection is signed
#: by its largest deflection instead (see :func:`normalize_mode_signs`)
TIP_SIGN_THRESHOLD = 1e-6
SIGN_TIE = 1e-9
"""Points whose |deflection| is within this fraction of a mode's largest are tied for
"largest": a symmetric plate's mode has mirror-image points of equal magnitude, which
rounding (about n_ritz * eps ~ 1e-14 relative) orders differently on another CPU or
LAPACK build; the first of the tied points decides the sign."""


def normalize_mode_signs(modes: np.ndarray, tip: np.ndarray, field: np.ndarray) -> np.ndarray:
    """The mode shapes with a sign that does not depend on the eigensolver.

    Rule (docs/fmu.md, "Modal outputs"): each mode's deflection at the tip
    mid-chord point (``tip @ mode``) is positive; where it is below
    TIP_SIGN_THRESHOLD of the mode's largest |deflection| over ``field`` (the
    basis at the quadrature points, shape (n_ritz, n_points)), the deflection
    at the first point of largest |deflection| (to within :data:`SIGN_TIE`) is positive
    instead.
    """
    out = np.array(modes, dtype=float)
    w = field.T @ out  # (n_points, n) deflections
    for k in range(out.shape[1]):
        t = float(tip @ out[:, k])
        a = np.abs(w[:, k])
        i = int(np.flatnonzero(a >= (1.0 - SIGN_TIE) * a.max())[0])
        ref = t if abs(t) > TIP_SIGN_THRESHOLD * a[i] else float(w[i, k])
        if ref < 0.0:
            out[:, k] = -out[:, k]
    return out


def refined_config(cfg: SurfaceConfig) -> SurfaceConfig:
    """The configuration with its Ritz bases refined by two terms per direction (terms + 2,
    stress_terms + 2, at most TERMS_MAX), everything else equal: the refinement of the
    convergence estimates and of ``n_modes = "auto"`` (docs/model.md, "Convergence")."""
    from dataclasses import replace

    from .limits import TERMS_MAX

    d = cfg.discretization
    return replace(
        cfg,
        discretization=replace(
            d, terms=min(d.terms + 2, TERMS_MAX), stress_terms=min(d.stress_terms + 2, TERMS_MAX)
        ),
    )


_REFINED: dict[SurfaceConfig, SurfaceMatrices] = {}


def refined_surface(surface: SurfaceMatrices) -> SurfaceMatrices:
    """:func:`build_surface` of :func:`refined_config` (kept for the process: n_modes = "auto"
    and the convergence estimate of the same model share it)."""
    cfg = refined_config(surface.config)
    if cfg not in _REFINED:
        if len(_REFINED) > 8:
            _REFINED.clear()
        _REFINED[cfg] = build_surface(cfg)
    return _REFINED[cfg]


_OMEGA: dict[SurfaceConfig, np.ndarray] = {}


def _cold_omega(cfg: SurfaceConfig) -> np.ndarray:
    """Cold circular frequencies [rad/s] of the Ritz basis of ``cfg``: only M and K (no
    stress functions; the refined basis of :func:`auto_modes`), kept for the process."""
    from .basis import deflection_basis
    from .geometry import Planform
    from .quadrature import default_points, trapezoid_rule
    from .structure import bending_stiffness, mass_matrix, stiffness_matrix

    if cfg not in _OMEGA:
        if len(_OMEGA) > 16:
            _OMEGA.clear()
        mat, pf, d = cfg.material, cfg.planform, cfg.discretization
        planform = Planform.from_config(pf)
        rule = trapezoid_rule(planform, *default_points(d.terms, d.stress_terms))
        phi = deflection_basis(planform, d.terms, rule.x, rule.y)
        h = pf.plate_thickness
        M = mass_matrix(phi, rule, mat.density, h)
        D = bending_stiffness(mat.youngs_modulus, h, mat.poisson_ratio)
        _OMEGA[cfg] = natural_modes(stiffness_matrix(phi, rule, D, mat.poisson_ratio), M)[0]
    return _OMEGA[cfg]


def auto_modes(surface: SurfaceMatrices, rtol: float = AUTO_MODES_RTOL) -> int:
    """``n_modes = "auto"``: the number of leading cold modes whose frequencies change by
    less than ``rtol`` (relative) when the Ritz basis is refined to terms + 2 (at least 1).

    A Ritz frequency converges from above, so the first mode that changes by more than
    ``rtol`` ends the count (a mode the coarse basis misses enters the refined spectrum
    below it and shifts the rest, which fails the test too)."""
    n_ritz = surface.ritz.n
    coarse = natural_modes(surface.ritz.K, surface.ritz.M)[0]
    fine = _cold_omega(refined_config(surface.config))[:n_ritz]
    change = np.abs(coarse - fine[: coarse.size]) / np.abs(fine[: coarse.size])
    bad = np.flatnonzero(~(change < rtol))
    return max(1, int(bad[0]) if bad.size else n_ritz)


def reduce(surface: SurfaceMatrices, n_modes: int | str | None = None) -> ReducedModel:
    """Project on the first ``n_modes`` cold modes (None: from the config; 0 = all;
    ``"auto"``: :func:`auto_modes`), signed by :func:`normalize_mode_signs`, with the
    structural damping of ``[damping] zeta``. Raises :class:`hsvcs.model.limits.RangeError`
    naming n_modes and its range [0, n_ritz]."""
    n = surface.config.discretization.n_modes if n_modes is None else n_modes
    n_ritz = surface.ritz.n
    if n == AUTO:
        n = auto_modes(surface)
    allowed = Range(0, n_ritz, integer=True, why="0 = full Ritz basis; at most terms^2; or 'auto'")
    n = allowed.check("n_modes", n) or n_ritz
    omega, modes = natural_modes(surface.ritz.K, surface.ritz.M, n)
    modes = normalize_mode_signs(modes, surface.ritz.tip, surface.phi.v)
    try:
        zeta = surface.config.damping.ratios(n)
    except ConfigError as exc:
        raise ConfigError(f"{surface.config.name}: {exc}") from None
    damping = 2.0 * zeta * np.abs(omega) if np.any(zeta) else None
    setting = surface.config.discretization.n_modes if n_modes is None else n_modes
    return ReducedModel(surface, modes, omega, surface.ritz.project(modes), damping, setting)


def refined_model(model: ReducedModel) -> ReducedModel:
    """The same model on the refined basis (:func:`refined_config`: terms + 2) with its own
    retained modes: "auto" measures them again, 0 keeps the full (refined) basis, a
    count keeps the same count."""
    setting = model.n_modes_setting
    if setting is None:
        setting = model.n
    return reduce(refined_surface(model.surface), setting)


def load_model(config: str | Path | SurfaceConfig | None = None, **overrides: Any) -> ReducedModel:
    """Load a configuration (path, object or None for the default square plate),
    apply flat overrides (taper, sweep [rad], plate_thickness [m], pivot [m],
    n_modes, terms, stress_terms, piston_order, profile, amplitude, ...), build
    and reduce it."""
    cfg = config if isinstance(config, SurfaceConfig) else load_config(config)
    if overrides:
        cfg = cfg.with_overrides(**overrides)
    return reduce(build_surface(cfg))
