"""One edge-flow evaluation per condition, shared by local piston theory and the heating
(issue 19; hsvcs.model.edgeflow.unit_face_states).

Reference: :func:`hsvcs.model.edgeflow.face_states` at the actual dynamic pressure (the
shock and expansion ratios do not depend on it, so the scaled unit states must equal it
to rounding).
"""

from __future__ import annotations

import pytest

from hsvcs.model import aero, edgeflow
from hsvcs.model.config import load_config
from hsvcs.model.heating import PlateThermal
from hsvcs.model.limits import InputError
from tolerance import rounding

TAU = 0.0336
COND = (9.3, 1.3e5, 297.0, 0.021)  # Mach, q_inf [Pa], a_inf [m/s], alpha [rad]


def test_scaled_unit_states_equal_the_direct_evaluation():
    m, q, a, al = COND
    direct = edgeflow.face_states(m, q, a, al, TAU)
    scaled = edgeflow.at_dynamic_pressure(edgeflow.unit_face_states(m, a, al, TAU), q)
    for d, s in zip(direct, scaled, strict=True):
        assert s.mach == d.mach and s.temperature == d.temperature
        # p_inf = 2 q / (gamma M^2) then the face ratios: the product reordered (a few roundings)
        assert s.pressure == pytest.approx(d.pressure, rel=rounding(4))


def test_heating_and_lpt_share_one_evaluation(monkeypatch):
    th = PlateThermal.from_config(load_config("square"))
    calls = []
    real = edgeflow.face_states

    def counting(*args):
        calls.append(args)
        return real(*args)

    monkeypatch.setattr(edgeflow, "face_states", counting)
    m, q, a, al = 9.7, 1.1e5, 298.0, 0.017  # a condition no other test uses (not cached)
    th.condition(m, q, a, al)
    aero.local_weights(m, q, a, al, th.thickness_ratio)
    th.condition(m, 2.0 * q, a, al)  # another dynamic pressure: the same edge flow
    assert calls == [(m, 1.0, a, al, th.thickness_ratio)]


def test_negative_dynamic_pressure_is_still_an_error():
    th = PlateThermal.from_config(load_config("square"))
    with pytest.raises(InputError, match=r"q_inf = -1\.0 Pa is outside the allowed range"):
        th.condition(9.0, -1.0, 298.0, 0.0)
