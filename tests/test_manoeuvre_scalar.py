"""Manoeuvre.scalar_inputs (VehicleTrajectory's per-step path, issue 21) against the
vector path Manoeuvre.inputs: one formula (Manoeuvre._signals) evaluated with math's
functions on floats and numpy's on arrays, the atmosphere's splines from the same
coefficients. The two differ only where math's and numpy's sin, cos or exp round
differently (each faithfully rounded: within 1 ulp of the exact value, so within 2 ulp of
each other) and where the C code of scipy's spline may contract a multiply-add: the
bounds below count those roundings. The pure arithmetic signals (Mach, delta_T) are exact.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from hsvcs.analysis.manoeuvre import SIGNALS, Manoeuvre, ascent, thesis_fig15
from tolerance import EPS

CASES = {
    "ascent": ascent(),
    "fig15": thesis_fig15(),  # one altitude: the constant atmosphere
    "descent": Manoeuvre(
        mach_start=10.0,
        mach_end=6.0,
        altitude_start=30000.0,
        altitude_end=20000.0,
        alpha_mean=0.03,
        duration=7.0,
        t_ref_end=-20.0,
    ),  # fmt: skip
}


@pytest.mark.parametrize("m", CASES.values(), ids=CASES.keys())
def test_scalar_inputs_equal_the_vector_path_to_rounding(m: Manoeuvre):
    # past the end of the ramps too (held), and on the atmosphere table's knots
    t = np.concatenate([np.arange(0.0, 1.2 * m.duration, 1e-3), [m.duration]])
    V = m.inputs(t)
    S = np.array([m.scalar_inputs(float(x)) for x in t])
    assert S.shape == (t.size, len(SIGNALS))
    A, H = m.alpha_amplitude, m.plunge_amplitude
    # |terms| of each signal: the scale of its rounding differences
    scale = {
        "alpha": abs(m.alpha_mean) + A,
        "alpha_dot": A * 2 * math.pi * m.alpha_frequency,
        "alpha_ddot": A * (2 * math.pi * m.alpha_frequency) ** 2,
        "h_dot": H * 2 * math.pi * m.plunge_frequency,
        "h_ddot": H * (2 * math.pi * m.plunge_frequency) ** 2,
        "q_inf": np.abs(V["q_inf"]),
        "a_inf": np.abs(V["a_inf"]),
    }
    # ulps: sin/cos 2 + the product's and sum's roundings; exp 2 of log p's spline (4
    # terms, a contraction each), then 0.5 gamma p M^2; a's spline 4 + 4
    ulps = {"q_inf": 8 + 4, "a_inf": 8}
    for k, name in enumerate(SIGNALS):
        if name in ("mach", "delta_T"):
            assert np.array_equal(S[:, k], V[name]), name
        else:
            bound = ulps.get(name, 4) * EPS * scale[name]
            assert np.all(np.abs(S[:, k] - V[name]) <= bound), name
    assert all(type(v) is float for v in m.scalar_inputs(0.5))


def test_scalar_inputs_of_a_float_and_an_int_time():
    m = ascent()
    assert m.scalar_inputs(3) == m.scalar_inputs(3.0)
    assert m.scalar_inputs(0.0)[SIGNALS.index("mach")] == m.mach_start
    assert m.scalar_inputs(1e9)[SIGNALS.index("mach")] == m.mach_end
