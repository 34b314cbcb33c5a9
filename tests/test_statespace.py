"""State-space export at an operating point."""

from __future__ import annotations

import numpy as np
import pytest

from hsvcs.analysis.statespace import StateSpaceModel, linearize
from hsvcs.model.system import INPUT_NAMES, load_model

MACH, Q, A_INF = 8.0, 9.0e3, 301.7


def test_npz_round_trip_and_names(tmp_path):
    ss = linearize(load_model(n_modes=4), MACH, Q, A_INF, 50.0)
    back = StateSpaceModel.load_npz(ss.save_npz(tmp_path / "cs.npz"))
    for name in "ABCD":
        np.testing.assert_array_equal(getattr(back, name), getattr(ss, name))
    assert back.input_names == INPUT_NAMES
    assert back.output_names == (
        "tip_displacement",
        "Q[1]",
        "Q[2]",
        "Q[3]",
        "Q[4]",
        "lift",
        "pivot_moment",
    )
    assert back.operating_point == {"mach": MACH, "q_inf": Q, "a_inf": A_INF, "t_ref": 50.0}


def test_python_control_export():
    control = pytest.importorskip("control")
    ss = linearize(load_model(n_modes=4), MACH, Q, A_INF, 0.0)
    sys = ss.to_control()
    assert isinstance(sys, control.StateSpace)
    assert list(sys.input_labels) == list(INPUT_NAMES)
    np.testing.assert_allclose(np.sort_complex(sys.poles()), np.sort_complex(ss.poles))


def test_stiff_plate_static_lift_tends_to_rigid_lift():
    # DC gain alpha -> lift: an elastic plate that is 1e4 times stiffer carries the
    # rigid piston-theory lift 4 q S / M per radian (docs/model.md §6).
    model = load_model(n_modes=6, youngs_modulus=79.1e13, piston_order=1)
    ss = linearize(model, MACH, Q, A_INF, 0.0)
    dc = ss.D - ss.C @ np.linalg.solve(ss.A, ss.B)
    lift = dc[ss.output_names.index("lift"), INPUT_NAMES.index("alpha")]
    assert lift == pytest.approx(4 * Q * model.surface.area_m2 / MACH, rel=1e-3)
