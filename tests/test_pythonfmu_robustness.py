"""The pythonfmu FMU in any process and from any input (issue 17):

- several runs of both heating modes, in any order, in one Python process (fmpy unpacks
  each run into a new folder and deletes it afterwards), and the process then exits
  normally (no ``os._exit``);
- huge inputs and steps: fmi2Error, and the message names what the user set;
- corrupted serialized states (random byte and field mutations, fixed seed) through
  fmpy's deSerializeFMUstate/setFMUstate: fmi2Error with a message, never fmi2Fatal,
  and the previous state is kept;
- a C host that loads, runs, frees and unloads (dlclose) the FMU 20 times exits 0, also
  under valgrind (slow).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

from hsvcs.fmu.slave import MessageLog, SlaveCore, Status

MIXED = r"""
import json, sys
import numpy as np
from fmpy import simulate_fmu
fmu, order = sys.argv[1], sys.argv[2].split(",")
out = []
for mode in order:
    r = simulate_fmu(fmu, start_values={"heating": mode, "alpha": 0.01}, stop_time=0.02,
                     output_interval=1e-3, output=["tip_displacement", "T_wall_mean"])
    out.append([mode, r["tip_displacement"].tolist(), r["T_wall_mean"].tolist()])
print("RESULT " + json.dumps(out), flush=True)
"""  # and a normal exit: pythonfmu's teardown runs


def _run(code: str, *args: str, cwd: Path, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-c", code, *args], cwd=cwd, capture_output=True, text=True,
        timeout=timeout,
    )  # fmt: skip


@pytest.mark.parametrize(
    "order",
    ["prescribed,aerodynamic,aerodynamic,prescribed", "aerodynamic,prescribed,aerodynamic"],
)
def test_both_heating_modes_in_any_order_in_one_process(fmu_path, tmp_path, order):
    r = _run(MIXED, str(fmu_path), order, cwd=tmp_path)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-3000:]
    assert "[ERROR]" not in r.stdout + r.stderr, r.stdout + r.stderr
    runs = json.loads(r.stdout.split("RESULT ", 1)[1])
    assert [m for m, _, _ in runs] == order.split(",")
    by_mode: dict[str, list] = {}
    for mode, tip, wall in runs:
        by_mode.setdefault(mode, []).append((tip, wall))
    for mode, results in by_mode.items():
        # the same code path on the same inputs: every run of a mode gives the same numbers
        assert all(res == results[0] for res in results), mode
        assert max(abs(v) for v in results[0][0]) > 0, mode
    # and the two modes are really different models (the computed field heats the wall)
    assert by_mode["aerodynamic"][0][1] != by_mode["prescribed"][0][1]


@pytest.mark.parametrize(
    ("name", "value", "h", "said"),
    [
        ("delta_T", 1e308, 1e-3, "input 'delta_T' = 1e+308 K makes the step matrix overflow"),
        ("delta_T", -1e308, 1e-3, "input 'delta_T' = -1e+308 K makes the step matrix overflow"),
        ("q_inf", 1e100, 1e-3, "input 'q_inf' = 1e+100 Pa makes the step matrix overflow"),
        (None, None, 1e303, "communication step size h = 1e+303 s makes the step matrix overflow"),
    ],
)
def test_overflow_messages_say_what_the_user_set(name, value, h, said):
    log = MessageLog()
    core = SlaveCore(log)
    assert core.initialize() == Status.OK
    assert core.step(0.0, 1e-3) == Status.OK
    before, t_before = core.x.copy(), core.time
    if name is not None:
        core.set_input(name, value)
    log.take()
    assert core.step(core.time, h) == Status.ERROR
    errors = [m for s, m in log.take() if s == Status.ERROR]
    assert len(errors) == 1 and said in errors[0], errors
    assert "internal error" not in errors[0] and "the state is kept" in errors[0]
    assert (core.x == before).all() and core.time == t_before
    # the margin is a number or, where A itself overflows (delta_T = 1e308), NaN: no exception
    margin = core.stability_margin()
    if name == "delta_T":
        assert margin != margin


STATES = r"""
import json, math, random, sys
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave
fmu, heating, seed, n = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
md = read_model_description(fmu)
vr = {v.name: v.valueReference for v in md.modelVariables}
msgs = []
def logger(env, name, status, category, message):
    msgs.append((status, message.decode()))
f = FMU2Slave(guid=md.guid, unzipDirectory=extract(fmu),
              modelIdentifier=md.coSimulation.modelIdentifier, instanceName="s")
f.instantiate(callbacks=None, loggingOn=False)
import fmpy.fmi2 as F
f.setupExperiment(startTime=0.0)
f.enterInitializationMode()
f.setString([vr["heating"]], [heating])
f.setReal([vr["alpha"]], [0.01])
f.exitInitializationMode()
for k in range(5):
    f.doStep(k * 1e-3, 1e-3)
out = [vr["tip_displacement"], vr["T_wall_mean"]]
s0 = f.getFMUstate()
good = bytes(f.serializeFMUstate(s0))
ref = f.getReal(out)
rng = random.Random(seed)
LEAVES = [math.nan, math.inf, -1e308, 1e308, -1, 0, 2**70, "x", None, True, [], {}, [1.0] * 3]
def leaves(o, path=()):
    if isinstance(o, dict):
        for k, v in o.items():
            yield from leaves(v, path + (k,))
    elif isinstance(o, list) and o:
        for i, v in enumerate(o):
            yield from leaves(v, path + (i,))
    yield path
def mutate():
    if rng.random() < 0.5:
        b = bytearray(good)
        for _ in range(rng.randint(1, 8)):
            b[rng.randrange(len(b))] = rng.randrange(256)
        return bytes(b)
    st = json.loads(good)
    paths = [p for p in leaves(st) if p]
    p = rng.choice(paths)
    o = st
    for k in p[:-1]:
        o = o[k]
    if rng.random() < 0.2 and isinstance(o, dict):
        del o[p[-1]]
    else:
        o[p[-1]] = rng.choice(LEAVES)
    return json.dumps(st).encode()
res = {"rejected": 0, "accepted": 0, "bad": []}
for i in range(n):
    data = mutate()
    f.setFMUstate(s0)
    try:
        s = f.deSerializeFMUstate(data)
    except FMICallException as e:
        res["bad"].append(f"deserialize status {e.status}")
        continue
    try:
        f.setFMUstate(s)
        res["accepted"] += 1
    except FMICallException as e:
        if e.status != 3:
            res["bad"].append(f"setFMUstate status {e.status}")
        res["rejected"] += 1
        if f.getReal(out) != ref:
            res["bad"].append(f"mutation {i}: the previous state was not kept")
    f.freeFMUstate(s)
# the instance still works: back to the good state, one more step
f.setFMUstate(s0)
f.doStep(5e-3, 1e-3)
res["final"] = f.getReal(out)
f.freeFMUstate(s0)
f.terminate()
f.freeInstance()
print("RESULT " + json.dumps(res), flush=True)
"""


@pytest.mark.parametrize("heating", ["prescribed", "aerodynamic"])
def test_corrupted_states_are_rejected_and_the_state_is_kept(fmu_path, tmp_path, heating):
    r = _run(STATES, str(fmu_path), heating, "17", "150", cwd=tmp_path)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-3000:]
    res = json.loads(r.stdout.split("RESULT ", 1)[1])
    assert res["bad"] == [], res["bad"]
    assert res["rejected"] >= 100, res  # most mutations break the JSON or a field
    assert all(v == v for v in res["final"])
    assert "previous state is kept" in r.stdout + r.stderr


LIBPYTHON = Path(sysconfig.get_config_var("LIBDIR") or "") / (
    sysconfig.get_config_var("LDLIBRARY") or ""
)
CYCLES = 20
VALGRIND_SUPPRESSIONS = """{
   ld.so-is_dst-strncmp-reads-whole-words
   Memcheck:Addr8
   fun:strncmp
   fun:is_dst
}
"""


@pytest.fixture(scope="module")
def cycle_host(tmp_path_factory, fmu_path, alpha_job) -> dict:
    if not LIBPYTHON.is_file():
        pytest.skip(f"this Python has no shared libpython ({LIBPYTHON})")
    d = tmp_path_factory.mktemp("unload")
    job = alpha_job(fmu_path, d, 0.001, [0.0005 * k for k in range(21)])
    env = {
        "HOME": os.environ.get("HOME", "/root"),
        "OPENBLAS_NUM_THREADS": "1",
        "LD_PRELOAD": str(LIBPYTHON),
        "PATH": str(Path(sys.executable).parent) + ":/usr/bin:/bin",
    }
    return {"exe": job["exe"], "job": job["job"], "out": job["out"], "env": env, "dir": d}


def test_load_run_free_unload_20_times_then_exit_0(cycle_host):
    h = cycle_host
    cmd = [str(h["exe"]), "--cycles", str(CYCLES), str(h["job"]), str(h["out"])]
    r = subprocess.run(cmd, env=h["env"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]  # was 134, "free(): corrupted unsorted chunks"
    assert len(h["out"].read_text().splitlines()) == 21


@pytest.mark.slow
def test_load_run_free_unload_20_times_under_valgrind(cycle_host):
    """No invalid read, write or free (uninitialised-value reports are off: CPython's own
    allocator noise), including pythonfmu's teardown at exit (about 100 s)."""
    if shutil.which("valgrind") is None:
        pytest.skip("valgrind is not installed")
    h = cycle_host
    supp = h["dir"] / "ldso.supp"
    supp.write_text(VALGRIND_SUPPRESSIONS)
    cmd = [
        "valgrind", "--error-exitcode=99", "--undef-value-errors=no",
        f"--suppressions={supp}", str(h["exe"]), "--cycles", str(CYCLES), str(h["job"]),
        str(h["out"]),
    ]  # fmt: skip
    env = {**h["env"], "PYTHONMALLOC": "malloc"}
    r = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr[-5000:]
    assert "ERROR SUMMARY: 0 errors" in r.stderr


def test_the_fmu_runtime_does_not_load_scipy_uarray():
    """The FMU's runtime imports no module that loads scipy's ``_uarray`` (scipy.fft, via
    scipy.optimize): the interpreter reads its objects after freeing them when a host
    finalizes Python at exit (the valgrind unload test above sees it)."""
    code = (
        "import sys, hsvcs.fmu.slave, hsvcs.fmu.heating\n"
        "print(sorted(m for m in sys.modules if 'uarray' in m or m.startswith('scipy.fft')))\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert r.stdout.strip() == "[]", r.stdout
