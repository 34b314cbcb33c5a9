"""stability_margin on the pythonfmu FMU's compiled path (issue 21; runtime_api.c
hsvrt_margin, hsvcs.fmu.compiled.CompiledStepper.margin).

The compiled path computes the margin with the native FMU's C code (a QR iteration of
hsvcs_model.c), the Python path with numpy's eigvals (LAPACK): two independent eigenvalue
solvers of the same A, each backward stable, so each is within Bauer-Fike's bound
(tests/tolerance.py eigenvalue) of the exact -max Re eig(A), and the two within twice it.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from hsvcs.fmu import compiled
from hsvcs.fmu.slave import MessageLog, SlaveCore, Status
from test_compiled_runtime import N_EXPOSED
from tolerance import eigenvalue

H = 1e-3


@pytest.fixture(autouse=True)
def _not_forced(monkeypatch):
    monkeypatch.delenv(compiled.FORCE_ENV, raising=False)


def started(rt: Any, params: dict[str, Any], inputs: dict[str, float], steps: int) -> SlaveCore:
    c = SlaveCore(MessageLog(), n_exposed=N_EXPOSED, runtime=rt)
    for k, v in params.items():
        assert c.set_param(k, v) == Status.OK
    for k, v in inputs.items():
        c.set_input(k, v)
    assert c.initialize() != Status.ERROR
    for k in range(steps):
        assert c.step(k * H, H) != Status.ERROR
    return c


def system_matrix(c: SlaveCore) -> np.ndarray:
    """A at the core's inputs (and field) from the reduced model's affine pieces."""
    L = c.loaded
    assert L is not None
    ss, inp = L.ss, c.inp
    cond = tuple(inp[c.input_index[n]] for n in ("mach", "q_inf", "a_inf"))
    s = np.array(L.scalars(cond, inp[c.input_index["alpha"]]))  # type: ignore[arg-type]
    if L.heat is None:
        thermal = inp[c.input_index["delta_T"]] * ss.ABT
    else:
        L.pull_heat()
        thermal = np.tensordot(np.array(L.heat.coefficients), L.heat.pieces, 1)
    return (ss.AB0 + thermal + np.tensordot(s, ss.ABj, 1))[:, : L.ns]


CASES = [
    ({}, {"delta_T": 0.0}),
    ({}, {"delta_T": 150.0, "mach": 9.0}),
    ({}, {"delta_T": 190.0}),  # past buckling: an unstable A
    ({"heating": "aerodynamic"}, {"mach": 10.0}),
    ({"aero_theory": "local"}, {"alpha": 0.05, "delta_T": 60.0}),
]


@pytest.mark.parametrize("params,inputs", CASES, ids=["cold", "m9", "buckled", "aero", "local"])
def test_compiled_margin_is_the_python_one_within_bauer_fike(runtime, params, inputs):
    c = started(runtime, params, inputs, 40)
    assert c.loaded is not None and c.loaded.compiled is not None
    p = started(None, params, inputs, 0)  # the Python path (numpy eigvals)
    assert p.loaded is not None and p.loaded.compiled is None
    p.inp[:] = c.inp
    p.inputs_changed()
    if c.loaded.heat is not None:  # the same field (the compiled core's, after 40 steps)
        field, elapsed, _ = c.loaded.compiled.field()
        p.loaded.heat.commit(field, elapsed)  # type: ignore[union-attr]
    A = system_matrix(c)
    c._log.take()  # type: ignore[attr-defined]
    got, ref = c.stability_margin(), p.stability_margin()
    assert math.isfinite(got) and got == pytest.approx(ref, rel=0, abs=2 * eigenvalue(A))
    assert c.stability_margin() == got  # cached under its key: the same bits
    assert c._log.take() == []  # type: ignore[attr-defined]


def test_an_overflowing_system_is_nan_with_the_native_warning_once(runtime):
    c = started(runtime, {}, {}, 0)
    c.set_input("delta_T", 1e308)  # accepted (past buckling), A overflows
    assert math.isnan(c.stability_margin())
    msgs = [m for st, m in c._log.take() if st == Status.WARNING]  # type: ignore[attr-defined]
    assert msgs[-1].startswith("stability_margin: the system matrix A at mach = 12.0")
    assert msgs[-1].endswith("is not finite (overflow); the output is NaN")
    assert math.isnan(c.stability_margin()) and c._log.take() == []  # type: ignore[attr-defined]
    c.set_input("delta_T", 0.0)
    assert math.isfinite(c.stability_margin())
    p = started(None, {}, {"delta_T": 1e308}, 0)
    assert math.isnan(p.stability_margin())  # the Python path: NaN too


def test_hsvrt_margin_validates_its_arguments(runtime):
    import ctypes

    c = started(runtime, {}, {}, 1)
    cs = c.loaded.compiled  # type: ignore[union-attr]
    lib = cs.rt.lib
    inp = (ctypes.c_double * cs.rt.nin)(*c.inp)
    out = ctypes.c_double(1.0)
    buf = ctypes.create_string_buffer(8)
    assert lib.hsvrt_margin(cs.handle, inp, None, buf, 8) == compiled.BAD_CALL
    assert lib.hsvrt_margin(None, inp, ctypes.byref(out), buf, 8) == compiled.BAD_CALL
    assert math.isnan(out.value)
    assert lib.hsvrt_margin(cs.handle, None, ctypes.byref(out), buf, 8) == compiled.BAD_CALL
    assert lib.hsvrt_margin(cs.handle, inp, ctypes.byref(out), buf, 0) == compiled.BAD_CALL
    bad = (ctypes.c_double * cs.rt.nin)(*c.inp)
    bad[c.input_index["mach"]] = math.nan
    assert lib.hsvrt_margin(cs.handle, bad, ctypes.byref(out), buf, 8) == compiled.BAD_CALL
    assert lib.hsvrt_margin(cs.handle, inp, ctypes.byref(out), None, 0) == 0
    assert out.value == c.stability_margin()
    walls = (ctypes.c_double * 4)()
    assert lib.hsvrt_walls(cs.handle, walls) == compiled.BAD_CALL  # prescribed: no field
    assert lib.hsvrt_walls(None, walls) == compiled.BAD_CALL
    a = started(runtime, {"heating": "aerodynamic"}, {}, 5)
    acs = a.loaded.compiled  # type: ignore[union-attr]
    assert lib.hsvrt_walls(acs.handle, None) == compiled.BAD_CALL
    assert lib.hsvrt_walls(acs.handle, walls) == 0
    assert tuple(walls) == a.thermal_outputs()


def test_a_message_probe_consumes_nothing(runtime):
    """hsvrt_margin without a buffer (the shim's) leaves the first failure's warning to
    the call with one (the slave's)."""
    import ctypes

    c = started(runtime, {}, {}, 0)
    c.set_input("delta_T", 1e308)
    assert c._accept(c.loaded)  # type: ignore[arg-type]
    cs = c.loaded.compiled  # type: ignore[union-attr]
    inp = (ctypes.c_double * cs.rt.nin)(*c.inp)
    out = ctypes.c_double(0.0)
    for _ in range(2):
        assert (
            cs.rt.lib.hsvrt_margin(cs.handle, inp, ctypes.byref(out), None, 0)
            == compiled.MARGIN_MSG
        )
        assert math.isnan(out.value)
    c._log.take()  # type: ignore[attr-defined]
    assert math.isnan(c.stability_margin())
    assert any("stability_margin:" in m for _, m in c._log.take())  # type: ignore[attr-defined]
    assert cs.rt.lib.hsvrt_margin(cs.handle, inp, ctypes.byref(out), None, 0) == 0
    assert math.isnan(out.value)
