"""Inviscid edge flow on the four faces of the symmetric double wedge (docs/model.md §13).

Shock-expansion theory for a calorically perfect gas (gamma = 1.4, R = 287.05
J/(kg K), c_p = gamma R / (gamma - 1)): each front face is inclined at
``theta = atan(tau_w)`` to the chord, so the flow turns by ``theta - alpha`` on
the upper front face and by ``theta + alpha`` on the lower (alpha nose up, as
everywhere in the model). A positive turn is a compression through the weak
oblique shock, a negative one a Prandtl-Meyer expansion. At mid-chord each rear
face expands from its front face's state by ``2 theta``.

The free stream comes from the FMU's inputs: ``T_inf = a_inf^2 / (gamma R)``,
``p_inf = 2 q_inf / (gamma M^2)``, ``rho_inf = p_inf / (R T_inf)``.

Relations: NACA Report 1135 (Ames Research Staff, 1953): the oblique-shock
ratios in terms of ``M sin beta`` with the weak root of the theta-beta-M
relation, the closed-form maximum and sonic deflections, and the Prandtl-Meyer function.
Where the flow does not exist the error is an :class:`EdgeFlowError`: a deflection beyond
the maximum of the weak branch (a detached shock) is a :class:`DetachedShockError`; an
attached shock with subsonic flow behind it (a deflection between
:func:`sonic_deflection` and :func:`max_deflection`) is a :class:`SubsonicEdgeError`:
that flow cannot expand around the mid-chord ridge as a Prandtl-Meyer fan, so
shock-expansion theory has no answer there; an expansion beyond the vacuum's
Prandtl-Meyer angle is a :class:`VacuumExpansionError`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from .limits import InputError

__all__ = [
    "GAMMA",
    "R_AIR",
    "CP_AIR",
    "FACES",
    "EdgeFlowError",
    "DetachedShockError",
    "SubsonicEdgeError",
    "VacuumExpansionError",
    "GasState",
    "free_stream",
    "max_deflection",
    "sonic_deflection",
    "detachment",
    "oblique_shock",
    "prandtl_meyer",
    "inverse_prandtl_meyer",
    "turn",
    "face_states",
    "unit_face_states",
    "at_dynamic_pressure",
]

GAMMA = 1.4
"""Ratio of specific heats of calorically perfect air [-]."""
R_AIR = 287.05
"""Specific gas constant of air [J/(kg K)]."""
CP_AIR = GAMMA * R_AIR / (GAMMA - 1.0)
"""Specific heat at constant pressure [J/(kg K)] (1004.675)."""

#: the messages of :func:`detachment` and :func:`inverse_prandtl_meyer` (the native FMU's
#: C formats are generated from them, hsvcs.native.spec)
DETACHED_MESSAGE = (
    "the shock on the {face} front face detaches: a flow deflection of {deflection_deg:.4g} "
    "deg at Mach {mach:.4g} exceeds the attached-shock maximum {max_deg:.4g} deg "
    "(thickness_ratio and |alpha| too large for this Mach number)"
)
VACUUM_MESSAGE = (
    "Prandtl-Meyer angle {nu_deg:.4g} deg is outside [0, {max_deg:.4g}) deg: the expansion "
    "reaches vacuum"
)
#: the message of :class:`SubsonicEdgeError` (:func:`face_states`; C format generated too)
SUBSONIC_MESSAGE = (
    "the flow behind the shock on the {face} front face is subsonic (local Mach "
    "{mach_e:.4g}): a flow deflection of {deflection_deg:.4g} deg (atan(thickness_ratio) "
    "{sign} alpha, thickness_ratio = {thickness_ratio:.4g}, alpha = {alpha:.4g} rad) at Mach "
    "{mach:.4g} exceeds the sonic limit {sonic_deg:.4g} deg: subsonic flow cannot expand "
    "around the mid-chord ridge, so shock-expansion theory does not apply "
    "(thickness_ratio and |alpha| too large for this Mach number)"
)

FACES = ("upper_front", "upper_rear", "lower_front", "lower_rear")
"""The four faces of the double wedge, in the order of :func:`face_states`."""


class EdgeFlowError(InputError):
    """The shock-expansion edge flow does not exist at the flight condition (the base of
    the three errors below: catch it to locate any of them, e.g. by trajectory row)."""


class DetachedShockError(EdgeFlowError):
    """The flow deflection on a compression face exceeds the attached-shock maximum."""


class SubsonicEdgeError(EdgeFlowError):
    """The shock on a front face is attached but the flow behind it is subsonic (the
    deflection exceeds :func:`sonic_deflection`)."""


class VacuumExpansionError(EdgeFlowError):
    """A Prandtl-Meyer expansion reaches vacuum (:data:`VACUUM_MESSAGE`)."""


@dataclass(frozen=True)
class GasState:
    """A uniform flow state of calorically perfect air (SI).

    mach [-], pressure [Pa], temperature [K]; density [kg/m^3] and velocity [m/s]
    follow from the perfect-gas law and ``u = M sqrt(gamma R T)``.
    """

    mach: float
    pressure: float
    temperature: float

    @property
    def density(self) -> float:
        """rho = p / (R T) [kg/m^3]."""
        return self.pressure / (R_AIR * self.temperature)

    @property
    def speed_of_sound(self) -> float:
        """a = sqrt(gamma R T) [m/s]."""
        return math.sqrt(GAMMA * R_AIR * self.temperature)

    @property
    def velocity(self) -> float:
        """u = M a [m/s]."""
        return self.mach * self.speed_of_sound


def _brentq(f: Callable[[float], float], lo: float, hi: float, xtol: float, rtol: float) -> float:
    """scipy's brentq, imported only when a Newton iteration here falls back to it.

    The FMU imports this module with every configuration, and importing scipy.optimize
    loads scipy.fft's ``_uarray`` extension, whose objects the interpreter reads after
    freeing them when an embedding host finalizes Python at exit (valgrind, in
    tests/test_pythonfmu_robustness.py's unload test): kept off the FMU's common path."""
    import scipy.optimize

    return float(scipy.optimize.brentq(f, lo, hi, xtol=xtol, rtol=rtol))


def free_stream(mach: float, q_inf: float, a_inf: float) -> GasState:
    """The free stream from the FMU's inputs: Mach [-], q_inf [Pa], a_inf [m/s].

    ``T_inf = a_inf^2 / (gamma R)``, ``p_inf = 2 q_inf / (gamma M^2)``.
    """
    if not (mach > 1.0 and a_inf > 0.0 and q_inf >= 0.0):
        raise InputError(
            f"free stream needs mach > 1, a_inf > 0 m/s and q_inf >= 0 Pa "
            f"(got mach = {mach!r}, a_inf = {a_inf!r}, q_inf = {q_inf!r})"
        )
    return GasState(
        float(mach), 2.0 * q_inf / (GAMMA * mach * mach), a_inf * a_inf / (GAMMA * R_AIR)
    )


def _deflection(mach: float, beta: float, gamma: float = GAMMA) -> float:
    """Flow deflection [rad] behind an oblique shock of angle beta [rad]
    (theta-beta-M relation)."""
    m2 = (mach * math.sin(beta)) ** 2
    return math.atan2(
        2.0 * (m2 - 1.0), math.tan(beta) * (mach * mach * (gamma + math.cos(2 * beta)) + 2.0)
    )


def _deflection_slope(mach: float, beta: float, gamma: float = GAMMA) -> tuple[float, float]:
    """(theta, d theta / d beta) of :func:`_deflection` [rad, -]."""
    m2 = mach * mach
    s, c = math.sin(beta), math.cos(beta)
    t, c2 = s / c, c * c - s * s
    num = 2.0 * (m2 * s * s - 1.0)
    g = m2 * (gamma + c2) + 2.0
    den = t * g
    dnum = 4.0 * m2 * s * c
    dden = g / (c * c) - 4.0 * m2 * t * s * c
    return math.atan2(num, den), (dnum * den - num * dden) / (num * num + den * den)


def _weak_shock_angle(mach: float, deflection: float, lo: float, hi: float, gamma: float) -> float:
    """The weak root beta [rad] in [lo, hi] = [mu, beta_max] of theta(beta) = deflection:
    Newton's method on :func:`_deflection`, bracketed by [lo, hi], from the trigonometric
    (closed-form) weak root of the cubic in tan(beta) that the theta-beta-M relation is,
    which alone loses digits to cancellation at small deflections; brentq if Newton does
    not converge."""
    m2, t = mach * mach, math.tan(deflection)
    a = 1.0 + 0.5 * (gamma - 1.0) * m2
    lam2 = (m2 - 1.0) ** 2 - 3.0 * a * (1.0 + 0.5 * (gamma + 1.0) * m2) * t * t
    beta = 0.5 * (lo + hi)
    if lam2 > 0.0:
        lam = math.sqrt(lam2)
        chi = ((m2 - 1.0) ** 3 - 9.0 * a * (a + 0.25 * (gamma + 1.0) * m2 * m2) * t * t) / lam**3
        chi = min(1.0, max(-1.0, chi))
        tb = (m2 - 1.0 + 2.0 * lam * math.cos((4.0 * math.pi + math.acos(chi)) / 3.0)) / (
            3.0 * a * t
        )
        if tb > 0.0:
            beta = min(hi, max(lo, math.atan(tb)))
    for _ in range(30):
        theta, slope = _deflection_slope(mach, beta, gamma)
        if theta < deflection:
            lo = beta
        else:
            hi = beta
        step = (theta - deflection) / slope if slope > 0.0 else math.inf
        new = beta - step
        if not lo <= new <= hi:  # outside the bracket: bisect
            new = 0.5 * (lo + hi)
        elif abs(step) <= 1e-12 * beta:  # quadratic convergence: new is at rounding level
            return new
        beta = new
    return float(
        _brentq(lambda b: _deflection(mach, b, gamma) - deflection, lo, hi, xtol=1e-15, rtol=1e-15)
    )


def _beta_max(mach: float, gamma: float = GAMMA) -> float:
    """Shock angle [rad] of the maximum deflection (where d theta / d beta = 0)."""
    m2 = mach * mach
    s2 = (
        (gamma + 1) * m2
        - 4
        + math.sqrt((gamma + 1) * ((gamma + 1) * m2 * m2 + 8 * (gamma - 1) * m2 + 16))
    ) / (4 * gamma * m2)
    return math.asin(math.sqrt(min(1.0, s2)))


def max_deflection(mach: float, gamma: float = GAMMA) -> float:
    """Largest deflection [rad] with an attached oblique shock at Mach ``mach`` (> 1)."""
    return _deflection(mach, _beta_max(mach, gamma), gamma)


def _beta_sonic(mach: float, gamma: float = GAMMA) -> float:
    """Shock angle [rad] behind which the weak-branch flow is sonic (M2 = 1; NACA 1135's
    closed form of sin^2 beta, no iteration)."""
    m2 = mach * mach
    s2 = (
        (gamma + 1) * m2
        - (3 - gamma)
        + math.sqrt((gamma + 1) * ((gamma + 1) * m2 * m2 - 2 * (3 - gamma) * m2 + gamma + 9))
    ) / (4 * gamma * m2)
    return math.asin(math.sqrt(min(1.0, s2)))


def sonic_deflection(mach: float, gamma: float = GAMMA) -> float:
    """Largest deflection [rad] with supersonic flow behind the weak oblique shock at Mach
    ``mach`` (> 1): the sonic deflection, just below :func:`max_deflection`."""
    return _deflection(mach, _beta_sonic(mach, gamma), gamma)


def oblique_shock(
    mach: float, deflection: float, gamma: float = GAMMA
) -> tuple[float, float, float, float]:
    """Weak oblique shock turning a flow of Mach ``mach`` by ``deflection`` [rad] (>= 0).

    Returns (beta [rad], p2/p1, T2/T1, M2). Raises :class:`DetachedShockError` when
    ``deflection`` exceeds :func:`max_deflection`.
    """
    if deflection < 0.0:
        raise ValueError(f"deflection = {deflection!r} rad must be >= 0 for a shock")
    mu = math.asin(1.0 / mach)
    if deflection == 0.0:
        return mu, 1.0, 1.0, mach
    bmax = _beta_max(mach, gamma)
    dmax = _deflection(mach, bmax, gamma)
    if deflection > dmax:
        raise DetachedShockError(
            f"the shock detaches: a flow deflection of {math.degrees(deflection):.4g} deg at "
            f"Mach {mach:.4g} exceeds the attached-shock maximum {math.degrees(dmax):.4g} deg "
            "(thickness_ratio and |alpha| too large for this Mach number)"
        )
    beta = _weak_shock_angle(mach, deflection, mu, bmax, gamma)
    mn2 = (mach * math.sin(beta)) ** 2
    p = 1.0 + 2.0 * gamma / (gamma + 1.0) * (mn2 - 1.0)
    rho = (gamma + 1.0) * mn2 / ((gamma - 1.0) * mn2 + 2.0)
    m2n2 = (1.0 + 0.5 * (gamma - 1.0) * mn2) / (gamma * mn2 - 0.5 * (gamma - 1.0))
    m2 = math.sqrt(m2n2) / math.sin(beta - deflection)
    return beta, p, p / rho, m2


def prandtl_meyer(mach: float, gamma: float = GAMMA) -> float:
    """Prandtl-Meyer function nu(M) [rad] for M >= 1 (NACA 1135)."""
    g = math.sqrt((gamma + 1.0) / (gamma - 1.0))
    b = math.sqrt(mach * mach - 1.0)
    return g * math.atan(b / g) - math.atan(b)


def inverse_prandtl_meyer(nu: float, gamma: float = GAMMA) -> float:
    """Mach number [-] with Prandtl-Meyer function ``nu`` [rad], 0 <= nu < nu_max."""
    nu_max = 0.5 * math.pi * (math.sqrt((gamma + 1.0) / (gamma - 1.0)) - 1.0)
    if not 0.0 <= nu < nu_max:
        raise VacuumExpansionError(
            VACUUM_MESSAGE.format(nu_deg=math.degrees(nu), max_deg=math.degrees(nu_max))
        )
    if nu == 0.0:
        return 1.0
    # Newton's method on nu(M) - nu from I. M. Hall's rational approximation (Aeronaut.
    # J. 79, 1975; 0.05 % for gamma = 1.4), bracketed by [1, hi]; brentq if it does not
    # converge
    y = (nu / nu_max) ** (2.0 / 3.0)
    lo, hi = 1.0, math.inf
    mach = (1.0 + y * (1.3604 + y * (0.0962 - 0.5127 * y))) / (1.0 - y * (0.6722 + 0.3278 * y))
    if not mach > 1.0:
        mach = 2.0
    for _ in range(30):
        b = math.sqrt(mach * mach - 1.0)
        f = prandtl_meyer(mach, gamma) - nu
        if f < 0.0:
            lo = mach
        else:
            hi = mach
        step = f * mach * (1.0 + 0.5 * (gamma - 1.0) * mach * mach) / b
        new = mach - step
        if not lo < new < hi:  # outside the bracket: bisect (double while unbounded)
            new = 2.0 * lo if hi == math.inf else 0.5 * (lo + hi)
        elif abs(step) <= 1e-12 * mach:  # quadratic convergence: new is at rounding level
            return new
        mach = new
    if hi == math.inf:
        hi = 2.0 * lo
        while prandtl_meyer(hi, gamma) < nu:
            hi *= 2.0
    return float(_brentq(lambda m: prandtl_meyer(m, gamma) - nu, lo, hi, xtol=1e-14, rtol=1e-15))


def turn(state: GasState, deflection: float, gamma: float = GAMMA) -> GasState:
    """The state after turning ``state`` by ``deflection`` [rad]: positive = into the
    flow (weak oblique shock), negative = away from it (isentropic Prandtl-Meyer)."""
    M = state.mach
    if deflection >= 0.0:
        _, p, T, M2 = oblique_shock(M, deflection, gamma)
        return GasState(M2, state.pressure * p, state.temperature * T)
    M2 = inverse_prandtl_meyer(prandtl_meyer(M, gamma) - deflection, gamma)
    t_ratio = (1.0 + 0.5 * (gamma - 1.0) * M * M) / (1.0 + 0.5 * (gamma - 1.0) * M2 * M2)
    return GasState(
        M2, state.pressure * t_ratio ** (gamma / (gamma - 1.0)), state.temperature * t_ratio
    )


def detachment(
    mach: float, alpha: float, thickness_ratio: float, gamma: float = GAMMA
) -> str | None:
    """Why the shock on a front face of the double wedge detaches at Mach ``mach`` (> 1)
    and pitch ``alpha`` [rad], or None: the larger front-face deflection
    ``atan(thickness_ratio) + |alpha|`` exceeds :func:`max_deflection` (closed form, cheap)."""
    turn_ = math.atan(thickness_ratio) + abs(alpha)
    dmax = max_deflection(mach, gamma)
    if turn_ <= dmax:
        return None
    return DETACHED_MESSAGE.format(
        face="lower" if alpha >= 0 else "upper",
        deflection_deg=math.degrees(turn_),
        mach=mach,
        max_deg=math.degrees(dmax),
    )


def face_states(
    mach: float, q_inf: float, a_inf: float, alpha: float, thickness_ratio: float
) -> tuple[GasState, GasState, GasState, GasState]:
    """Edge states of the faces :data:`FACES` (upper front, upper rear, lower front,
    lower rear) of the double wedge of ``thickness_ratio`` at pitch ``alpha`` [rad],
    nose up, in the free stream of :func:`free_stream`. Raises :class:`DetachedShockError`
    or :class:`SubsonicEdgeError` where a front face's shock-expansion flow does not exist,
    :class:`VacuumExpansionError` where a rear face expands to vacuum (all
    :class:`EdgeFlowError`)."""
    inf = free_stream(mach, q_inf, a_inf)
    why = detachment(mach, alpha, thickness_ratio)
    if why is not None:
        raise DetachedShockError(why)
    theta = math.atan(thickness_ratio)
    uf = turn(inf, theta - alpha)
    lf = turn(inf, theta + alpha)
    for face, state, deflection in (("upper", uf, theta - alpha), ("lower", lf, theta + alpha)):
        if state.mach < 1.0:  # (native/c/edgeflow.c: EDGE_SUBSONIC, the same order)
            raise SubsonicEdgeError(
                SUBSONIC_MESSAGE.format(
                    face=face,
                    mach_e=state.mach,
                    deflection_deg=math.degrees(deflection),
                    sign="-" if face == "upper" else "+",
                    thickness_ratio=thickness_ratio,
                    alpha=alpha,
                    mach=mach,
                    sonic_deg=math.degrees(sonic_deflection(mach)),
                )
            )
    return uf, turn(uf, -2.0 * theta), lf, turn(lf, -2.0 * theta)


_UNIT_FACES: dict[tuple[float, float, float, float], tuple[GasState, ...]] = {}
UNIT_FACES_CACHE_SIZE = 4096
"""Conditions :func:`unit_face_states` keeps (cleared when full)."""


def unit_face_states(
    mach: float, a_inf: float, alpha: float, thickness_ratio: float
) -> tuple[GasState, ...]:
    """:func:`face_states` at q_inf = 1 Pa, cached per (mach, a_inf, alpha, thickness_ratio):
    the one edge-flow evaluation per flight condition that local piston theory
    (:mod:`hsvcs.model.aero`) and the heating (:mod:`hsvcs.model.heating`) share. The
    edge Mach numbers and temperatures do not depend on q_inf and the pressures are
    proportional to it (:func:`at_dynamic_pressure`). Errors are raised, not cached."""
    key = (float(mach), float(a_inf), float(alpha), float(thickness_ratio))
    hit = _UNIT_FACES.get(key)
    if hit is None:
        hit = face_states(key[0], 1.0, key[1], key[2], key[3])
        if len(_UNIT_FACES) >= UNIT_FACES_CACHE_SIZE:
            _UNIT_FACES.clear()
        _UNIT_FACES[key] = hit
    return hit


def at_dynamic_pressure(states: tuple[GasState, ...], q_inf: float) -> tuple[GasState, ...]:
    """The edge states of :func:`unit_face_states` at dynamic pressure ``q_inf`` [Pa]: the
    pressures times q_inf (so the densities), Mach numbers and temperatures unchanged."""
    if not q_inf >= 0.0:
        raise InputError(f"q_inf = {q_inf!r} Pa is outside the allowed range [0, inf)")
    return tuple(GasState(s.mach, s.pressure * q_inf, s.temperature) for s in states)
