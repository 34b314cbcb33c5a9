"""Tests of the pythonfmu FMI 2.0 shim (fmi2_shim.c + hsvcs.fmu.shim.wrap_fmu).

Every FMU is run in a subprocess: pythonfmu FMUs embed the host's Python
interpreter and must not share this test process' interpreter state.

    .venv/bin/python -m pytest tests/test_pythonfmu_shim.py -q

The shim's overhead per FMI call is measured by benchmarks/shim_overhead.py (no timing is
asserted here), which builds the same probe FMUs with :func:`build_probe_fmus` and runs
the :data:`BENCH` loop.
"""

from __future__ import annotations

import ctypes
import json
import shutil
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
from hsvcs.fmu.shim import INNER_SUFFIX, wrap_fmu  # noqa: E402
from tolerance import rounding  # noqa: E402

pytest.importorskip("fmpy")
pytest.importorskip("pythonfmu")

MID = "ShimProbe"
SLAVE = '''
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real
from pythonfmu.enums import Fmi2Initial, Fmi2Status


class ShimProbe(Fmi2Slave):
    """y' = p*u.  do_step fails for u > 1 (warns once for u > 0.5);
    initialization fails for p < 0."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u = 0.0
        self.p = 1.0
        self.y = 0.0
        self.warned = False
        self.register_variable(Real("u", causality=Fmi2Causality.input,
                                    variability=Fmi2Variability.continuous))
        self.register_variable(Real("p", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.tunable))
        # initial="exact": pythonfmu 0.7.0 writes no ModelStructure/InitialUnknowns
        self.register_variable(Real("y", causality=Fmi2Causality.output,
                                    variability=Fmi2Variability.continuous,
                                    initial=Fmi2Initial.exact))

    def _log(self, msg, status=Fmi2Status.ok):
        # pythonfmu passes the message on as a printf format: escape '%'
        self.log(msg.replace("%", "%%"), status)

    def exit_initialization_mode(self):
        self._log(f"SHIMPROBE-OK initialized with p={self.p}", Fmi2Status.ok)
        if self.p < 0:
            self._log(f"SHIMPROBE-PARAM p={self.p} must be >= 0", Fmi2Status.error)

    def do_step(self, current_time, step_size):
        if self.u > 1:
            self._log(f"SHIMPROBE-ERROR u={self.u} exceeds 100% of the limit "
                      f"at t={current_time:g}", Fmi2Status.error)
            return False
        if self.u > 0.5 and not self.warned:
            self.warned = True
            self._log(f"SHIMPROBE-WARN u={self.u} above 50% at t={current_time:g}",
                      Fmi2Status.warning)
        self.y += self.p * self.u * step_size
        return True
'''

# --- subprocess drivers ---------------------------------------------------------------

SIMULATE = r"""
import json, sys
import numpy as np
import fmpy
from fmpy.fmi1 import FMICallException
fmu, umid, p, dbg = sys.argv[1], float(sys.argv[2]), float(sys.argv[3]), sys.argv[4] == "1"
inp = np.array([(0.0, 0.2), (0.5, 0.2), (0.5, umid), (1.0, umid)],
               dtype=[("time", float), ("u", float)])
out = {}
try:
    r = fmpy.simulate_fmu(fmu, input=inp, start_values={"p": p}, stop_time=1.0,
                          output_interval=0.1, debug_logging=dbg)
    out.update(rows=len(r), time=r["time"].tolist(), y=r["y"].tolist())
except FMICallException as e:
    out.update(exc="FMICallException", msg=str(e), status=e.status)
except Exception as e:
    out.update(exc=type(e).__name__, msg=str(e))
sys.stdout.flush()
print("RESULT " + json.dumps(out))
"""

TWO_INSTANCES = r"""
import ctypes, json, sys
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave, fmi2Boolean, fmi2Terminated
fmu = sys.argv[1]
md = read_model_description(fmu)
d = extract(fmu)
vr = {v.name: v.valueReference for v in md.modelVariables}
def make(name, p):
    s = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName=name)
    s.instantiate(loggingOn=False)
    s.setReal([vr["p"]], [p])
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode(); s.exitInitializationMode()
    return s
def terminated(s):
    b = fmi2Boolean(0)
    st = s.fmi2GetBooleanStatus(s.component, fmi2Terminated, ctypes.byref(b))
    return st, bool(b.value)
a, b = make("a", 1.0), make("b", 2.0)
a.setReal([vr["u"]], [0.25]); b.setReal([vr["u"]], [0.5])
t, h = 0.0, 0.1
for _ in range(4):
    a.doStep(t, h); b.doStep(t, h); t += h
out = {"ya": a.getReal([vr["y"]])[0], "yb": b.getReal([vr["y"]])[0]}
b.setReal([vr["u"]], [3.0])
try:
    b.doStep(t, h); out["b_error"] = None
except FMICallException as e:
    out["b_error"] = e.status
a.doStep(t, h)  # raises if the error of b leaked into a
out["ya2"] = a.getReal([vr["y"]])[0]
out["a_terminated"] = terminated(a)
out["b_terminated"] = terminated(b)
b.setReal([vr["u"]], [0.5])
try:  # a further step after the fmi2Error
    b.doStep(t, h); out["b_after"] = b.getReal([vr["y"]])[0]
except FMICallException as e:
    out["b_after"] = "status %d" % e.status
for s in (a, b):
    s.terminate(); s.freeInstance()
sys.stdout.flush()
print("RESULT " + json.dumps(out))
"""

MISSING_INNER = r"""
import json, os, sys
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
fmu = sys.argv[1]
md = read_model_description(fmu)
d = extract(fmu)
os.remove(os.path.join(d, "binaries", "linux64", md.coSimulation.modelIdentifier + "_pythonfmu.so"))
s = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier,
              instanceName="x")
try:
    s.instantiate(loggingOn=False); out = {"instantiated": True}
except Exception as e:
    out = {"instantiated": False, "msg": str(e)}
sys.stdout.flush()
print("RESULT " + json.dumps(out))
"""

DEBUG_LOGGING = r"""
import json, sys
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
fmu = sys.argv[1]
md = read_model_description(fmu)
d = extract(fmu)
def init(name, on, categories):
    s = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName=name)
    s.instantiate(loggingOn=False)
    if on is not None:
        s.setDebugLogging(on, categories)
    s.setupExperiment(startTime=0.0); s.enterInitializationMode()
    print("BEGIN", name, flush=True)
    s.exitInitializationMode()
    print("END", name, flush=True)
    s.terminate(); s.freeInstance()
init("off", None, [])
init("on", True, [])
init("cat_all", True, ["logAll"])
init("cat_warn", True, ["logStatusWarning"])
init("on_off", False, [])
print("RESULT {}")
"""

VALIDATE = r"""
import json, sys
from fmpy.validation import validate_fmu
print("RESULT " + json.dumps(validate_fmu(sys.argv[1])))
"""

COSIM = r"""
import json, sys
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimManipulator import CosimManipulator
from libcosimpy.CosimObserver import CosimObserver
from libcosimpy.CosimSlave import CosimLocalSlave
log_output_level(CosimLogLevel.ERROR)
ex = CosimExecution.from_step_size(int(1e8))  # 0.1 s
idx = ex.add_local_slave(CosimLocalSlave(fmu_path=sys.argv[1], instance_name="probe"))
refs = {v.name.decode(): v.reference for v in ex.slave_variables(idx)}
obs = CosimObserver.create_last_value(); ex.add_observer(obs)
man = CosimManipulator.create_override(); ex.add_manipulator(man)
ex.real_initial_value(idx, refs["u"], 0.2)
out = {"ok": [], "y": []}
for _ in range(5):
    out["ok"].append(ex.step())
    out["y"].append(obs.last_real_values(idx, [refs["y"]])[0])
man.slave_real_values(idx, [refs["u"]], [2.0])
out["bad"] = [ex.step(), ex.step()]
from libcosimpy.CosimEnums import CosimExecutionState
out["state"] = CosimExecutionState(ex.status().state).name
sys.stdout.flush()
print("RESULT " + json.dumps(out))
"""

# setReal / doStep / getReal n times (u = 0.1, h = 1 ms), five repetitions of n; the
# fastest repetition's time per iteration, and y after each repetition
BENCH = r"""
import json, sys, time
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
fmu, n = sys.argv[1], int(sys.argv[2])
md = read_model_description(fmu)
d = extract(fmu)
vr = {v.name: v.valueReference for v in md.modelVariables}
s = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier,
              instanceName="bench")
s.instantiate(loggingOn=False)
s.setupExperiment(startTime=0.0); s.enterInitializationMode(); s.exitInitializationMode()
u, y, h = [vr["u"]], [vr["y"]], 1e-3
best, ys, t = float("inf"), [], 0.0
for rep in range(5):
    t0 = time.perf_counter()
    for _ in range(n):
        s.setReal(u, [0.1]); s.doStep(t, h); s.getReal(y); t += h
    best = min(best, (time.perf_counter() - t0) / n)
    ys.append(s.getReal(y)[0])
s.terminate(); s.freeInstance()
print("RESULT " + json.dumps({"us_per_iter": best * 1e6, "y": ys}))
"""


def run(code: str, *args, timeout: float = 120) -> tuple[dict, str]:
    """Run a driver in a fresh interpreter; return (its RESULT json, stdout+stderr)."""
    r = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code), *map(str, args)],
        capture_output=True,
        text=True,
        timeout=timeout,
    )
    text = r.stdout + r.stderr
    lines = [ln for ln in r.stdout.splitlines() if ln.startswith("RESULT ")]
    assert r.returncode == 0 and lines, f"driver failed (rc={r.returncode}):\n{text[-4000:]}"
    return json.loads(lines[-1][len("RESULT ") :]), text


def build_probe_fmus(tmp: Path) -> tuple[Path, Path]:
    """Build the probe slave with pythonfmu in the folder ``tmp``: (raw pythonfmu FMU,
    wrapped copy)."""
    (tmp / f"{MID}.py").write_text(SLAVE)
    subprocess.run(
        [
            sys.executable,
            "-c",
            "import sys; from pythonfmu.builder import FmuBuilder; "
            "FmuBuilder.build_FMU(sys.argv[1], dest=sys.argv[2])",
            str(tmp / f"{MID}.py"),
            str(tmp / "build"),
        ],
        cwd=tmp,
        check=True,
        capture_output=True,
        text=True,
        timeout=120,
    )
    built = tmp / "build" / f"{MID}.fmu"
    raw, wrapped = tmp / "raw" / f"{MID}.fmu", tmp / "wrapped" / f"{MID}.fmu"
    for p in (raw, wrapped):
        p.parent.mkdir()
        shutil.copy(built, p)
    wrap_fmu(wrapped)
    return raw, wrapped


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    """(raw pythonfmu FMU, wrapped copy)."""
    return build_probe_fmus(tmp_path_factory.mktemp("shim"))


def simulate(fmu, umid=0.3, p=1.0, debug=False):
    return run(SIMULATE, fmu, umid, p, int(debug))


# --- packaging -------------------------------------------------------------------------


def test_zip_layout_and_idempotence(fmus, tmp_path):
    raw, wrapped = fmus
    so, inner = f"binaries/linux64/{MID}.so", f"binaries/linux64/{MID}{INNER_SUFFIX}"
    with zipfile.ZipFile(raw) as zr, zipfile.ZipFile(wrapped) as zw:
        assert zw.testzip() is None
        assert set(zw.namelist()) == set(zr.namelist()) | {inner}
        for name in zr.namelist():  # every other entry unchanged
            if name != so:
                assert zw.read(name) == zr.read(name), name
        assert zw.read(inner) == zr.read(so)
        assert zw.read(so) != zr.read(so)
        shim = zw.read(so)
        assert (zw.getinfo(so).external_attr >> 16) & 0o111
    again = tmp_path / "again.fmu"
    shutil.copy(wrapped, again)
    wrap_fmu(again, MID)
    with zipfile.ZipFile(again) as za:
        assert sorted(za.namelist()) == sorted(zipfile.ZipFile(wrapped).namelist())
        assert za.read(inner) == zipfile.ZipFile(raw).read(so)
        lib = tmp_path / "shim.so"
        lib.write_bytes(za.read(so))
    assert len(shim) > 0
    dll = ctypes.CDLL(str(lib))  # loading the shim alone does not load the inner library
    for name in (
        "GetTypesPlatform GetVersion SetDebugLogging Instantiate FreeInstance "
        "SetupExperiment EnterInitializationMode ExitInitializationMode Terminate "
        "Reset GetReal GetInteger GetBoolean GetString SetReal SetInteger SetBoolean "
        "SetString GetFMUstate SetFMUstate FreeFMUstate SerializedFMUstateSize "
        "SerializeFMUstate DeSerializeFMUstate GetDirectionalDerivative "
        "SetRealInputDerivatives GetRealOutputDerivatives DoStep CancelStep GetStatus "
        "GetRealStatus GetIntegerStatus GetBooleanStatus GetStringStatus"
    ).split():
        assert hasattr(dll, "fmi2" + name), name
    dll.fmi2GetVersion.restype = ctypes.c_char_p
    dll.fmi2GetTypesPlatform.restype = ctypes.c_char_p
    assert dll.fmi2GetVersion() == b"2.0" and dll.fmi2GetTypesPlatform() == b"default"


def test_missing_compiler_is_a_clear_error(fmus, tmp_path):
    f = tmp_path / "x.fmu"
    shutil.copy(fmus[0], f)
    before = f.read_bytes()
    with pytest.raises(RuntimeError, match="(?i)install"):
        wrap_fmu(f, cc="no-such-cc-xyz")
    assert f.read_bytes() == before


def test_missing_inner_library_is_logged(fmus):
    out, text = run(MISSING_INNER, fmus[1])
    assert out["instantiated"] is False
    assert "[ERROR] cannot load" in text and INNER_SUFFIX in text  # with the dlerror text


# --- behaviour under fmpy.simulate_fmu (debug_logging=False) ---------------------------


def test_unwrapped_baseline_reproduces_the_problem(fmus):
    """pythonfmu alone: no message, Discard, silently truncated result."""
    out, text = simulate(fmus[0], umid=2.0)
    assert "exc" not in out and out["rows"] < 11
    assert "SHIMPROBE-ERROR" not in text


def test_a_dostep_error_raises_and_is_printed(fmus):
    out, text = simulate(fmus[1], umid=2.0)
    assert out["exc"] == "FMICallException" and out["status"] == 3, out
    assert "fmi2DoStep" in out["msg"]
    assert "[ERROR] SHIMPROBE-ERROR u=2.0" in text


def test_b_negative_parameter_fails_initialization(fmus):
    out, text = simulate(fmus[1], umid=0.3, p=-1.0)
    assert out["exc"] == "FMICallException" and out["status"] == 3, out
    assert "fmi2ExitInitializationMode" in out["msg"]
    assert "[ERROR] SHIMPROBE-PARAM p=-1.0 must be >= 0" in text


def test_c_warning_printed_once_and_run_completes(fmus):
    out, text = simulate(fmus[1], umid=0.7)
    assert "exc" not in out and out["rows"] == 11
    assert text.count("SHIMPROBE-WARN") == 1 and "[WARNING] SHIMPROBE-WARN u=0.7" in text


def test_d_normal_run_equals_unwrapped(fmus):
    raw, _ = simulate(fmus[0])
    wrapped, text = simulate(fmus[1])
    assert wrapped["rows"] == raw["rows"] == 11
    assert wrapped["time"] == raw["time"] and wrapped["y"] == raw["y"]
    assert "SHIMPROBE" not in text


def test_e_ok_messages_only_with_debug_logging(fmus):
    _, quiet = simulate(fmus[1], debug=False)
    _, loud = simulate(fmus[1], debug=True)
    assert "SHIMPROBE-OK" not in quiet
    assert "[OK] SHIMPROBE-OK initialized with p=1.0" in loud


def test_e_set_debug_logging_is_honoured(fmus):
    _, text = run(DEBUG_LOGGING, fmus[1])
    seen = {}
    for block in text.split("BEGIN ")[1:]:
        name, _, rest = block.partition("\n")
        seen[name] = "SHIMPROBE-OK" in rest.split("END ")[0]
    assert seen == {"off": False, "on": True, "cat_all": True, "cat_warn": False, "on_off": False}


def test_f_percent_survives(fmus):
    _, text = simulate(fmus[1], umid=2.0)
    assert "exceeds 100% of the limit" in text and "%%" not in text
    _, text = simulate(fmus[1], umid=0.7)
    assert "above 50% at" in text


def test_g_two_instances_are_independent(fmus):
    out, text = run(TWO_INSTANCES, fmus[1])
    assert out["ya"] == pytest.approx(4 * 0.1 * 1.0 * 0.25)
    assert out["yb"] == pytest.approx(4 * 0.1 * 2.0 * 0.5)
    assert out["b_error"] == 3
    assert out["ya2"] == pytest.approx(5 * 0.1 * 0.25)  # a unaffected by b's error
    assert out["a_terminated"] == [0, False]
    # pythonfmu sets fmi2Terminated after a failed do_step; forwarded unchanged
    assert out["b_terminated"] == [0, True]
    # pythonfmu does not refuse further steps after the error
    assert out["b_after"] == pytest.approx(out["yb"] + 0.1 * 2.0 * 0.5)
    assert text.count("SHIMPROBE-ERROR") == 1


def test_h_fmpy_validation(fmus):
    problems, _ = run(VALIDATE, fmus[1])
    assert problems == []


def test_i_libcosim(fmus):
    pytest.importorskip("libcosimpy")
    out, text = run(COSIM, fmus[1])
    assert out["ok"] == [True] * 5
    assert out["y"] == pytest.approx([0.02 * k for k in range(1, 6)])
    assert out["bad"] == [False, False]  # reported as failures, no crash
    assert "ERROR" in out["state"]
    assert "SHIMPROBE-ERROR" in text


def test_bench_loop_wrapped_equals_unwrapped(fmus):
    """The loop benchmarks/shim_overhead.py times gives the same outputs through the shim
    as without it (the same pythonfmu code path: exact), and y' = p u integrated by
    forward Euler (p = 1, u = 0.1, h = 1 ms): y = 0.1 k n h after repetition k, to the
    rounding of k n additions of 1e-4 (each within eps/2 of the running sum)."""
    n = 200
    raw, _ = run(BENCH, fmus[0], n)
    wrapped, _ = run(BENCH, fmus[1], n)
    assert wrapped["y"] == raw["y"]
    exact = [0.1 * k * n * 1e-3 for k in range(1, 6)]
    assert raw["y"] == pytest.approx(exact, rel=rounding(5 * n), abs=0)
