r"""Pitch-plunge typical section with a double-wedge airfoil in piston theory.

A 2-DOF section (per unit span) used to validate the generic p-method of
`hsvcs.analysis.flutter` against a closed form, and for quick studies.

Coordinates and signs (same as the plate, docs/model.md §3, §6)
-----------------------------------------------------------------
Chordwise coordinate y from the leading edge, downstream positive, chord
c = 2 b. Elastic axis (e.a.) at y_e = b (1 + a_h) (Theodorsen's a_h: e.a. a_h b
aft of mid-chord). Plunge h [m] positive DOWN, pitch alpha [rad] nose UP, so
the camber line is z(y, t) = -h - (y - y_e) alpha (z up). Centre of gravity
x_alpha b aft of the e.a.; radius of gyration about the e.a. r_alpha b.

Structure (per unit span)
-------------------------
Mass = [[m, S], [S, I]],  S = m x_alpha b,  I = m r_alpha^2 b^2,
K = diag(k_h, k_alpha) (k_h = m omega_h^2, k_alpha = I omega_alpha^2), no
structural damping. Mass > 0 requires r_alpha^2 > x_alpha^2.

Aerodynamics (docs/model.md §6)
-----------------------------
Upward net pressure dp(y) = -(4 q / (M U)) f(eta) v with the normal wash
v = z_t + U z_y = -(h_t + (y - y_e) alpha_t + U alpha), eta = y / c, and
f = 1 (order 1), f = 1 + k2 M s (2), f = 1 + k2 M s + k3 M^2 s^2 (3),
k2 = (gamma + 1)/2, k3 = (gamma + 1)/4, s = +tau on the front half, -tau on
the rear half. At constant altitude 4 q/(M U) = 2 rho a =: c0 and
4 q / M = c0 U = 2 rho a^2 M =: beta M.

Virtual work dW = int dp dz dy with dz = -dh - (y - y_e) dalpha gives the
generalized forces Q_h = -int dp dy (= -lift) and Q_alpha = -int (y - y_e)
dp dy (nose-up moment about the e.a.). With the chord moments

    F_n(M) = int_0^c f (y - y_e)^n dy = f_front I_n^front + f_rear I_n^rear,
    I_n^front = [(-a_h b)^(n+1) - (-(1 + a_h) b)^(n+1)] / (n + 1),
    I_n^rear  = [((1 - a_h) b)^(n+1) - (-a_h b)^(n+1)] / (n + 1),

(closed form because f is constant on each half chord), moving the forces
to the left-hand side gives Mass q_tt + C_A q_t + (K + K_A) q = 0, q = [h, alpha]:

    C_A = c0 [[F0, F1], [F1, F2]],   K_A = beta M [[0, F0], [0, F1]],

the plate formulas CA_kl = c0 int f phi_k phi_l, KA_kl = (4q/M) int f phi_k
phi_l,y with phi_h = -1, phi_alpha = -(y - y_e). First order:
F0 = 2 b, F1 = -2 a_h b^2, F2 = (2/3) b^3 (1 + 3 a_h^2).

Closed-form stability boundary
------------------------------
det(Mass s^2 + C_A s + K + K_A) = a4 s^4 + a3 s^3 + a2 s^2 + a1 s + a0 with

    a4 = m I - S^2
    a3 = c0 (m F2 + I F0 - 2 S F1)
    a2 = m k_alpha + I k_h + c0^2 (F0 F2 - F1^2) + beta M (m F1 - S F0)
    a1 = c0 (F0 k_alpha + F2 k_h)            (the beta M c0 F0 F1 terms cancel)
    a0 = k_h (k_alpha + beta M F1).

Hurwitz (a4 > 0): stable iff a3 > 0, D2 = a2 a3 - a1 a4 > 0,
D3 = a1 a2 a3 - a0 a3^2 - a1^2 a4 > 0 and a0 > 0. A complex pair crosses the
imaginary axis where D3 = 0 (then s^2 = -a1/a3 solves the quartic, flutter
frequency omega_F = sqrt(a1/a3)); a real root crosses where a0 = 0
(divergence, M_D = -k_alpha / (beta F1), needs the e.a. aft of mid-chord).

With first-order piston theory a1, a3, a4 do not depend on M and a2, a0 are
linear in M, so D3 is LINEAR in M -- not quadratic as often stated: the M^2
term would need a1 or a3 to depend on M, and the M-dependence of a1 cancels
exactly. Writing a2 = a20 + a21 M and a0 = a00 + a01 M:

    M_F = (a1^2 a4 - a1 a3 a20 + a3^2 a00) / (a1 a3 a21 - a3^2 a01).

For second and third order, f depends on M, F_n are polynomials in M and D3
is a polynomial of higher degree; its exact coefficients are formed by
polynomial arithmetic and the first admissible positive real root is taken
(`hurwitz_polynomials`, `closed_form_instability`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any, ClassVar

import numpy as np
from numpy.polynomial import Polynomial as P

from ..model.aero import order_coefficients
from ..model.atmosphere import THESIS_ALTITUDE_M, standard_atmosphere

__all__ = [
    "TypicalSection",
    "ClosedFormResult",
    "characteristic_coefficients",
    "hurwitz_polynomials",
    "closed_form_instability",
    "closed_form_flutter_mach",
    "closed_form_divergence_mach",
    "compare_orders",
    "format_orders",
]


def _finite(
    name: str, v: float, lo: float | None = None, hi: float | None = None, lo_open: bool = False
) -> float:
    x = float(v)
    ok = math.isfinite(x)
    if ok and lo is not None:
        ok = x > lo if lo_open else x >= lo
    if ok and hi is not None:
        ok = x <= hi
    if not ok:
        lo_s = "-inf" if lo is None else f"{lo:g}"
        hi_s = "inf" if hi is None else f"{hi:g}"
        br = "(" if lo_open or lo is None else "["
        raise ValueError(f"{name} = {v!r} is outside the allowed range {br}{lo_s}, {hi_s}]")
    return x


@dataclass(frozen=True)
class TypicalSection:
    """2-DOF pitch-plunge section per unit span, constant altitude (SI).

    b : semichord [m]; m : mass per span [kg/m]; x_alpha : c.g. aft of e.a.
    [semichords]; r_alpha : radius of gyration about e.a. [semichords];
    a_h : e.a. aft of mid-chord [semichords], in [-1, 1]; k_h : plunge
    stiffness [N/m per m span]; k_alpha : pitch stiffness [N m/rad per m
    span] (may be negative: statically unstable, "buckled"); rho_inf [kg/m^3],
    a_inf [m/s] : free stream (fixed; U = M a_inf); tau : double-wedge
    thickness ratio [-]; order : piston theory order 1, 2 or 3; gamma [-].
    """

    b: float
    m: float
    x_alpha: float
    r_alpha: float
    a_h: float
    k_h: float
    k_alpha: float
    rho_inf: float
    a_inf: float
    tau: float = 0.0
    order: int = 1
    gamma: float = 1.4

    def __post_init__(self) -> None:
        _finite("b", self.b, 0.0, lo_open=True)
        _finite("m", self.m, 0.0, lo_open=True)
        _finite("r_alpha", self.r_alpha, 0.0, lo_open=True)
        _finite("x_alpha", self.x_alpha, -abs(self.r_alpha), abs(self.r_alpha))
        if not self.r_alpha**2 > self.x_alpha**2:
            raise ValueError(
                f"x_alpha = {self.x_alpha!r} must satisfy x_alpha^2 < r_alpha^2 = "
                f"{self.r_alpha**2!r} "
                "(positive definite mass matrix)"
            )
        _finite("a_h", self.a_h, -1.0, 1.0)
        _finite("k_h", self.k_h, 0.0, lo_open=True)
        _finite("k_alpha", self.k_alpha)
        _finite("rho_inf", self.rho_inf, 0.0, lo_open=True)
        _finite("a_inf", self.a_inf, 0.0, lo_open=True)
        _finite("tau", self.tau, 0.0, 0.5)
        _finite("gamma", self.gamma, 1.0, lo_open=True)
        if self.order not in (1, 2, 3):
            raise ValueError(
                f"order = {self.order!r} is not an allowed piston theory order (1, 2 or 3)"
            )

    # ---- constructors -------------------------------------------------
    @classmethod
    def from_frequencies(
        cls,
        *,
        b: float,
        mass_ratio: float,
        x_alpha: float,
        r_alpha: float,
        a_h: float,
        omega_h: float,
        omega_alpha: float,
        altitude_m: float = THESIS_ALTITUDE_M,
        tau: float = 0.0,
        order: int = 1,
        gamma: float = 1.4,
    ) -> TypicalSection:
        """Section from uncoupled frequencies omega_h, omega_alpha [rad/s] and
        the mass ratio mu = m / (pi rho_inf b^2) at an ISA altitude [m]."""
        _finite("mass_ratio", mass_ratio, 0.0, lo_open=True)
        _finite("omega_h", omega_h, 0.0, lo_open=True)
        _finite("omega_alpha", omega_alpha, 0.0, lo_open=True)
        _, rho, a, _ = standard_atmosphere(altitude_m)
        m = mass_ratio * math.pi * rho * b**2
        I = m * r_alpha**2 * b**2
        return cls(
            b=b,
            m=m,
            x_alpha=x_alpha,
            r_alpha=r_alpha,
            a_h=a_h,
            k_h=m * omega_h**2,
            k_alpha=I * omega_alpha**2,
            rho_inf=rho,
            a_inf=a,
            tau=tau,
            order=order,
            gamma=gamma,
        )

    @classmethod
    def representative(cls, **overrides) -> TypicalSection:
        """A hypersonic test section at 85,000 ft: b = 1 m, mu = 100,
        x_alpha = 0.2, r_alpha^2 = 0.25, a_h = -0.2 (e.a. at 40 % chord),
        omega_alpha = 2 pi 20 rad/s, omega_h / omega_alpha = 0.5,
        tau = 0.0336 (the thesis airfoil), first order. Keyword overrides go
        to `from_frequencies`. First-order flutter near M = 14."""
        kw: dict[str, Any] = dict(
            b=1.0,
            mass_ratio=100.0,
            x_alpha=0.2,
            r_alpha=0.5,
            a_h=-0.2,
            omega_h=0.5 * 2 * math.pi * 20.0,
            omega_alpha=2 * math.pi * 20.0,
            tau=0.0336,
            order=1,
        )
        kw.update(overrides)
        return cls.from_frequencies(**kw)

    def with_order(self, order: int) -> TypicalSection:
        return replace(self, order=order)

    # ---- structure ----------------------------------------------------
    n_dof: ClassVar[int] = 2  # StateSpaceFamily protocol: q = [h, alpha]

    @property
    def static_unbalance(self) -> float:
        """S = m x_alpha b [kg m / m]."""
        return self.m * self.x_alpha * self.b

    @property
    def inertia(self) -> float:
        """I_alpha = m r_alpha^2 b^2 about the e.a. [kg m^2 / m]."""
        return self.m * self.r_alpha**2 * self.b**2

    @property
    def omega_h(self) -> float:
        """Uncoupled plunge frequency sqrt(k_h / m) [rad/s]."""
        return math.sqrt(self.k_h / self.m)

    @property
    def omega_alpha(self) -> float:
        """Uncoupled pitch frequency sqrt(k_alpha / I) [rad/s] (nan if k_alpha < 0)."""
        return math.sqrt(self.k_alpha / self.inertia) if self.k_alpha >= 0 else math.nan

    @property
    def mass_ratio(self) -> float:
        """mu = m / (pi rho b^2) [-]."""
        return self.m / (math.pi * self.rho_inf * self.b**2)

    def mass_matrix(self) -> np.ndarray:
        S, I = self.static_unbalance, self.inertia
        return np.array([[self.m, S], [S, I]])

    def stiffness_matrix(self) -> np.ndarray:
        return np.diag([self.k_h, self.k_alpha])

    # ---- aerodynamics -------------------------------------------------
    def _order_factors(self) -> tuple[P, P]:
        """f_front(M), f_rear(M) as polynomials in M (coefficients of hsvcs.model.aero)."""
        k0, k1, k2 = order_coefficients(self.order, self.gamma)
        t = self.tau
        return P([k0, k1 * t, k2 * t * t]), P([k0, -k1 * t, k2 * t * t])

    def _half_chord_moments(self) -> tuple[np.ndarray, np.ndarray]:
        """I_n^front, I_n^rear for n = 0, 1, 2 [m^(n+1)]."""
        b, ah = self.b, self.a_h
        y0, ym, y1 = -(1 + ah) * b, -ah * b, (1 - ah) * b  # LE, mid-chord, TE rel. e.a.
        n = np.arange(3)
        front = (ym ** (n + 1) - y0 ** (n + 1)) / (n + 1)
        rear = (y1 ** (n + 1) - ym ** (n + 1)) / (n + 1)
        return front, rear

    def moment_polynomials(self) -> tuple[P, P, P]:
        """F_n(M) = int_0^c f (y - y_e)^n dy, n = 0, 1, 2, as polynomials in M."""
        ff, fr = self._order_factors()
        front, rear = self._half_chord_moments()
        return tuple(ff * front[n] + fr * rear[n] for n in range(3))

    def piston_integrals(self, machs) -> np.ndarray:
        """F_0, F_1, F_2 [m, m^2, m^3] at each Mach: shape (3, nM)."""
        M = np.atleast_1d(np.asarray(machs, dtype=float))
        return np.stack([Fn(M) for Fn in self.moment_polynomials()])

    def aero_matrices(self, machs) -> tuple[np.ndarray, np.ndarray]:
        """C_A [N s/m per m] and K_A [N/m per m] stacks (nM, 2, 2), q = [h, alpha]."""
        M = np.atleast_1d(np.asarray(machs, dtype=float))
        F0, F1, F2 = self.piston_integrals(M)
        c0 = 2.0 * self.rho_inf * self.a_inf
        beta_M = 2.0 * self.rho_inf * self.a_inf**2 * M
        CA = c0 * np.stack([np.stack([F0, F1], -1), np.stack([F1, F2], -1)], -2)
        z = np.zeros_like(M)
        KA = beta_M[:, None, None] * np.stack([np.stack([z, F0], -1), np.stack([z, F1], -1)], -2)
        return CA, KA

    # ---- StateSpaceFamily protocol -------------------------------------
    def state_matrices(self, machs) -> np.ndarray:
        """A(M) (nM, 4, 4) for x = [h, alpha, h_t, alpha_t]."""
        CA, KA = self.aero_matrices(machs)
        Minv = np.linalg.inv(self.mass_matrix())
        nM = CA.shape[0]
        A = np.zeros((nM, 4, 4))
        A[:, :2, 2:] = np.eye(2)
        A[:, 2:, :2] = -Minv @ (self.stiffness_matrix() + KA)
        A[:, 2:, 2:] = -Minv @ CA
        return A

    def no_flow_matrix(self) -> np.ndarray:
        """A without aerodynamics (4, 4)."""
        A = np.zeros((4, 4))
        A[:2, 2:] = np.eye(2)
        A[2:, :2] = -np.linalg.solve(self.mass_matrix(), self.stiffness_matrix())
        return A

    def steady_lift_coefficient(self, mach: float, alpha: float) -> float:
        """C_L = L / (q c) of the rigid section at steady pitch alpha [rad]."""
        F0 = self.piston_integrals(mach)[0, 0]
        q = 0.5 * self.rho_inf * (mach * self.a_inf) ** 2
        lift = 2 * self.rho_inf * self.a_inf**2 * mach * alpha * F0
        return lift / (q * 2 * self.b)


# ---- closed form ------------------------------------------------------------
def _trim(p: P, m_ref: float = 100.0, rtol: float = 1e-11) -> P:
    """Drop coefficients that are round-off of exact cancellations, judged on
    their size at M = m_ref relative to the largest term."""
    c = np.array(p.coef, dtype=float)
    terms = np.abs(c) * m_ref ** np.arange(c.size)
    if terms.max() == 0:
        return P([0.0])
    c[terms <= rtol * terms.max()] = 0.0
    return P(c).trim()


def characteristic_coefficients(section: TypicalSection) -> list[P]:
    """[a0, a1, a2, a3, a4] of det(Mass s^2 + C_A s + K + K_A), each a
    polynomial in M (exact polynomial arithmetic, round-off of cancelling
    terms trimmed)."""
    s = section
    F0, F1, F2 = s.moment_polynomials()
    c0 = 2.0 * s.rho_inf * s.a_inf
    bM = P([0.0, 2.0 * s.rho_inf * s.a_inf**2])
    S, I, m = s.static_unbalance, s.inertia, s.m
    one = P([1.0])
    # entries as polynomials in s: [coef s^0, s^1, s^2], each a polynomial in M
    d11 = [s.k_h * one, c0 * F0, m * one]
    d12 = [bM * F0, c0 * F1, S * one]
    d21 = [0 * one, c0 * F1, S * one]
    d22 = [s.k_alpha + bM * F1, c0 * F2, I * one]

    def conv(u, v):
        out = [0 * one for _ in range(5)]
        for i, ui in enumerate(u):
            for j, vj in enumerate(v):
                out[i + j] = out[i + j] + ui * vj
        return out

    a = [x - y for x, y in zip(conv(d11, d22), conv(d12, d21), strict=False)]
    return [_trim(ai) for ai in a]


def hurwitz_polynomials(section: TypicalSection) -> tuple[P, P]:
    """(D2, D3) Hurwitz determinants as polynomials in M:
    D2 = a2 a3 - a1 a4, D3 = a1 a2 a3 - a0 a3^2 - a1^2 a4."""
    a0, a1, a2, a3, a4 = characteristic_coefficients(section)
    return _trim(a2 * a3 - a1 * a4), _trim(a1 * a2 * a3 - a0 * a3**2 - a1**2 * a4)


@dataclass(frozen=True)
class ClosedFormResult:
    """Closed-form (Routh-Hurwitz) first loss of stability.

    kind : "flutter" | "divergence" | "buckled" | "stable"; mach : critical
    Mach (None unless flutter/divergence); frequency_hz : sqrt(a1/a3)/(2 pi)
    for flutter, 0 for divergence.
    """

    kind: str
    mach: float | None
    frequency_hz: float | None


def _hurwitz_stable(coeffs, D2, D3, M: float) -> bool:
    a = [float(c(M)) for c in coeffs]
    return a[4] > 0 and a[3] > 0 and a[0] > 0 and float(D2(M)) > 0 and float(D3(M)) > 0


def _positive_real_roots(p: P) -> np.ndarray:
    if p.degree() < 1:
        return np.array([])
    r = p.roots()
    r = r[np.abs(r.imag) <= 1e-9 * np.maximum(1.0, np.abs(r))].real
    return np.sort(r[r > 0])


def closed_form_instability(section: TypicalSection, mach_max: float = 1e4) -> ClosedFormResult:
    """First Mach in (0, mach_max] at which the Hurwitz conditions fail.

    Candidates are the positive real roots of D3 (flutter, with
    omega^2 = a1/a3 > 0) and of a0 (divergence); the first one at which the
    section is Hurwitz-stable just below wins. No flow (M -> 0, with
    c0 > 0 still present): k_alpha < 0 or k_h < 0 gives "buckled".
    """
    s = section
    if s.k_alpha <= 0 or s.k_h <= 0:
        return ClosedFormResult("buckled", None, None)
    coeffs = characteristic_coefficients(s)
    D2, D3 = hurwitz_polynomials(s)
    if s.order == 1:
        Mf = _first_order_flutter_mach(coeffs)
        flutter_roots = np.array([Mf]) if Mf is not None else np.array([])
    else:
        flutter_roots = _positive_real_roots(D3)
    cands = [(float(r), "flutter") for r in flutter_roots]
    cands += [(float(r), "divergence") for r in _positive_real_roots(coeffs[0])]
    cands.sort()
    for M, kind in cands:
        if M > mach_max:
            break
        if not _hurwitz_stable(coeffs, D2, D3, M * (1 - 1e-7)):
            continue  # not a stable-to-unstable transition from the stable side
        if kind == "flutter":
            w2 = float(coeffs[1](M) / coeffs[3](M))
            if w2 <= 0:
                continue
            return ClosedFormResult("flutter", M, math.sqrt(w2) / (2 * math.pi))
        return ClosedFormResult("divergence", M, 0.0)
    return ClosedFormResult("stable", None, None)


def _first_order_flutter_mach(coeffs) -> float | None:
    """Explicit root of the linear D3(M) (first-order piston theory)."""
    a0, a1, a2, a3, a4 = (np.pad(c.coef, (0, 2)) for c in coeffs)
    if abs(a1[1]) + abs(a3[1]) + abs(a4[1]) > 0 or a2[2] != 0 or a0[2] != 0:
        raise AssertionError("first-order piston theory: a1, a3, a4 must be Mach-independent")
    A1, A3, A4 = a1[0], a3[0], a4[0]
    num = A1**2 * A4 - A1 * A3 * a2[0] + A3**2 * a0[0]
    den = A1 * A3 * a2[1] - A3**2 * a0[1]
    if den == 0:
        return None
    M = num / den
    return float(M) if M > 0 else None


def closed_form_flutter_mach(section: TypicalSection) -> float:
    """Closed-form flutter Mach (Routh-Hurwitz D3 = 0), any piston order.

    For order 1 this is the explicit M_F of the module docstring. Raises
    ValueError if the first loss of stability is not flutter (divergence
    first, buckled, or stable).
    """
    r = closed_form_instability(section)
    if r.kind != "flutter":
        raise ValueError(
            f"the section does not flutter first: closed-form result is {r.kind!r}"
            + (f" at M = {r.mach:.6g}" if r.mach is not None else "")
        )
    assert r.mach is not None
    return r.mach


def closed_form_divergence_mach(section: TypicalSection) -> float:
    """Mach at which a0 = k_h (k_alpha + beta M F1(M)) first vanishes (inf if never)."""
    r = _positive_real_roots(characteristic_coefficients(section)[0])
    return float(r[0]) if r.size else math.inf


def compare_orders(
    section: TypicalSection, mach_min: float = 1.0, mach_max: float = 100.0, rtol: float = 1e-8
) -> list[dict]:
    """Closed-form and p-method first instability for piston orders 1, 2, 3.

    Rows: order, kind, mach_closed_form, mach_p_method, rel_diff,
    frequency_hz (p-method), M tau at the critical point.
    """
    from .flutter import find_instability

    rows = []
    for order in (1, 2, 3):
        s = section.with_order(order)
        cf = closed_form_instability(s)
        pm = find_instability(s, mach_min, mach_max, rtol=rtol)
        rel = (
            abs(pm.mach - cf.mach) / cf.mach
            if pm.mach is not None and cf.mach is not None
            else math.nan
        )
        rows.append(
            dict(
                order=order,
                kind=pm.kind,
                kind_closed_form=cf.kind,
                mach_closed_form=cf.mach,
                mach_p_method=pm.mach,
                rel_diff=rel,
                frequency_hz=pm.frequency_hz,
                m_tau=None if pm.mach is None else pm.mach * s.tau,
            )
        )
    return rows


def format_orders(rows: list[dict]) -> str:
    """Plain-text table of `compare_orders` rows."""
    f = lambda v, fmt: (
        "-" if v is None or (isinstance(v, float) and math.isnan(v)) else format(v, fmt)
    )
    lines = ["order  kind        M (closed form)  M (p-method)  rel. diff  f [Hz]   M tau"]
    for r in rows:
        lines.append(
            f"{r['order']:>5}  {r['kind']:<10}  {f(r['mach_closed_form'], '15.8f')}  "
            f"{f(r['mach_p_method'], '12.8f')}  {f(r['rel_diff'], '9.2e')}  "
            f"{f(r['frequency_hz'], '7.3f')}  {f(r['m_tau'], '6.3f')}"
        )
    return "\n".join(lines)
