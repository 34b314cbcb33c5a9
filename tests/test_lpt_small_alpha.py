"""Issue 19's small-alpha edge case of local piston theory, and the subsonic edge flow behind it.

For |alpha| < ALPHA_SECANT_MIN = 1e-4 rad the steady secant dp(alpha) / alpha is taken at
a small incidence instead of alpha (0 / 0 at alpha = 0). A condition attached at alpha but
not at 1e-4 rad used to be an internal error (Python) or the detachment error (C). Two
regimes lie there (docs/model.md, "Local piston theory"):

- a front face with *subsonic* flow behind its attached shock (a deflection between the
  sonic one and the maximum): that flow cannot expand around the mid-chord ridge, so
  shock-expansion theory, and local piston theory about it, have no answer -- a clear
  error (hsvcs.model.edgeflow.SubsonicEdgeError, the same message in C). Within 1e-4 rad
  of detachment every thickness_ratio the configurations allow (< 0.5) is in this regime,
  except just above Mach 1: for Mach up to 2.23, where a plate of thickness_ratio < 0.5 can
  detach near alpha = 0, the band between the sonic and the maximum deflection is wider
  than 1e-4 rad (checked below with the NACA 1135 relations, written here independently;
  above Mach 5.4 the band is narrower, but there only a large |alpha| detaches);
- a thin plate just above Mach 1, where the sonic band is narrower than 1e-4 rad: the
  flow exists at alpha, and the secant is taken at the largest 1e-4 / 2^k where it exists
  (the secant tends to the derivative at 0 as O(a^2), so a smaller a is the more accurate).
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import brentq

from hsvcs.analysis.heating_history import heating_history, python_advance
from hsvcs.build import data_dir
from hsvcs.cli.runtime import runtime_library
from hsvcs.fmu.compiled import CompiledThermal
from hsvcs.fmu.slave import Status
from hsvcs.model import aero as A
from hsvcs.model import edgeflow as E
from hsvcs.model.config import load_config
from hsvcs.model.coupling import ThermalCoupling
from hsvcs.model.limits import InputError
from hsvcs.model.system import load_model
from test_compiled_runtime import (  # the same runtime build and helpers
    _not_forced,  # noqa: F401 (autouse fixture)
    core,
)
from tolerance import EPS, rounding

LOCAL = {"aero_theory": "local"}
TAU = 0.0336  # the shipped square plate's thickness_ratio


def _mach_at_max_deflection(theta: float) -> float:
    """The Mach number whose attached-shock maximum deflection is ``theta`` [rad]."""
    return brentq(lambda m: E.max_deflection(m) - theta, 1.0 + 1e-12, 5.0, xtol=1e-15, rtol=1e-15)


def _band(tau: float) -> tuple[float, float]:
    """The Mach numbers between which the double wedge of ``tau`` is attached at alpha = 0
    but detached at alpha = ALPHA_SECANT_MIN."""
    th = math.atan(tau)
    return _mach_at_max_deflection(th), _mach_at_max_deflection(th + A.ALPHA_SECANT_MIN)


# NACA Report 1135 (gamma = 1.4), written here independently of hsvcs.model.edgeflow
G = 1.4


def _naca_theta(mach: float, beta: float) -> float:
    """tan(theta) = 2 cot(beta) (M^2 sin^2 beta - 1) / (M^2 (gamma + cos 2 beta) + 2)."""
    return math.atan(
        2.0
        / math.tan(beta)
        * (mach**2 * math.sin(beta) ** 2 - 1.0)
        / (mach**2 * (G + math.cos(2.0 * beta)) + 2.0)
    )


def _naca_m2(mach: float, beta: float) -> float:
    """The Mach number behind the oblique shock of angle beta: the normal-shock relation of
    M sin(beta), over sin(beta - theta)."""
    mn1 = (mach * math.sin(beta)) ** 2
    mn2 = math.sqrt((1.0 + 0.5 * (G - 1.0) * mn1) / (G * mn1 - 0.5 * (G - 1.0)))
    return mn2 / math.sin(beta - _naca_theta(mach, beta))


def _naca_beta_max(mach: float) -> float:
    """sin^2 beta_max = [(gamma + 1) M^2 / 4 - 1 + sqrt((gamma + 1)
    ((gamma + 1) M^4 / 16 + (gamma - 1) M^2 / 2 + 1))] / (gamma M^2)."""
    m2 = mach * mach
    root = math.sqrt((G + 1.0) * ((G + 1.0) * m2 * m2 / 16.0 + (G - 1.0) * m2 / 2.0 + 1.0))
    return math.asin(math.sqrt(((G + 1.0) * m2 / 4.0 - 1.0 + root) / (G * m2)))


def _naca_sonic(mach: float) -> tuple[float, float]:
    """(beta, theta) [rad] of M2 = 1 on the weak branch (a root in (mu, beta_max)) and the
    bound of theta's error: the root's (brentq's xtol + rtol beta, plus M2's rounding over
    its slope) times theta's slope, plus theta's rounding; the slopes by central
    differences (a bound's factor, not a compared value)."""
    mu, bmax = math.asin(1.0 / mach), _naca_beta_max(mach)
    beta = brentq(lambda b: _naca_m2(mach, b) - 1.0, mu + 1e-12, bmax, xtol=1e-15, rtol=4 * EPS)
    d = 1e-7
    dm = abs(_naca_m2(mach, beta + d) - _naca_m2(mach, beta - d)) / (2 * d)
    dt = abs(_naca_theta(mach, beta + d) - _naca_theta(mach, beta - d)) / (2 * d)
    theta = _naca_theta(mach, beta)
    err_beta = 1e-15 + 4 * EPS * beta + rounding(50) / dm
    return theta, 2.0 * dt * err_beta + rounding(50) * theta


def test_within_1e_4_of_detachment_the_flow_behind_the_shock_is_subsonic():
    """NACA 1135: for every deflection up to atan(0.5) (the configurations' thickness
    ratios) that is within 1e-4 rad of the maximum, away from Mach 1, the weak-shock Mach
    number behind it is below 1: the band between the sonic and the maximum deflection is
    wider than 1e-4 rad for Mach 1.05 .. 2.23. The code's max_deflection and
    sonic_deflection are these closed forms' values."""
    top = _mach_at_max_deflection(math.atan(0.5) + A.ALPHA_SECANT_MIN)
    assert 2.2 < top < 2.25  # docs/model.md: "for Mach up to 2.23"
    for mach in np.linspace(1.05, top, 200):
        mach = float(mach)
        tmax = _naca_theta(mach, _naca_beta_max(mach))
        tson, err = _naca_sonic(mach)
        assert tmax - tson > A.ALPHA_SECANT_MIN, mach
        assert abs(E.max_deflection(mach) - tmax) <= rounding(100) * tmax, mach
        assert abs(E.sonic_deflection(mach) - tson) <= err + rounding(100) * tson, mach
    # the band narrows with Mach (docs/model.md: 8.7e-6 rad at Mach 10)
    for mach, wider in ((1.01, False), (1.12, True), (3.0, True), (5.0, True), (5.5, False)):
        band = _naca_theta(mach, _naca_beta_max(mach)) - _naca_sonic(mach)[0]
        assert (band > A.ALPHA_SECANT_MIN) == wider, (mach, band)
    band10 = _naca_theta(10.0, _naca_beta_max(10.0)) - _naca_sonic(10.0)[0]
    assert 8.6e-6 < band10 < 8.8e-6


def _number_after(text: str, label: str) -> float:
    """The number printed after ``label`` in ``text``."""
    m = re.search(re.escape(label) + r"(-?[0-9.]+(?:e[-+]?[0-9]+)?)", text)
    assert m is not None, (label, text)
    return float(m.group(1))


#: the relative resolution of a number printed with 4 significant digits (%.4g)
G4 = 5e-4


@pytest.mark.parametrize("alpha", [0.0, 2e-5])
def test_a_subsonic_edge_flow_is_a_clear_error(alpha):
    lo, hi = _band(TAU)
    mach = 0.5 * (lo + hi)
    assert E.detachment(mach, alpha, TAU) is None  # attached at alpha
    m_upper = E.oblique_shock(mach, math.atan(TAU) - alpha)[3]  # NACA 1135: subsonic behind
    assert m_upper < 1.0
    with pytest.raises(E.SubsonicEdgeError) as exc:
        A.local_flow(mach, 1.0e3, 300.0, alpha, TAU)
    why = str(exc.value)
    assert "upper front face is subsonic" in why and f"local Mach {m_upper:.4g}" in why
    # the parameters' values and the allowed range: the deflection atan(tau) - alpha
    # beyond the sonic deflection (NACA 1135, above)
    assert "(atan(thickness_ratio) - alpha, " in why
    assert _number_after(why, "thickness_ratio = ") == pytest.approx(TAU, rel=G4)
    assert _number_after(why, "alpha = ") == pytest.approx(alpha, rel=G4, abs=0.0)
    turn = math.degrees(math.atan(TAU) - alpha)
    assert _number_after(why, "a flow deflection of ") == pytest.approx(turn, rel=G4)
    sonic = math.degrees(_naca_sonic(mach)[0])
    assert _number_after(why, "the sonic limit ") == pytest.approx(sonic, rel=G4)
    assert sonic < turn < math.degrees(_naca_theta(mach, _naca_beta_max(mach)))
    with pytest.raises(E.SubsonicEdgeError) as exc2:  # the heating's edge flow: the same
        E.face_states(mach, 1.0e3, 300.0, alpha, TAU)
    assert str(exc2.value) == why


@pytest.fixture(scope="module")
def thermal_lib(runtime):
    """The compiled runtime of ``hsvcs heating`` (hsvcs.cli.runtime): the session's build."""
    rt, why = runtime_library()
    assert rt is not None, why
    assert rt.path == runtime  # not a second build
    return rt


@pytest.mark.parametrize(
    ("theta", "mach", "alpha", "kind", "text"),
    [
        (0.2045, 1.5, 0.0, E.SubsonicEdgeError, "upper front face is subsonic"),
        (0.2120, 1.5, 0.0, E.DetachedShockError, "detaches"),
        (math.atan(TAU), 30.0, 0.2, E.VacuumExpansionError, "reaches vacuum"),
    ],
)
def test_every_edge_flow_error_is_located_by_trajectory_row(
    thermal_lib, theta, mach, alpha, kind, text
):
    """heating_history names the rows of any EdgeFlowError (R1 U3: a subsonic edge flow
    was not located), on the Python and the compiled thermal step alike. NACA 1135: at
    Mach 1.5 the sonic deflection is 0.2041 rad and the maximum 0.2114 rad."""
    assert issubclass(kind, E.EdgeFlowError)
    tau = math.tan(theta)
    cfg = load_config("square").with_overrides(theory="local", thickness_ratio=tau)
    cp = ThermalCoupling.of(load_model(cfg, n_modes=4), n_cells=20)
    with pytest.raises(kind):
        E.face_states(mach, 1.0e3, 300.0, alpha, tau)
    # a span at a condition with an edge flow, a jump (a zero span: no step) to
    # (mach, alpha), a span there
    t = np.array([0.0, 1.0, 1.0, 2.0])
    good = 3.0 if mach < 3.0 else mach
    m = np.array([good, good, mach, mach])
    h, al = np.full(4, 2.0e4), np.array([0.0, 0.0, alpha, alpha])
    msgs = []
    for adv in (None, CompiledThermal(thermal_lib, cp, python_advance(cp))):
        with pytest.raises(InputError) as exc:
            heating_history(cp, t, m, h, al, flutter=False, advance=adv)
        msgs.append(str(exc.value))
    assert msgs[0] == msgs[1], msgs
    assert msgs[0].startswith("trajectory between rows 3 and 4: ") and text in msgs[0], msgs


@pytest.mark.parametrize("heating", [{}, {"heating": "aerodynamic", "thermal_step": 1e-3}])
def test_a_subsonic_edge_flow_mid_run_is_the_same_error_on_both_paths(runtime, heating):
    """The pythonfmu FMU on its compiled path (the native FMU's C: hsvcs_model.c's
    local_error and the heating's field update) and on its Python path: fmi2Error with
    edgeflow's message, the state kept."""
    lo, hi = _band(TAU)
    mach = 0.5 * (lo + hi)
    msgs = []
    for rt in (runtime, None):
        c = core(rt, {**LOCAL, **heating})
        assert c.initialize() != Status.ERROR
        assert c.loaded.model.config.airfoil.thickness_ratio == TAU  # type: ignore[union-attr]
        assert (c.loaded.compiled is not None) == (rt is not None)  # type: ignore[union-attr]
        assert c.step(0.0, 1e-3) != Status.ERROR
        x0, t0 = c.x.copy(), c.time
        c._log.take()  # type: ignore[attr-defined]
        c.set_inputs([c.input_index["mach"], c.input_index["alpha"]], [mach, 0.0])
        assert c.step(t0, 1e-3) == Status.ERROR
        assert np.array_equal(c.x, x0) and c.time == t0
        msgs.append([m for s, m in c._log.take() if s == Status.ERROR])  # type: ignore[attr-defined]
    assert msgs[0] == msgs[1] and len(msgs[0]) == 1, msgs
    assert "front face is subsonic" in msgs[0][0] and "internal error" not in msgs[0][0]


def _thin(tmp_path: Path, tau: float) -> str:
    """The shipped square plate with thickness_ratio ``tau`` (a configuration file)."""
    text = (Path(data_dir()) / "square.toml").read_text()
    assert "thickness_ratio = 0.0336" in text
    p = tmp_path / "thin.toml"
    p.write_text(text.replace("thickness_ratio = 0.0336", f"thickness_ratio = {tau!r}"))
    return str(p)


@pytest.mark.parametrize("tau", [0.0, 1e-5])
def test_a_thin_plate_just_above_mach_1_takes_the_secant_where_the_flow_exists(tau):
    lo, hi = _band(tau) if tau > 0.0 else (1.0, _mach_at_max_deflection(A.ALPHA_SECANT_MIN))
    mach = hi - 1e-5 * (hi - lo)  # detached at 1e-4 only by a hair
    for alpha in (0.0, 1e-6, -3e-6):
        a_s, faces = A._secant_faces(mach, 300.0, alpha, tau)
        # the largest 1e-4 / 2^k with an attached shock and supersonic flow behind it (NACA
        # 1135): 2 a_s is not
        k = round(math.log2(A.ALPHA_SECANT_MIN / a_s))
        assert 1 <= k <= A.ALPHA_SECANT_HALVINGS and a_s == A.ALPHA_SECANT_MIN / 2.0**k
        th = math.atan(tau)
        assert E.detachment(mach, a_s, tau) is None
        assert E.oblique_shock(mach, th + a_s)[3] >= 1.0
        wider = E.detachment(mach, 2 * a_s, tau) is not None
        assert wider or E.oblique_shock(mach, th + 2 * a_s)[3] < 1.0
        lf = A.local_flow(mach, 1.0, 300.0, alpha, tau)  # no error
        p = faces[2].pressure - faces[0].pressure, faces[3].pressure - faces[1].pressure
        assert lf.secant == (p[0] / a_s, p[1] / a_s)  # the same arithmetic: exact
        # dp is odd in alpha and, at first order, Ackeret's 4 q / sqrt(M^2 - 1) at 0 (both
        # the shock and the fan); the secant at a_s is above it (the shock's pressure
        # rises faster than linearly towards detachment)
        assert lf.secant[0] > 4.0 / math.sqrt(mach * mach - 1.0)


def test_the_thin_plate_secant_is_the_same_in_c(runtime, tmp_path):
    """The steady load at alpha = 1e-6 (secant x alpha, the secant taken at a halved
    incidence) on the compiled path and on the Python path: the two edge flows agree to
    their rounding (the secant of a difference of pressures ~ p_inf, divided by a_s)."""
    tau = 1e-5
    lo, hi = _band(tau)
    mach = hi - 1e-5 * (hi - lo)
    cfg = _thin(tmp_path, tau)
    lifts = []
    for rt in (runtime, None):
        c = core(rt, {**LOCAL, "config": cfg})
        c.set_inputs([c.input_index["mach"], c.input_index["alpha"]], [mach, 1e-6])
        assert c.initialize() != Status.ERROR, c._log.take()  # type: ignore[attr-defined]
        assert (c.loaded.compiled is not None) == (rt is not None)  # type: ignore[union-attr]
        lifts.append(c.outputs()[c.output_index["lift"]])
    a_s, faces = A._secant_faces(mach, 300.0, 1e-6, tau)
    assert a_s < A.ALPHA_SECANT_MIN and lifts[1] != 0.0
    # the pressures' difference loses digits to cancellation: relative rounding of p_inf
    # (the face pressures) over the secant's dp(a_s), times the edge flow's iterations
    dp = abs(faces[2].pressure - faces[0].pressure)
    bound = rounding(200) * faces[2].pressure / dp
    assert abs(lifts[0] - lifts[1]) <= bound * abs(lifts[1]), (lifts, bound)
