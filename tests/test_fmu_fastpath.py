"""The shim's C fast path of the pythonfmu FMU (issue 21; hsvcs.fmu.fastpath, fmi2_shim.c).

Two paths of the same FMU in one process: an instance whose shim serves fmi2SetReal,
fmi2DoStep and fmi2GetReal in C (the default) and one with HSVCS_FMU_FASTPATH=0 (every
call in the Python slave, which steps through the same compiled runtime). The fast path
only does what the slave's compiled path does, so the two must agree bit for bit -- every
output, status and message -- over the shipped scenarios and the unusual cases: warnings
that start and clear, an invalid input, FMU state get/set, fmi2Reset with another
parameter, two instances side by side, a host that reads the other variables. Each test
also counts the steps that reached the Python slave, so that a fast path that silently
never arms fails.
"""

from __future__ import annotations

import re
import sys
from collections import Counter
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from fmpy import extract, read_model_description

import fmu_instance
from hsvcs.fmu import compiled, fastpath
from hsvcs.validation.scenarios import SCENARIOS, SIGNALS, Scenario

OK, WARNING, ERROR = fmu_instance.OK, fmu_instance.WARNING, fmu_instance.ERROR
H = 1e-3


@pytest.fixture(scope="module")
def built(fmu_path, tmp_path_factory) -> dict[str, Any]:
    md = read_model_description(str(fmu_path))
    return {
        "fmu": fmu_path,
        "md": md,
        "dir": extract(str(fmu_path), str(tmp_path_factory.mktemp("fastpath"))),
        "vr": {v.name: v for v in md.modelVariables},
    }


@pytest.fixture(autouse=True)
def _compiled(monkeypatch):
    """The fast path needs the compiled runtime (the suite may force the Python path)."""
    monkeypatch.delenv(compiled.FORCE_ENV, raising=False)
    monkeypatch.delenv(fastpath.ENV, raising=False)


def count_python_steps(monkeypatch) -> Counter:
    """From now on: the steps that reach SlaveCore.step, by instance name (the FMU runs its
    embedded copy of hsvcs in this process; every copy's class is counted)."""
    counts: Counter = Counter()
    names = [n for n in sys.modules if re.fullmatch(r"_hsvcs_fmu(__\d+)?\.fmu\.slave", n)]
    assert names, "no FMU instance was made in this process yet"
    for n in names:
        cls = sys.modules[n].SlaveCore
        orig = cls.step

        def step(self, t, h, _orig=orig):
            counts[self._log.__self__.instance_name] += 1
            return _orig(self, t, h)

        monkeypatch.setattr(cls, "step", step)
    return counts


class Inst(fmu_instance.Inst):
    """An instance on the fast path (``fast``) or with every call in Python."""

    def __init__(self, built, name, fast: bool, monkeypatch, **kw) -> None:
        if fast:
            monkeypatch.delenv(fastpath.ENV, raising=False)
        else:
            monkeypatch.setenv(fastpath.ENV, "0")
        try:
            super().__init__(built, name, **kw)
        finally:
            monkeypatch.delenv(fastpath.ENV, raising=False)
        self.in_vrs = [self.vr[n].valueReference for n in SIGNALS]
        self.out_names = [
            v.name
            for v in built["md"].modelVariables
            if v.causality == "output" and v.type == "Real"
        ]

    def row(self, u, names: list[str] | None = None) -> tuple[int, list[float]]:
        """setReal(all inputs), doStep, getReal(``names``, default: every Real output)."""
        self.fmu.setReal(self.in_vrs, list(u))
        st = self.step(H)
        return st, self.get(names or self.out_names)


def pair(built, monkeypatch, params=None, inputs=None, tag=""):
    """(fast, python) instances named ``fast<tag>``, ``python<tag>``, initialized alike."""
    return (
        Inst(built, f"fast{tag}", True, monkeypatch, params=params, inputs=inputs),
        Inst(built, f"python{tag}", False, monkeypatch, params=params, inputs=inputs),
    )


def fast_outputs(inst: Inst) -> list[str]:
    """The outputs the shim serves (tip, Q[k], lift, pivot_moment, q_modal[k])."""
    return [
        n
        for n in inst.out_names
        if n in ("tip_displacement", "lift", "pivot_moment") or n.startswith(("Q[", "q_modal["))
    ]


def run_both(a: Inst, b: Inst, rows, names=None, every=None) -> list[Any]:
    """The rows through both instances; asserts identical statuses, outputs (bits) and
    messages at every step. ``every``: read every Real output each ``every`` steps."""
    trace = []
    for k, u in enumerate(rows):
        want = a.out_names if every and k % every == 0 else names
        ra, rb = a.row(u, want), b.row(u, want)
        assert ra[0] == rb[0], (k, ra[0], rb[0], a.messages, b.messages)
        assert np.array_equal(np.array(ra[1]), np.array(rb[1]), equal_nan=True), k
        ma, mb = a.new_messages(), b.new_messages()
        assert ma == mb, k
        trace.append((ra, ma))
    return trace


def scenario_rows(scn: Scenario) -> list[list[float]]:
    _, U = scn.input_table()
    return [list(r) for r in U]


SHIPPED = [s for s in SCENARIOS.values() if s.config_file is None]


@pytest.mark.parametrize("scn", SHIPPED, ids=[s.name for s in SHIPPED])
def test_every_scenario_is_bit_identical_with_and_without_the_fast_path(built, monkeypatch, scn):
    params = dict(scn.parameters)
    rows = scenario_rows(scn)
    a, b = pair(built, monkeypatch, params, dict(zip(SIGNALS, rows[0], strict=True)))
    assert a.init_status == b.init_status != ERROR
    assert a.new_messages() == b.new_messages()
    counts = count_python_steps(monkeypatch)
    trace = run_both(a, b, rows, names=fast_outputs(a), every=50)
    assert all(st != ERROR for (st, _), _ in trace)
    # the Python instance steps every row in Python; the fast one a few times (the first
    # step, the warnings that start or clear, the steps after a host's other reads)
    assert counts["python"] == len(rows)
    assert 1 <= counts["fast"] <= len(rows) // 50 + 40, counts


def ramp_rows(n: int) -> Iterator[list[float]]:
    """Nine inputs (SIGNALS order) at a held condition with a delta_T ramp and a pitch
    oscillation: Mach 12 at 85,000 ft."""
    from hsvcs.fmu.variables import A_85KFT, P_85KFT

    q = 0.5 * 1.4 * P_85KFT * 12.0**2
    for k in range(n):
        a = 0.01 * np.sin(0.05 * k)
        yield [a, 0.5 * np.cos(0.05 * k), -0.025 * a, 0.0, 0.0, 12.0, q, A_85KFT, 0.2 * k]


def test_warnings_that_start_and_clear_mid_run_are_logged_alike(built, monkeypatch):
    """M tau_w past 1, |M alpha| past 1, delta_T past buckling: each starts and clears; the
    fast path hands every changed step to the slave, which logs the same messages."""
    rows = []
    base = list(ramp_rows(1))[0]
    for k in range(120):
        mach = 1.5 + 0.55 * k if k < 60 else 34.0 - 0.55 * (k - 60)
        u = list(base)
        u[SIGNALS.index("alpha")] = 0.12 if 30 <= k < 50 else 0.01
        u[SIGNALS.index("mach")] = mach
        u[SIGNALS.index("delta_T")] = 200.0 if 70 <= k < 80 else 20.0
        rows.append(u)
    a, b = pair(built, monkeypatch, inputs=dict(zip(SIGNALS, rows[0], strict=True)))
    assert a.new_messages() == b.new_messages()
    trace = run_both(a, b, rows, names=fast_outputs(a))
    warned = [k for k, ((st, _), _) in enumerate(trace) if st == WARNING]
    assert len(warned) >= 4


@pytest.mark.parametrize(
    "params",
    [None, {"heating": "aerodynamic"}, {"aero_theory": "local"}],
    ids=["prescribed", "aero", "local"],
)
def test_an_invalid_input_or_step_mid_run_is_refused_and_the_state_kept(built, monkeypatch, params):
    rows = list(ramp_rows(60))
    iq, im, ia = SIGNALS.index("q_inf"), SIGNALS.index("mach"), SIGNALS.index("alpha")
    bad = {20: (iq, -1.0), 21: (iq, float("nan")), 30: (im, 0.5)}  # mach < 1: out of range
    if params and params.get("aero_theory") == "local":
        bad[35] = (ia, 0.9)  # 52 degrees at Mach 12: the shock detaches
    for k, (i, v) in bad.items():
        rows[k] = list(rows[k])
        rows[k][i] = v
    a, b = pair(built, monkeypatch, params, inputs=dict(zip(SIGNALS, rows[0], strict=True)))
    names = fast_outputs(a)
    assert a.new_messages() == b.new_messages()
    trace = []
    for k, u in enumerate(rows):
        ra, rb = a.row(u, names), b.row(u, names)
        assert ra[0] == rb[0] and np.array_equal(ra[1], rb[1]), k
        ma, mb = a.new_messages(), b.new_messages()
        assert ma == mb
        trace.append((ra, ma))
        if k == 40:  # h = 0 is not a step; then h = 1 ms again
            assert a.step(0.0) == b.step(0.0) == ERROR
            assert a.new_messages() == b.new_messages() != []
    for k in bad:
        (st, y), msgs = trace[k]
        assert st == ERROR and "the state is kept" in msgs[-1][1], msgs
        assert np.array_equal(y, trace[k - 1][0][1])  # the last valid outputs
        assert k + 1 in bad or trace[k + 1][0][0] != ERROR


@pytest.mark.parametrize("params", [None, {"heating": "aerodynamic"}], ids=["prescribed", "aero"])
def test_fmu_state_get_and_set_mid_run(built, monkeypatch, params):
    rows = list(ramp_rows(90))
    a, b = pair(built, monkeypatch, params, inputs=dict(zip(SIGNALS, rows[0], strict=True)))
    names = fast_outputs(a)
    first = run_both(a, b, rows[:30], names)
    sa, sb = a.fmu.getFMUstate(), b.fmu.getFMUstate()
    # the whole state (time, x, inputs, held condition, warnings, field) byte for byte
    assert a.fmu.serializeFMUstate(sa) == b.fmu.serializeFMUstate(sb)
    t0 = a.t
    later = run_both(a, b, rows[30:60], names)
    a.fmu.setFMUstate(sa)
    b.fmu.setFMUstate(sb)
    a.t = b.t = t0
    again = run_both(a, b, rows[30:60], names)
    assert [r for r, _ in again] == [r for r, _ in later]  # the restored state continues
    # serialized and restored into the other instance too
    blob = a.fmu.serializeFMUstate(sa)
    s2 = b.fmu.deSerializeFMUstate(blob)
    b.fmu.setFMUstate(s2)
    a.fmu.setFMUstate(sa)
    a.t = b.t = t0
    run_both(a, b, rows[30:90], names)
    s3, s4 = a.fmu.getFMUstate(), b.fmu.getFMUstate()
    assert a.fmu.serializeFMUstate(s3) == b.fmu.serializeFMUstate(s4)
    a.fmu.freeFMUstate(s3)
    b.fmu.freeFMUstate(s4)
    for inst, s in ((a, sa), (b, sb)):
        inst.fmu.freeFMUstate(s)
    b.fmu.freeFMUstate(s2)
    assert first


def test_a_parameter_set_after_reset(built, monkeypatch):
    """fmi2Reset makes a new Python slave: it finds the shim's block again."""
    rows = list(ramp_rows(60))
    a, b = pair(built, monkeypatch, inputs=dict(zip(SIGNALS, rows[0], strict=True)))
    names = fast_outputs(a)
    run_both(a, b, rows[:20], names)
    counts = count_python_steps(monkeypatch)
    for inst in (a, b):
        if inst is b:  # the new slave reads the switch again
            monkeypatch.setenv(fastpath.ENV, "0")
        inst.fmu.reset()
        monkeypatch.delenv(fastpath.ENV, raising=False)
        inst.t = 0.0
        inst.initialize({"heating": "aerodynamic", "damping_ratio": 0.01},
                        dict(zip(SIGNALS, rows[0], strict=True)))  # fmt: skip
    assert a.init_status == b.init_status != ERROR
    assert a.new_messages() == b.new_messages()
    run_both(a, b, rows, names, every=10)
    assert counts["python"] == len(rows) and 1 <= counts["fast"] <= len(rows) // 10 + 2, counts


def test_two_fast_instances_in_one_process(built, monkeypatch):
    r1, r2 = list(ramp_rows(80)), [list(r) for r in ramp_rows(80)]
    for r in r2:
        r[SIGNALS.index("alpha")] *= -2.0
    a1, b1 = pair(built, monkeypatch, inputs=dict(zip(SIGNALS, r1[0], strict=True)), tag="1")
    a2, b2 = pair(built, monkeypatch, inputs=dict(zip(SIGNALS, r2[0], strict=True)), tag="2")
    names = fast_outputs(a1)
    counts = count_python_steps(monkeypatch)
    for u1, u2 in zip(r1, r2, strict=True):
        run_both(a1, b1, [u1], names)
        run_both(a2, b2, [u2], names)
    assert a1.get(names) != a2.get(names)
    # each fast one steps in Python once, to arm
    assert counts == {"python1": 80, "python2": 80, "fast1": 1, "fast2": 1}, counts


def test_the_shim_offers_its_block_only_while_it_instantiates(built, monkeypatch):
    a = Inst(built, "fast", True, monkeypatch)
    lib = Path(built["dir"]) / "binaries" / "linux64" / "HSVControlSurface.so"
    assert fastpath.attach(lib) is None  # loaded, but no instantiation runs now
    assert fastpath.attach(Path(built["dir"]) / "resources" / compiled.LIBRARY) is None
    assert fastpath.attach(Path(built["dir"]) / "nowhere.so") is None
    monkeypatch.setenv(fastpath.ENV, "0")
    assert not fastpath.enabled()
    a.free()


def test_a_host_that_reads_the_inputs_too_stays_on_the_fast_path(built, monkeypatch):
    """libcosim reads every variable each step: the inputs are served from the block, the
    other variables (parameters, stability_margin, wall temperatures) by the slave."""
    rows = list(ramp_rows(40))
    a, b = pair(built, monkeypatch, inputs=dict(zip(SIGNALS, rows[0], strict=True)))
    counts = count_python_steps(monkeypatch)
    run_both(a, b, rows, names=[*SIGNALS, *fast_outputs(a), *SIGNALS[:2]])
    assert counts == {"python": 40, "fast": 1}, counts
    run_both(a, b, rows, names=[*fast_outputs(a), "T_wall_max", "stability_margin"])
    assert counts == {"python": 80, "fast": 40}, counts  # the first step of these in C


_PLAIN_DRIVER = """
import json, os, sys
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave
d, rows, ins, names = sys.argv[1], json.loads(sys.argv[2]), sys.argv[3], sys.argv[4]
md = read_model_description(os.path.join(d, "modelDescription.xml"))
vr = {v.name: v.valueReference for v in md.modelVariables}
f = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier="HSVControlSurface",
              instanceName="plain")
f.instantiate(); f.setupExperiment(startTime=0.0); f.enterInitializationMode()
f.exitInitializationMode()
mod = [m for n, m in sys.modules.items() if n.startswith("_hsvcs_fmu") and n.endswith(".slave")]
steps = [0]
orig = mod[0].SlaveCore.step
def step(self, t, h):
    steps[0] += 1
    return orig(self, t, h)
mod[0].SlaveCore.step = step
in_vrs, out_vrs = [vr[n] for n in ins.split(",")], [vr[n] for n in names.split(",")]
out, t = [], 0.0
for r in rows:
    f.setReal(in_vrs, r)
    f.doStep(t, 1e-3)
    out.append(f.getReal(out_vrs))
    t += 1e-3
print(json.dumps({"steps": steps[0], "y": [[v.hex() for v in y] for y in out]}), flush=True)
os._exit(0)  # pythonfmu's own library writes into freed memory at exit (docs/fmu.md)
"""


def test_a_pythonfmu_binary_without_the_shim_steps_in_python_alike(built, monkeypatch, tmp_path):
    """The FMU with pythonfmu's own library as its binary (as plain pythonfmu builds it):
    no block to find, every call in Python, the same outputs bit for bit."""
    import json
    import shutil
    import subprocess

    d = tmp_path / "plain"
    shutil.copytree(built["dir"], d)
    lib = d / "binaries" / "linux64"
    shutil.copy(lib / "HSVControlSurface_pythonfmu.so", lib / "HSVControlSurface.so")
    rows = [[float(v) for v in r] for r in ramp_rows(30)]
    a = Inst(built, "fast", True, monkeypatch, inputs=dict(zip(SIGNALS, rows[0], strict=True)))
    names = fast_outputs(a)
    want = [a.row(u, names)[1] for u in rows]
    env = {k: v for k, v in __import__("os").environ.items() if k != compiled.FORCE_ENV}
    r = subprocess.run(
        [sys.executable, "-c", _PLAIN_DRIVER, str(d), json.dumps(rows), ",".join(SIGNALS),
         ",".join(names)],
        capture_output=True, text=True, timeout=300, env={**env, "OPENBLAS_NUM_THREADS": "1"},
    )  # fmt: skip
    assert r.returncode == 0, r.stderr[-3000:]
    got = json.loads(r.stdout.strip().splitlines()[-1])
    assert got["steps"] == len(rows)
    assert [[float.fromhex(v) for v in y] for y in got["y"]] == want


def test_local_theory_with_alpha_moving_at_a_held_condition_is_bit_identical(built, monkeypatch):
    """Fig. 15 with aero_theory = 'local': mach, q_inf, a_inf held, alpha moving. alpha
    enters A, so the shim's held comparison (the block's held[3], i_alpha) must call it a
    moving condition exactly as the slave does: a held step there would take the T grid's
    interpolated matrices instead of the moving condition's step, other bits."""
    scn = SCENARIOS["fig15"]
    params = {**scn.parameters, "aero_theory": "local"}
    rows = scenario_rows(scn)[:400]
    a, b = pair(built, monkeypatch, params, dict(zip(SIGNALS, rows[0], strict=True)), "lpt")
    assert a.init_status == b.init_status != ERROR
    counts = count_python_steps(monkeypatch)
    trace = run_both(a, b, rows, names=fast_outputs(a), every=50)
    assert all(st != ERROR for (st, _), _ in trace)
    assert counts["pythonlpt"] == len(rows)
    assert 1 <= counts["fastlpt"] <= len(rows) // 50 + 40, counts


#: what examples/ssp's run_ssp.py records of the surface each step (build_ssp.py's
#: SURFACE_OUTPUTS), and its inputs
RECORDED = ["tip_displacement", "lift", "pivot_moment", "stability_margin", "T_wall_max",
            "T_leading_edge", "delta_T_equivalent"]  # fmt: skip


@pytest.mark.parametrize(
    "params,walls",
    [({"heating": "aerodynamic"}, True), (None, False), ({"aero_theory": "local"}, False)],
    ids=["aero", "prescribed", "local"],
)
def test_a_host_that_records_the_margin_every_step_stays_on_the_fast_path(
    built, monkeypatch, params, walls
):
    """stability_margin (and the computed field's wall temperatures) are served in C by the
    function the slave calls on its compiled path: the same bits, and no step reaches
    Python after the first (prescribed mode: its wall temperatures stay the slave's)."""
    rows = list(ramp_rows(200))
    if params and params.get("heating") == "aerodynamic":
        for r in rows:
            r[SIGNALS.index("delta_T")] = 0.0  # ignored by the computed field (a warning)
    a, b = pair(built, monkeypatch, params, inputs=dict(zip(SIGNALS, rows[0], strict=True)))
    assert a.new_messages() == b.new_messages()
    names = [*SIGNALS, *RECORDED] if walls else [*SIGNALS, *RECORDED[:4]]
    counts = count_python_steps(monkeypatch)
    trace = run_both(a, b, rows, names=names)
    assert all(st != ERROR for (st, _), _ in trace)
    assert all(np.isfinite(y).all() for (_, y), _ in trace)
    assert counts["python"] == len(rows) and counts["fast"] == 1, counts
    if not walls:  # the slave's wall temperatures: every read after a step forwards
        run_both(a, b, rows[:20], names=[*RECORDED])
        assert counts["fast"] == 1 + 19, counts  # the first of these still in C


def test_a_margin_whose_warning_is_due_is_the_slaves(built, monkeypatch):
    """An overflowing A (delta_T = 1e308, past buckling): NaN, and the native FMU's warning
    logged once by the slave on either path; the later reads of NaN are the shim's."""
    rows = list(ramp_rows(30))
    for r in rows[10:20]:
        r[SIGNALS.index("delta_T")] = 1e308
    a, b = pair(built, monkeypatch, inputs=dict(zip(SIGNALS, rows[0], strict=True)))
    a.new_messages(), b.new_messages()
    trace = run_both(a, b, rows, names=["tip_displacement", "stability_margin"])
    margins = [y[1] for (_, y), _ in trace]
    assert all(np.isnan(m) for m in margins[10:20]) and np.isfinite(margins[20:]).all()
    said = [m for _, msgs in trace for _, m in msgs if m.startswith("stability_margin:")]
    assert len(said) == 1 and "is not finite (overflow); the output is NaN" in said[0], said
