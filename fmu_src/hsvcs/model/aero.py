"""Piston-theory aerodynamics, linearized about the airfoil thickness slope
(docs/model.md §6).

Net upward pressure ``dp = -(4 q / (M U)) f(eta) v`` with the normal wash of
the camber line ``v = w_t + U w_y - h_dot - (y - y_p) alpha_dot - U alpha``
and the order factor ``f = 1 + k1 M s + k2 M^2 s^2`` (s = +tau_w ahead of
mid-chord, -tau_w behind).  Everything that does not depend on the flight
condition is integrated once into :class:`PistonOperators`; a condition then
costs a weighted sum of three stacked arrays.

``[aerodynamics] theory = "local"`` (docs/model.md, "Local piston theory") takes
the same stacked arrays with other weights: first-order piston theory about each
face's edge state (:mod:`hsvcs.model.edgeflow`, shock-expansion at the mean incidence
alpha), so that the net upward perturbation pressure on the front (rear) half is
``-(D w_t + S w_y)`` with ``D = sum rho_e a_e``, ``S = sum rho_e a_e u_e`` over the
upper and lower face, and the steady load is the exact shock-expansion pressure
difference (:func:`local_flow`). The two halves are the powers p = 0, 1 of s:
the front indicator is ``(1 + s / tau_w) / 2``.
"""

from __future__ import annotations

import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from . import edgeflow
from .basis import Field
from .config import THEORIES as _THEORIES
from .limits import MACH_ALPHA_MAX, MACH_MIN, MACH_THICKNESS_MAX, InputError, validity_issues  # noqa: F401 (re-exported)
from .quadrature import QuadratureRule


def order_coefficients(order: int, gamma: float) -> tuple[float, float, float]:
    """(k0, k1, k2) of f = k0 + k1 M s + k2 M^2 s^2 for piston order 1, 2 or 3."""
    if order not in (1, 2, 3):
        raise ValueError(f"piston_order = {order!r} is out of range: allowed 1, 2 or 3")
    k1 = 0.5 * (gamma + 1.0) if order >= 2 else 0.0
    k2 = 0.25 * (gamma + 1.0) if order == 3 else 0.0
    return 1.0, k1, k2


def thickness_slope(eta: np.ndarray, thickness_ratio: float) -> np.ndarray:
    """Upper-surface slope s of the double wedge: +tau_w for eta < 1/2, else -tau_w."""
    return np.where(np.asarray(eta) < 0.5, thickness_ratio, -thickness_ratio)


class PistonTheoryWarning(UserWarning):
    """Flight conditions outside the validity range of piston theory (docs/model.md §10).

    ``outside`` of the ``total`` conditions of one call are outside; ``example`` is the
    first reason, so that a caller (the command line) can sum many warnings into one line.
    """

    def __init__(self, message: str, outside: int = 1, total: int = 1, example: str = ""):
        super().__init__(message)
        self.outside, self.total, self.example = outside, total, example or message


def check_validity(
    mach: float,
    thickness_ratio: float,
    alpha: float = 0.0,
    theory: str = "classical",
    slope: float = 0.0,
) -> list[str]:
    """Messages where piston theory is outside its validity range (empty: valid); no warnings.

    ``theory = "local"``: local piston theory's own limits (:func:`local_validity_issues`;
    a detached shock raises :class:`hsvcs.model.edgeflow.DetachedShockError`)."""
    if theory == "local":
        return list(local_validity_issues(mach, thickness_ratio, alpha, slope).values())
    return list(validity_issues(mach, thickness_ratio, alpha).values())


def warn_validity(
    mach: float,
    thickness_ratio: float,
    alpha: float = 0.0,
    theory: str = "classical",
    slope: float = 0.0,
) -> list[str]:
    """:func:`check_validity`, issued as one :class:`PistonTheoryWarning` when not empty."""
    msgs = check_validity(mach, thickness_ratio, alpha, theory, slope)
    if msgs:
        warnings.warn(PistonTheoryWarning("; ".join(msgs), example=msgs[0]), stacklevel=2)
    return msgs


LOCAL_MACH_MIN = MACH_MIN
"""Local piston theory warns where a face's edge Mach number is below this (the same
criterion as classical piston theory's free-stream Mach, applied to the local flow)."""
LOCAL_PERTURBATION_MAX = 1.0
"""... and where the local perturbation Mach number M_e |w_y| exceeds this (classical
piston theory's M tau_w criterion, with the perturbation slope about the local flow)."""


#: the ``"local_mach_low"`` issue of :func:`local_validity_issues` (the native FMU's C
#: format is generated from it, hsvcs.native.spec)
LOCAL_MACH_LOW_MESSAGE = (
    "local Mach {mach_e:.4g} < {mach_min:g} on the {face} face (mach = {mach:g}, alpha = "
    "{alpha:g} rad): local piston theory is not valid in near-sonic flow"
)


def local_validity_issues(
    mach: float, thickness_ratio: float, alpha: float = 0.0, slope: float = 0.0
) -> dict[str, str]:
    """Where local piston theory is outside its range, as ``{kind: message}`` (empty: valid):
    ``"local_mach_low"`` (an edge Mach below :data:`LOCAL_MACH_MIN`: the local flow is near
    sonic) and ``"local_perturbation"`` (M_e ``slope`` > :data:`LOCAL_PERTURBATION_MAX` on a
    face; ``slope`` = |w_y| of the perturbation, 0 for the linear analyses' infinitesimal
    one). Not a warning but an error: a detached shock
    (:class:`hsvcs.model.edgeflow.DetachedShockError`, the message of
    :func:`hsvcs.model.edgeflow.detachment`), subsonic flow behind a front-face shock
    (:class:`hsvcs.model.edgeflow.SubsonicEdgeError`), free-stream Mach <= 1, and an
    expansion to vacuum (InputError) -- at alpha or at the steady secant's incidence."""
    if not mach > 1.0:
        raise InputError(
            f"mach = {mach!r} is outside the allowed range (1, inf) of local piston theory "
            "(supersonic flow)"
        )
    # the flow of local piston theory itself (its steady secant's incidence included)
    faces = _unit_local_flow(float(mach), 1.0, float(alpha), float(thickness_ratio)).faces
    assert faces is not None
    issues = {}
    low = min(range(4), key=lambda i: faces[i].mach)
    if faces[low].mach < LOCAL_MACH_MIN:
        issues["local_mach_low"] = LOCAL_MACH_LOW_MESSAGE.format(
            mach_e=faces[low].mach,
            mach_min=LOCAL_MACH_MIN,
            face=edgeflow.FACES[low].replace("_", " "),
            mach=mach,
            alpha=alpha,
        )
    high = max(range(4), key=lambda i: faces[i].mach)
    if faces[high].mach * abs(slope) > LOCAL_PERTURBATION_MAX:
        issues["local_perturbation"] = (
            f"local perturbation Mach M_e |w_y| = {faces[high].mach * abs(slope):.4g} > "
            f"{LOCAL_PERTURBATION_MAX:g} on the {edgeflow.FACES[high].replace('_', ' ')} face: "
            "local piston theory loses accuracy"
        )
    return issues


@contextmanager
def summed_piston_warnings(total: int, what: str = "results") -> Iterator[None]:
    """Sum the :class:`PistonTheoryWarning` of every call inside into one warning over
    ``total`` results: calls that issued none had all their results inside the range (so
    several calls of one result each count "1 of 2", not "1 of 1"). Other warnings pass
    through unchanged."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        yield
    piston = [w.message for w in caught if isinstance(w.message, PistonTheoryWarning)]
    for w in caught:
        if not isinstance(w.message, PistonTheoryWarning):
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    if piston:
        outside = sum(m.outside for m in piston)
        example = piston[0].example
        warnings.warn(
            PistonTheoryWarning(
                f"at {outside} of {total} {what} piston theory is outside its validity range, "
                f"e.g. {example} (docs/model.md §10)",
                outside,
                max(total, outside),
                example,
            ),
            stacklevel=3,
        )


LOAD_ROWS = ("lift", "pivot_moment")
"""The last rows of every piston-theory operator, after the n generalized forces."""


class PistonForces(NamedTuple):
    """The piston-theory operators at a flight condition (:meth:`PistonOperators.at`), SI.

    Forces on the test functions (the n coordinates, then :data:`LOAD_ROWS`):
    ``-damping q_t - stiffness q + forcing @ [h_dot + U alpha, alpha_dot]``.
    Leading dimensions, if any, are those of the broadcast flight condition.
    The rows have names: CA, KA, FA on the generalized forces (the CA, KA and
    QA = FA @ [...] of docs/model.md §7), CL, KL, FL on lift and pivot moment.
    """

    damping: np.ndarray  # G_damp (..., n + 2, n)
    stiffness: np.ndarray  # G_stiff (..., n + 2, n)
    forcing: np.ndarray  # G_force (..., n + 2, 2), columns [h_dot + U alpha, alpha_dot]
    # local theory only: the forces per unit alpha input (..., n + 2) [N/rad], the exact
    # steady shock-expansion loads divided by alpha; the forcing's first column is then
    # that of h_dot alone (None: classical, alpha enters as U alpha in the first column)
    alpha_forcing: np.ndarray | None = None

    @property
    def CA(self) -> np.ndarray:
        """Aerodynamic damping of the generalized forces (..., n, n) [N s/m]."""
        return self.damping[..., : -len(LOAD_ROWS), :]

    @property
    def KA(self) -> np.ndarray:
        """Aerodynamic stiffness of the generalized forces (..., n, n) [N/m]."""
        return self.stiffness[..., : -len(LOAD_ROWS), :]

    @property
    def FA(self) -> np.ndarray:
        """Rigid-motion forcing of the generalized forces (..., n, 2) [N s/m, N s]."""
        return self.forcing[..., : -len(LOAD_ROWS), :]

    @property
    def CL(self) -> np.ndarray:
        """Lift and pivot moment per q_t (..., 2, n) [N s/m, N s]."""
        return self.damping[..., -len(LOAD_ROWS) :, :]

    @property
    def KL(self) -> np.ndarray:
        """Lift and pivot moment per q (..., 2, n) [N/m, N]."""
        return self.stiffness[..., -len(LOAD_ROWS) :, :]

    @property
    def FL(self) -> np.ndarray:
        """Lift and pivot moment per rigid wash (..., 2, 2) [N s/m, N s; N s, N s m]."""
        return self.forcing[..., -len(LOAD_ROWS) :, :]


@dataclass(frozen=True)
class PistonOperators:
    """Condition-independent parts, stacked over the power p = 0, 1, 2 of s.

    Test functions T are the n basis functions followed by the lift (1) and
    the pivot-moment (-(y - y_p)) weights (:data:`LOAD_ROWS`), so the first n rows
    are generalized forces (:attr:`modal`) and the last two the loads (:attr:`loads`).

    - ``damping[p]  = integral s^p T phi^T dA``     (n+2, n) [m^2]
    - ``stiffness[p] = integral s^p T phi_y^T dA``  (n+2, n) [m]
    - ``forcing[p]  = integral s^p T [1, y - y_p] dA`` (n+2, 2) [m^2, m^3]
    """

    damping: np.ndarray
    stiffness: np.ndarray
    forcing: np.ndarray

    @classmethod
    def integrate(
        cls, phi: Field, rule: QuadratureRule, thickness_ratio: float, pivot: float
    ) -> PistonOperators:
        s = thickness_slope(rule.eta, thickness_ratio)
        arm = rule.y - pivot
        test = np.vstack([phi.v, np.ones_like(arm), -arm])
        rhs = np.vstack([np.ones_like(arm), arm])
        parts = [
            [(test * (rule.weight * s**p)) @ b.T for p in range(3)] for b in (phi.v, phi.y, rhs)
        ]
        return cls(*(np.stack(ps) for ps in parts))

    @property
    def n(self) -> int:
        """Number of generalized coordinates."""
        return int(self.damping.shape[-1])

    def _rows(self, rows: slice) -> PistonOperators:
        return PistonOperators(
            self.damping[:, rows], self.stiffness[:, rows], self.forcing[:, rows]
        )

    @property
    def modal(self) -> PistonOperators:
        """The rows of the n generalized forces (stacked over p: (3, n, .))."""
        return self._rows(slice(0, self.n))

    @property
    def loads(self) -> PistonOperators:
        """The rows of the lift and the pivot moment (stacked over p: (3, 2, .))."""
        return self._rows(slice(self.n, None))

    def project(self, modes: np.ndarray) -> PistonOperators:
        """The same operators in the coordinates q_ritz = modes @ q_modal."""
        n = modes.shape[0]

        def rows(a: np.ndarray) -> np.ndarray:
            return np.concatenate([np.einsum("ki,pkj->pij", modes, a[:, :n]), a[:, n:]], axis=1)

        return PistonOperators(
            rows(self.damping) @ modes, rows(self.stiffness) @ modes, rows(self.forcing)
        )

    def at(
        self,
        mach: float | np.ndarray,
        q_inf: float | np.ndarray,
        a_inf: float | np.ndarray,
        order: int,
        gamma: float,
    ) -> PistonForces:
        """(G_damp, G_stiff, G_force) at flight conditions, SI, with named rows
        (:class:`PistonForces`: CA, KA, FA, CL, KL, FL).

        Array arguments broadcast; the results then carry their shape in front.
        """
        mach, q_inf, a_inf = np.broadcast_arrays(
            *(np.asarray(v, dtype=float) for v in (mach, q_inf, a_inf))
        )
        k = np.asarray(order_coefficients(order, gamma)) * mach[..., None] ** np.arange(3)
        coef = (4.0 * q_inf / (mach * mach * a_inf))[..., None]  # 4 q / (M U)
        u = (mach * a_inf)[..., None, None]
        return PistonForces(
            np.tensordot(coef * k, self.damping, 1),
            u * np.tensordot(coef * k, self.stiffness, 1),
            np.tensordot(coef * k, self.forcing, 1),
        )

    def local_at(
        self,
        mach: float | np.ndarray,
        q_inf: float | np.ndarray,
        a_inf: float | np.ndarray,
        alpha: float | np.ndarray,
        thickness_ratio: float,
    ) -> PistonForces:
        """The operators of local piston theory (first order, about the edge states of
        :func:`local_flow` at mean incidence ``alpha`` [rad]), with ``alpha_forcing`` the
        exact steady loads per unit alpha. Array arguments broadcast like :meth:`at`."""
        w = local_weights(mach, q_inf, a_inf, alpha, thickness_ratio)  # (..., 3, 3)
        return PistonForces(
            np.tensordot(w[..., 0, :], self.damping, 1),
            np.tensordot(w[..., 1, :], self.stiffness, 1),
            np.tensordot(w[..., 0, :], self.forcing, 1),
            np.tensordot(w[..., 2, :], self.forcing[..., 0], 1),
        )


THEORIES = _THEORIES
"""``[aerodynamics] theory``: classical piston theory about the free stream (order 1-3),
or first-order piston theory about the shock-expansion edge state of each face."""

ALPHA_SECANT_MIN = 1e-4
"""|alpha| [rad] below which the steady secant slope dp(alpha) / alpha of
:func:`local_flow` is taken at this incidence instead (dp is odd in alpha, so the
secant changes by O(alpha^2): about 1e-8 relative here)."""
ALPHA_SECANT_HALVINGS = 40
"""Where the shock-expansion flow does not exist at :data:`ALPHA_SECANT_MIN` although it
does at alpha (a detached shock, or subsonic flow behind it, within 1e-4 rad of the
condition: a thin plate just above Mach 1), the secant is taken at the largest
``ALPHA_SECANT_MIN / 2^k``, k <= this, where it exists, and at |alpha| if that is reached
first (:func:`_secant_faces`; docs/model.md, "Local piston theory")."""


class LocalFlow(NamedTuple):
    """Local piston theory's coefficients at one flight condition (SI), per half of the
    chord (index 0: front, eta < 1/2; 1: rear), summed over the upper and lower face.

    ``damping`` D = rho_e a_e (upper) + rho_e a_e (lower) [Pa s/m]; ``stiffness``
    S = rho_e a_e u_e (upper + lower) [Pa]; ``pressure`` the steady net upward pressure
    p_lower - p_upper [Pa] of shock-expansion theory; ``secant`` = pressure / alpha
    [Pa/rad] (at :data:`ALPHA_SECANT_MIN` when |alpha| is below it, or closer to 0 where
    the flow does not exist there: :func:`_secant_faces`); ``faces`` the four
    edge states (:data:`hsvcs.model.edgeflow.FACES`), None when q_inf = 0.
    """

    damping: tuple[float, float]
    stiffness: tuple[float, float]
    pressure: tuple[float, float]
    secant: tuple[float, float]
    faces: tuple[edgeflow.GasState, ...] | None


def _halves(faces: tuple[edgeflow.GasState, ...]) -> tuple[list[float], list[float], list[float]]:
    """(D, S, p_lower - p_upper) of the front and rear halves from the four face states."""
    uf, ur, lf, lr = faces
    d, s, p = [], [], []
    for up, lo in ((uf, lf), (ur, lr)):
        ra_u, ra_l = up.density * up.speed_of_sound, lo.density * lo.speed_of_sound
        d.append(ra_u + ra_l)
        s.append(ra_u * up.velocity + ra_l * lo.velocity)
        p.append(lo.pressure - up.pressure)
    return d, s, p


_LOCAL_CACHE: dict[tuple[float, float, float, float], LocalFlow] = {}


def _secant_faces(
    mach: float, a_inf: float, alpha: float, tau: float
) -> tuple[float, tuple[edgeflow.GasState, ...]]:
    """The incidence a [rad] of the steady secant for |alpha| < :data:`ALPHA_SECANT_MIN` and
    the face states there (q_inf = 1 Pa): the first of ALPHA_SECANT_MIN / 2^k, k = 0 ..
    :data:`ALPHA_SECANT_HALVINGS`, at which the flow exists, raised to |alpha| once it is
    below (the flow exists there: it does at alpha, and -alpha is its mirror image). The
    secant dp(a) / a tends to the derivative at 0 as O(a^2); near a detached shock or a
    sonic face that term grows, so the smaller a is the more accurate, not the less.
    Raises the edge flow's error at the last a if none exists (alpha = 0 only)."""
    a = ALPHA_SECANT_MIN
    for k in range(ALPHA_SECANT_HALVINGS + 1):
        a = max(a, abs(alpha))  # (native/c/hsvcs_model.c: local_at, the same sequence)
        try:
            return a, edgeflow.face_states(mach, 1.0, a_inf, a, tau)
        except (edgeflow.DetachedShockError, edgeflow.SubsonicEdgeError):
            if a == abs(alpha) or k == ALPHA_SECANT_HALVINGS:
                raise
            a *= 0.5
    raise AssertionError("unreachable")  # pragma: no cover


def _unit_local_flow(mach: float, a_inf: float, alpha: float, tau: float) -> LocalFlow:
    """:func:`local_flow` at q_inf = 1 Pa (everything but the faces scales with q_inf)."""
    key = (mach, a_inf, alpha, tau)
    hit = _LOCAL_CACHE.get(key)
    if hit is not None:
        return hit
    faces = edgeflow.unit_face_states(mach, a_inf, alpha, tau)  # shared with the heating
    d, s, p = _halves(faces)
    if abs(alpha) >= ALPHA_SECANT_MIN:
        sec = [v / alpha for v in p]
    else:
        a_s, small = _secant_faces(mach, a_inf, alpha, tau)
        _, _, p_small = _halves(small)
        sec = [v / a_s for v in p_small]
        p = [v * alpha for v in sec]
    out = LocalFlow((d[0], d[1]), (s[0], s[1]), (p[0], p[1]), (sec[0], sec[1]), tuple(faces))
    if len(_LOCAL_CACHE) > 4096:
        _LOCAL_CACHE.clear()
    _LOCAL_CACHE[key] = out
    return out


def local_flow(
    mach: float, q_inf: float, a_inf: float, alpha: float, thickness_ratio: float
) -> LocalFlow:
    """Local piston theory's coefficients (:class:`LocalFlow`) at Mach ``mach`` (> 1),
    dynamic pressure ``q_inf`` [Pa], speed of sound ``a_inf`` [m/s] and mean incidence
    ``alpha`` [rad] on the double wedge of ``thickness_ratio``; q_inf = 0 gives zeros.
    Raises :class:`hsvcs.model.edgeflow.DetachedShockError` where the shock detaches."""
    if q_inf == 0.0:
        z = (0.0, 0.0)
        return LocalFlow(z, z, z, z, None)
    unit = _unit_local_flow(float(mach), float(a_inf), float(alpha), float(thickness_ratio))

    def scaled(v: tuple[float, float]) -> tuple[float, float]:
        return (q_inf * v[0], q_inf * v[1])

    return LocalFlow(
        scaled(unit.damping),
        scaled(unit.stiffness),
        scaled(unit.pressure),
        scaled(unit.secant),
        None
        if unit.faces is None
        else tuple(
            edgeflow.GasState(f.mach, q_inf * f.pressure, f.temperature) for f in unit.faces
        ),
    )


def halves_to_powers(front: float, rear: float, thickness_ratio: float) -> tuple[float, float]:
    """Weights (w0, w1) of the powers s^0, s^1 that give ``front`` on eta < 1/2 and ``rear``
    behind: the front indicator is (1 + s / tau_w) / 2 (tau_w = 0: one flat face, w1 = 0)."""
    w0 = 0.5 * (front + rear)
    w1 = 0.5 * (front - rear) / thickness_ratio if thickness_ratio > 0.0 else 0.0
    return w0, w1


def local_weights(
    mach: float | np.ndarray,
    q_inf: float | np.ndarray,
    a_inf: float | np.ndarray,
    alpha: float | np.ndarray,
    thickness_ratio: float,
) -> np.ndarray:
    """Weights (..., 3, 3) of the stacked operators' powers p = 0, 1, 2 (last axis) for
    local piston theory: rows D (damping and rigid-rate forcing), S (stiffness) and the
    steady secant (alpha forcing), see :class:`LocalFlow`. Arguments broadcast."""
    arrays = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (mach, q_inf, a_inf, alpha)))
    out = np.zeros((*arrays[0].shape, 3, 3))
    flat = out.reshape(-1, 3, 3)
    for i, (m, q, a, al) in enumerate(zip(*(v.ravel() for v in arrays), strict=True)):
        if q == 0.0:
            continue  # no flow: no aerodynamic force (the p-method's reference)
        lf = local_flow(float(m), float(q), float(a), float(al), thickness_ratio)
        for row, v in enumerate((lf.damping, lf.stiffness, lf.secant)):
            flat[i, row, :2] = halves_to_powers(v[0], v[1], thickness_ratio)
    return out
