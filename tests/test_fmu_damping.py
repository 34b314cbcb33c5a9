"""Structural damping in both FMUs (issue 18 part 1): the parameter ``damping_ratio``.

The pythonfmu FMU applies it until the end of initialization (one zeta for every retained
mode, replacing ``[damping] zeta``); the native FMU bakes the damping of each configuration
and accepts only the baked value. References are independent of both FMUs: the closed form
of a damped oscillator at zero flow (the real part of every eigenvalue is -zeta omega_k),
``ReducedModel.state_space`` of the damped model with ``scipy.linalg.expm`` over held
inputs, and the scenario references of ``hsvcs scenarios`` (extended precision).
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import scipy.linalg
from fmpy import extract, read_model_description

from fmu_instance import ERROR, OK, WARNING, Inst
from hsvcs.analysis import manoeuvre as man
from hsvcs.fmu.slave import MessageLog, SlaveCore, Status, state_from_bytes, state_to_bytes
from hsvcs.model.system import load_model
from tolerance import eigenvalue, exponential

ROOT = Path(__file__).resolve().parents[1]
SQUARE = ROOT / "fmu_src" / "hsvcs" / "data" / "square.toml"
ZETA = 0.01
H = 1e-3
SIGNALS = man.SIGNALS


#: a per-mode list of different ratios (the square plate keeps 15 modes)
LISTED = [0.005 * (k + 1) for k in range(15)]


def _damped_toml(dest: Path, zeta: float | list[float] = ZETA) -> Path:
    """The square plate with ``[damping] zeta = zeta``, named after the file."""
    text, n = re.subn(r"^zeta = 0\.0\b", f"zeta = {zeta!r}", SQUARE.read_text(), flags=re.M)
    assert n == 1, "square.toml has no [damping] zeta = 0.0"
    dest.write_text(text)
    return dest


@pytest.fixture(scope="module")
def work(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("damping")


@pytest.fixture(scope="module")
def damped_toml(work) -> Path:
    p = _damped_toml(work / "damped.toml")
    assert load_model(p).config.damping.zeta == ZETA
    return p


@pytest.fixture(scope="module")
def listed_toml(work) -> Path:
    p = _damped_toml(work / "listed.toml", LISTED)
    assert load_model(p).config.damping.zeta == tuple(LISTED)
    return p


def _unpack(fmu: Path, dest: Path) -> dict[str, Any]:
    md = read_model_description(str(fmu))
    return {
        "fmu": fmu,
        "md": md,
        "dir": extract(str(fmu), str(dest)),
        "vr": {v.name: v for v in md.modelVariables},
    }


@pytest.fixture(scope="module")
def native(work, damped_toml, listed_toml) -> dict[str, Any]:
    """The native FMU with the square plate (undamped, the default), 'damped' and 'listed'."""
    from hsvcs.native.build import ToolchainError, check_toolchain

    try:
        check_toolchain()
    except ToolchainError as e:
        pytest.fail(str(e))
    d = work / "native"
    r = subprocess.run(
        [sys.executable, str(ROOT / "build_fmu.py"), "--native", "--dest", str(d)]
        + ["--config", "square", "--config", str(damped_toml), "--config", str(listed_toml)],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=work,
    )
    assert r.returncode == 0, r.stdout + r.stderr
    return _unpack(d / "HSVControlSurfaceNative.fmu", work / "native_x")


@pytest.fixture(scope="module")
def pyfmu(fmu_path, work) -> dict[str, Any]:
    return _unpack(fmu_path, work / "py_x")


def _run(b: dict[str, Any], params: dict, U: np.ndarray, outputs: list[str]) -> np.ndarray:
    inst = Inst(b, params=params, inputs=dict(zip(SIGNALS, U[0], strict=True)))
    assert inst.init_status in (OK, WARNING), inst.messages
    vin = [b["vr"][k].valueReference for k in SIGNALS]
    vout = [b["vr"][k].valueReference for k in outputs]
    Y = np.empty((len(U), len(outputs)))
    for k, u in enumerate(U):
        inst.fmu.setReal(vin, list(u))
        assert inst.step(H) in (OK, WARNING), inst.messages
        Y[k] = inst.fmu.getReal(vout)
    inst.free()
    return Y


def _reference(mdl, U: np.ndarray, rows: list[int]) -> tuple[np.ndarray, float]:
    """Outputs ``rows`` of ``C x + D u`` after each step with the inputs held (expm of the
    augmented system), and the largest expm error bound met."""
    n, x, out, bound = mdl.n, np.zeros(2 * mdl.n), [], 0.0
    for u in U:
        A, B, C, D = mdl.state_space(*u[5:9])
        M = np.zeros((2 * n + 5, 2 * n + 5))
        M[: 2 * n, : 2 * n], M[: 2 * n, 2 * n :] = A * H, B * H
        bound = max(bound, exponential(M))
        E = scipy.linalg.expm(M)
        x = E[: 2 * n, : 2 * n] @ x + E[: 2 * n, 2 * n :] @ u[:5]
        out.append((C @ x + D @ u[:5])[rows])
    return np.array(out), bound


def _rel_peak(a: np.ndarray, b: np.ndarray) -> float:
    return float((np.abs(a - b).max(axis=0) / np.abs(b).max(axis=0)).max())


def test_both_fmus_step_the_damped_model(native, pyfmu, damped_toml):
    """damping_ratio = 0.01: the pythonfmu FMU (parameter set) and the native FMU (baked) agree
    with each other and with expm of the damped state space to 1e-9 of the peak; the same run
    undamped differs from it by far more (the test can fail)."""
    t = np.arange(1500) * H
    s = man.ascent().inputs(t)
    U = np.stack([np.asarray(s[k], dtype=float) * np.ones_like(t) for k in SIGNALS], axis=1)
    names = ["tip_displacement", "lift", "q_modal[1]"]
    mdl = load_model(damped_toml)
    assert np.allclose(mdl.damping, 2 * ZETA * np.abs(mdl.omega), rtol=0, atol=0)
    n = mdl.n
    ref, bound = _reference(mdl, U, [0, n + 1])
    assert bound < 1e-12
    Yp = _run(pyfmu, {"damping_ratio": ZETA}, U, names)
    Yn = _run(native, {"config": "damped"}, U, names)
    Yn2 = _run(native, {"config": "damped", "damping_ratio": ZETA}, U, names)
    assert np.array_equal(Yn, Yn2)  # the baked value may be set
    assert _rel_peak(Yp, Yn) < 1e-9
    assert _rel_peak(Yp[:, :2], ref) < 1e-9 and _rel_peak(Yn[:, :2], ref) < 1e-9
    undamped = _run(pyfmu, {}, U, names)
    assert _rel_peak(undamped, Yp) > 1e-3


@pytest.mark.parametrize("which", ["pyfmu", "native"])
def test_margin_at_zero_flow_is_zeta_omega_1(which, native, pyfmu, damped_toml):
    """At q_inf = 0 every mode is a damped oscillator, eigenvalues -zeta w_k +- i w_k
    sqrt(1 - zeta^2): stability_margin = zeta w_1 (closed form). In flight it is -max Re of
    the damped model's A (the undamped margin is smaller: damping stabilizes)."""
    b = pyfmu if which == "pyfmu" else native
    params = {"damping_ratio": ZETA} if which == "pyfmu" else {"config": "damped"}
    mdl = load_model(damped_toml)
    inst = Inst(b, params=params, inputs={"q_inf": 0.0})
    assert inst.init_status in (OK, WARNING), inst.messages
    A0 = mdl.state_space(12.0, 0.0, inst.get(["a_inf"])[0], 0.0)[0]
    assert inst.get(["stability_margin"])[0] == pytest.approx(
        ZETA * mdl.omega[0], rel=0, abs=eigenvalue(A0)
    )
    cond = {"mach": 10.0, "q_inf": 1.2e5, "a_inf": 300.0, "delta_T": 50.0}
    inst.set(**cond)
    A = mdl.state_space(*cond.values())[0]
    margin = inst.get(["stability_margin"])[0]
    assert margin == pytest.approx(-np.linalg.eigvals(A).real.max(), rel=0, abs=eigenvalue(A))
    A_und = load_model(SQUARE).state_space(*cond.values())[0]
    assert -np.linalg.eigvals(A_und).real.max() < margin - 10 * eigenvalue(A)
    inst.free()


@pytest.mark.parametrize("value", [-0.01, 1.0, 1.5, float("nan"), float("inf")])
def test_bad_damping_ratio_is_rejected_naming_the_range(value, native, pyfmu):
    for b in (pyfmu, native):
        inst = Inst(b, params={"damping_ratio": value}, logging_on=False)
        assert inst.init_status == ERROR
        text = " ".join(m for _, m in inst.messages)
        assert f"parameter 'damping_ratio' = {value!r}" in text and "[0, 1)" in text, text
        inst.free()


def test_native_accepts_only_the_baked_damping(native):
    md = {v.name: v for v in native["md"].modelVariables}
    assert float(md["damping_ratio"].start) == 0.0  # the default configuration's (square)
    assert "fixed at build time" in md["damping_ratio"].description
    for config, ok, bad in (("damped", ZETA, 0.0), ("square", 0.0, ZETA)):
        inst = Inst(native, params={"config": config, "damping_ratio": ok})
        assert inst.init_status == OK, inst.messages
        inst.free()
        inst = Inst(native, params={"config": config, "damping_ratio": bad}, logging_on=False)
        assert inst.init_status == ERROR
        text = inst.messages[-1][1]
        assert f"parameter 'damping_ratio' = {bad!r} differs from the value {ok!r} baked" in text
        assert f"config '{config}'" in text and "damping_ratio is baked" in text
        inst.free()


def test_native_state_with_damping_round_trips(native):
    inst = Inst(native, params={"config": "damped", "damping_ratio": ZETA})
    assert inst.init_status == OK and inst.step(H) == OK
    blob = inst.fmu.serializeFMUstate(inst.fmu.getFMUstate())
    y = inst.get(["tip_displacement", "stability_margin"])
    other = Inst(native, "i2")
    other.fmu.setFMUstate(other.fmu.deSerializeFMUstate(blob))
    assert other.get(["tip_displacement", "stability_margin", "damping_ratio"]) == [*y, ZETA]
    inst.free()
    other.free()


def test_pythonfmu_damping_ratio_is_fixed_and_in_the_state(damped_toml):
    log = MessageLog()
    core = SlaveCore(log)
    assert core.set_param("damping_ratio", ZETA) == Status.OK
    assert core.initialize() == Status.OK, log.take()
    assert core.loaded is not None
    ref = load_model(damped_toml)
    assert np.array_equal(core.loaded.model.damping, ref.damping)
    assert core.step(0.0, H) == Status.OK
    assert core.set_param("damping_ratio", 0.02) == Status.ERROR
    assert "parameter 'damping_ratio' is fixed" in log.take()[-1][1]
    state = state_from_bytes(state_to_bytes(core.get_state()))
    other = SlaveCore(log)
    other.set_state(state)
    assert other.params["damping_ratio"] == ZETA and other.loaded is not None
    assert np.array_equal(other.loaded.model.damping, ref.damping)
    assert other.stability_margin() == core.stability_margin()
    bad = json.loads(json.dumps(state))
    bad["params"]["damping_ratio"] = 2.0
    with pytest.raises(ValueError, match=r"'damping_ratio' = 2\.0 is outside .*\[0, 1\)"):
        SlaveCore(log).set_state(bad)


def test_scenarios_of_a_damped_design_pass_both_fmus(native, fmu_path, damped_toml, work, capsys):
    """hsvcs scenarios on a design with [damping] zeta = 0.01: its references (state space of
    the damped model, extended precision) pass check-fmu in the native FMU that baked it and in
    the pythonfmu FMU reading the TOML; the undamped square's FMU fails them."""
    from hsvcs.cli import main as cli_main
    from hsvcs.validation import crosscheck as xc

    refs = work / "refs"
    assert cli_main(["scenarios", str(damped_toml), "--out", str(refs), "--cheap"]) == 0
    names = ["damped_pitch_step"]
    assert xc.check_fmu(native["fmu"], names, scenario_dir=refs) == 0
    assert "PASS damped_pitch_step" in capsys.readouterr().out
    assert xc.check_fmu(fmu_path, names, scenario_dir=refs) == 0
    assert "PASS damped_pitch_step" in capsys.readouterr().out
    undamped = work / "undamped" / "damped.toml"
    undamped.parent.mkdir()
    undamped.write_text(SQUARE.read_text())
    rc = xc.check_fmu(fmu_path, names, scenario_dir=refs, config_files={"damped": str(undamped)})
    assert rc == 1 and "FAIL damped_pitch_step" in capsys.readouterr().out


def test_per_mode_list_baked_and_replaced(native, pyfmu, listed_toml):
    """[damping] zeta as a list of different ratios: the native FMU bakes it (at no flow the
    margin is min_k zeta_k w_k, closed form) and takes no damping_ratio, saying what is baked;
    the pythonfmu FMU's damping_ratio replaces the list by one value."""
    mdl = load_model(listed_toml)
    inst = Inst(native, params={"config": "listed"}, inputs={"q_inf": 0.0})
    assert inst.init_status == OK, inst.messages
    A0 = mdl.state_space(12.0, 0.0, inst.get(["a_inf"])[0], 0.0)[0]
    expected = float(np.min(np.array(LISTED) * mdl.omega))
    assert inst.get(["stability_margin"])[0] == pytest.approx(expected, rel=0, abs=eigenvalue(A0))
    inst.free()
    inst = Inst(native, params={"config": "listed", "damping_ratio": 0.005}, logging_on=False)
    assert inst.init_status == ERROR
    assert "differs from the value per mode [0.005, 0.01, 0.015" in inst.messages[-1][1]
    inst.free()
    log = MessageLog()
    core = SlaveCore(log)
    core.set_param("config", str(listed_toml))
    core.set_param("damping_ratio", ZETA)
    assert core.initialize() == Status.OK, log.take()
    assert core.loaded is not None
    assert np.array_equal(core.loaded.model.damping, 2 * ZETA * np.abs(mdl.omega))
