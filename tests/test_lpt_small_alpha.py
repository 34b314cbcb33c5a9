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
  except near Mach 1 (checked below with the NACA 1135 relations);
- a thin plate just above Mach 1, where the sonic band is narrower than 1e-4 rad: the
  flow exists at alpha, and the secant is taken at the largest 1e-4 / 2^k where it exists
  (the secant tends to the derivative at 0 as O(a^2), so a smaller a is the more accurate).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import brentq

from hsvcs.build import data_dir
from hsvcs.fmu.slave import Status
from hsvcs.model import aero as A
from hsvcs.model import edgeflow as E
from test_compiled_runtime import (  # the same runtime build and helpers
    _not_forced,  # noqa: F401 (autouse fixture)
    core,
)
from tolerance import rounding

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


def test_within_1e_4_of_detachment_the_flow_behind_the_shock_is_subsonic():
    """NACA 1135: for every deflection up to atan(0.5) (the configurations' thickness
    ratios) that is within 1e-4 rad of the maximum, away from Mach 1, the weak-shock Mach
    number behind it is below 1."""
    for mach in np.linspace(1.05, _mach_at_max_deflection(math.atan(0.5)), 400):
        dmax = E.max_deflection(float(mach))
        assert E.oblique_shock(float(mach), dmax - A.ALPHA_SECANT_MIN)[3] < 1.0, mach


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
    with pytest.raises(E.SubsonicEdgeError):  # the heating's edge flow: the same error
        E.face_states(mach, 1.0e3, 300.0, alpha, TAU)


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
