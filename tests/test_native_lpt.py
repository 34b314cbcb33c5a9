"""Local piston theory in the native FMU (issue 19, the native half).

- The native FMU with aero_theory = 'local' (its per-face scalars from the C edge flow
  of native/c/edgeflow.c at the input alpha, the steady loads from the exact
  shock-expansion pressures) equals the pythonfmu FMU (the Python edge flow and the
  affine stepper) along the SSP ascent and the Fig. 15 scenario: 1e-9 of each output's
  peak, in both heating modes; the same warnings (local piston theory's own limits).
- A detached shock is the same fmi2Error in both FMUs (the message of
  hsvcs.model.edgeflow.detachment), at a step and in the start values; the state is kept.
- A state saved mid-run continues bit for bit; a state whose theory field does not match
  its parameters is refused.
- aero_theory = 'classical' set explicitly equals the default bit for bit (the
  classical path is unchanged: the shipped scenario references are checked by
  tests/test_crosscheck.py and tests/test_scenarios*.py).
"""

from __future__ import annotations

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException

from fmu_instance import ERROR, OK, WARNING, Inst
from hsvcs.analysis import manoeuvre as man
from hsvcs.model import edgeflow as E
from hsvcs.model.system import load_model
from test_native_fmu import _reseal  # the serialized state layout, defined once
from test_native_heating import (  # the same builds and helpers as the heating tests
    STRUCTURAL,
    THERMAL,
    fmus,  # noqa: F401 (fixture)
)
from test_native_heating import _run as _run_outputs

LOCAL = {"aero_theory": "local"}
HEATING = {"prescribed": {}, "aerodynamic": {"heating": "aerodynamic"}}


def _run(b: dict, scn: man.Manoeuvre, h: float, n: int, params: dict) -> tuple[np.ndarray, list]:
    return _run_outputs(b, scn, h, n, params, ("stability_margin",))


@pytest.mark.parametrize("heating", list(HEATING))
@pytest.mark.parametrize("scenario", ["ascent", "thesis_fig15"])
def test_native_local_theory_equals_the_pythonfmu_fmu(fmus, scenario, heating) -> None:  # noqa: F811
    """10 s at h = 2 ms: every output to 1e-9 of its peak, the same warnings. The
    scenarios move mach, q_inf and alpha, so the edge flow changes every step."""
    scn = getattr(man, scenario)()
    params = {**LOCAL, **HEATING[heating]}
    out = {k: _run(b, scn, 2e-3, 5_000, params) for k, b in fmus.items()}
    a, b = out["native"][0], out["py"][0]
    names = [*STRUCTURAL, *THERMAL, "stability_margin"]
    for j, name in enumerate(names):
        peak = np.abs(b[:, j]).max()
        assert peak > 0.0, name
        assert np.abs(a[:, j] - b[:, j]).max() <= 1e-9 * peak, (name, heating)
    warnings = {k: [m for m in v[1] if m[0] >= WARNING] for k, v in out.items()}
    assert warnings["native"] == warnings["py"], warnings


def test_local_differs_from_classical(fmus) -> None:  # noqa: F811
    """The theory parameter takes effect in the native FMU: the lift of the ascent's
    first second differs between the theories by more than rounding."""
    scn = man.ascent()
    nat = fmus["native"]
    lo = _run(nat, scn, 2e-3, 500, LOCAL)[0]
    cl = _run(nat, scn, 2e-3, 500, {"aero_theory": "classical"})[0]
    j = STRUCTURAL.index("lift")
    assert np.abs(lo[:, j] - cl[:, j]).max() > 1e-3 * np.abs(cl[:, j]).max()


def test_classical_set_explicitly_is_the_default_bit_for_bit(fmus) -> None:  # noqa: F811
    scn = man.thesis_fig15()
    nat = fmus["native"]
    a = _run(nat, scn, 2e-3, 500, {"aero_theory": "classical"})
    b = _run(nat, scn, 2e-3, 500, {})
    assert np.array_equal(a[0], b[0]) and a[1] == b[1]


def _inst(b: dict, **params) -> Inst:
    inst = Inst(b, params={**LOCAL, **params}, inputs={"mach": 12.0, "alpha": 0.0})
    assert inst.init_status == OK, inst.messages
    return inst


@pytest.mark.parametrize("heating", list(HEATING))
def test_a_detached_shock_is_the_same_error_in_both_fmus(fmus, heating) -> None:  # noqa: F811
    msgs = {}
    for k, b in fmus.items():
        inst = _inst(b, **HEATING[heating])
        assert inst.step() == OK
        before = inst.get([*STRUCTURAL, *THERMAL])
        inst.set(mach=3.0, alpha=0.6)
        inst.new_messages()
        assert inst.step() == ERROR
        msgs[k] = [m for s, m in inst.new_messages() if s == ERROR]
        inst.set(mach=12.0, alpha=0.0)  # the state was kept: the outputs as before
        assert inst.get([*STRUCTURAL, *THERMAL]) == before
        assert inst.step() == OK
        inst.free()
    why = E.detachment(3.0, 0.6, 0.0)  # thickness_ratio 0: the message's wording
    assert why is not None and "front face detaches" in why
    assert msgs["native"] == msgs["py"] and len(msgs["py"]) == 1, msgs
    assert "the shock on the lower front face detaches" in msgs["py"][0], msgs


def test_detached_start_values_are_an_initialization_error(fmus) -> None:  # noqa: F811
    msgs = {}
    for k, b in fmus.items():
        inst = Inst(b, params=LOCAL, inputs={"mach": 3.0, "alpha": -0.6})
        assert inst.init_status == ERROR
        msgs[k] = [m for s, m in inst.messages if s == ERROR]
        inst.free()
    assert msgs["native"] == msgs["py"] and "upper front face detaches" in msgs["py"][0], msgs


def test_near_sonic_warning_is_the_same_in_both_fmus(fmus) -> None:  # noqa: F811
    """Local piston theory's own warning (an edge Mach below 2 on a face: Mach 2.5 at
    alpha 0.3 compresses the lower front face to about 1.7), logged once per episode; the
    classical M tau and M alpha warnings are not given."""
    assert min(f.mach for f in E.face_states(2.5, 1.0, 1.0, 0.3, 0.0336)) < 2.0
    msgs = {}
    for k, b in fmus.items():
        inst = _inst(b)
        inst.set(mach=2.5, alpha=0.3)
        assert inst.step() == WARNING
        assert inst.step() == OK  # once until the condition clears
        msgs[k] = [m for s, m in inst.messages if s == WARNING]
        inst.free()
    assert msgs["native"] == msgs["py"] and len(msgs["py"]) == 1, msgs
    assert "local piston theory is not valid in near-sonic flow" in msgs["py"][0]


def _ascent_inputs(i: int, h: float) -> dict[str, float]:
    return {k: float(v) for k, v in man.ascent().inputs(i * h).items()}


def test_a_state_saved_mid_run_continues_bit_for_bit(fmus) -> None:  # noqa: F811
    h, b = 5e-3, fmus["native"]
    a = Inst(b, params=LOCAL, inputs=_ascent_inputs(0, h))
    for i in range(60):
        a.set(**_ascent_inputs(i, h))
        assert a.step(h) in (OK, WARNING)
    blob = a.fmu.serializeFMUstate(a.fmu.getFMUstate())
    c = Inst(b, params=LOCAL, inputs=_ascent_inputs(0, h))
    c.fmu.setFMUstate(c.fmu.deSerializeFMUstate(blob))
    c.t = a.t
    rows = {}
    for inst, key in ((a, "a"), (c, "c")):
        out = []
        for i in range(60, 120):
            inst.set(**_ascent_inputs(i, h))
            assert inst.step(h) in (OK, WARNING)
            out.append(inst.get([*STRUCTURAL, "stability_margin"]))
        rows[key] = out
    assert rows["a"] == rows["c"]
    a.free()
    c.free()


def _order_offset(blob: bytes, aero: str, order: int, n: int) -> int:
    """The offset of Model.order in a saved state (hsvcs_model.c's Model: char aero[64],
    then set_mask, cfg, n, order)."""
    at = blob.find(aero.encode() + b"\0", 104) + 64 + 8
    assert np.frombuffer(blob[at : at + 8], dtype=np.int32).tolist() == [n, order]
    return at + 4


def test_a_state_with_a_theory_that_does_not_match_is_refused(fmus) -> None:  # noqa: F811
    """Model.order is 0 exactly when the model runs local piston theory: a local state
    given the classical order, and a classical state given 0 (each resealed: only
    model_check_state can refuse them), are refused; the instance keeps its state."""
    b = fmus["native"]
    model = load_model(None)  # the native FMU's default configuration
    n, order = int(model.n), int(model.config.discretization.piston_order)
    for params, old, new in ((LOCAL, 0, order), ({"aero_theory": "classical"}, order, 0)):
        inst = Inst(b, params=params, inputs={"mach": 12.0})
        assert inst.step() == OK
        blob = inst.fmu.serializeFMUstate(inst.fmu.getFMUstate())
        at = _order_offset(blob, params["aero_theory"], old, n)
        bad = bytearray(blob)
        bad[at : at + 4] = np.int32(new).tobytes()
        before = inst.get(STRUCTURAL)
        inst.new_messages()
        with pytest.raises(FMICallException):
            inst.fmu.deSerializeFMUstate(_reseal(bad))
        errs = [m for s, m in inst.new_messages() if s == ERROR]
        assert errs and "field 'order'" in errs[0], errs
        assert inst.get(STRUCTURAL) == before
        inst.free()
