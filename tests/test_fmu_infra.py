"""FMI infrastructure of the HSVControlSurface FMU, exercised through fmpy.

The FMU is built once per session by ``build_fmu.py`` in a subprocess (the
``fmu_path`` fixture of conftest.py). Low-level calls use fmpy.fmi2.FMU2Slave
(``Inst``, tests/fmu_instance.py).
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu

import fmu_instance
from fmu_instance import DISCARD, ERROR, FATAL, OK, WARNING
from hsvcs.analysis.boundary import flutter_point
from hsvcs.fmu.slave import A_85KFT, Q_START
from hsvcs.model.atmosphere import THESIS_ALTITUDE_M, standard_atmosphere
from hsvcs.model.system import load_model
from tolerance import rounding

ROOT = Path(__file__).resolve().parents[1]
PY = sys.executable
RIGID = ("alpha", "alpha_dot", "alpha_ddot", "h_dot", "h_ddot")


@pytest.fixture(scope="session")
def built(fmu_path, tmp_path_factory) -> dict[str, Any]:
    """The built FMU, its model description and its extraction (once per session)."""
    md = read_model_description(str(fmu_path))
    d = tmp_path_factory.mktemp("fmu_x")
    return {
        "fmu": fmu_path,
        "md": md,
        "dir": extract(str(fmu_path), str(d)),
        "vr": {v.name: v for v in md.modelVariables},
    }


@pytest.fixture(scope="session")
def model():
    """The default model (square plate), as the FMU loads it without parameters."""
    return load_model(None)


class Inst(fmu_instance.Inst):
    """A Co-Simulation instance that must initialize: exitInitializationMode's fmi2Error
    raises FMICallException (as in fmpy)."""

    raise_init_errors = True


def real_outputs(built) -> list[str]:
    return [
        v.name for v in built["md"].modelVariables if v.causality == "output" and v.type == "Real"
    ]


def manoeuvre(t: float) -> dict[str, float]:
    """Rigid pitch/plunge with consistent derivatives plus a heating ramp (SI)."""
    w1, w2 = 2 * math.pi * 1.5, 2 * math.pi * 0.8
    a0, h0 = math.radians(1.0), 0.05
    return {
        "alpha": a0 * math.sin(w1 * t),
        "alpha_dot": a0 * w1 * math.cos(w1 * t),
        "alpha_ddot": -a0 * w1**2 * math.sin(w1 * t),
        "h_dot": h0 * w2 * math.cos(w2 * t),
        "h_ddot": -h0 * w2**2 * math.sin(w2 * t),
        "delta_T": 300.0 / 1.8 * t / 20.0,
    }


def run(inst: Inst, nsteps: int, h: float = 1e-3, record: list[str] | None = None) -> np.ndarray:
    out = []
    for _ in range(nsteps):
        inst.set(**manoeuvre(inst.t))
        assert inst.step(h) == OK, inst.messages
        out.append(inst.get(record or real_outputs(inst.b)))
    return np.array(out)


# ---------------------------------------------------------------------------
# modelDescription
# ---------------------------------------------------------------------------


def test_validate_fmu_is_clean(built):
    assert validate_fmu(str(built["fmu"])) == []


def test_model_description_quality(built):
    md = built["md"]
    cs = md.coSimulation
    assert cs.canGetAndSetFMUstate and cs.canSerializeFMUstate
    de = md.defaultExperiment
    assert (float(de.startTime), float(de.stopTime), float(de.stepSize)) == (0.0, 20.0, 1e-3)
    units = {u.name: u for u in md.unitDefinitions}
    assert (
        units["N.m"].baseUnit.kg == 1
        and units["N.m"].baseUnit.m == 2
        and units["N.m"].baseUnit.s == -2
    )
    assert units["Pa"].baseUnit.m == -1 and units["rad/s2"].baseUnit.rad == 1
    degF = {d.name: d for d in units["K"].displayUnits}["degF"]
    assert (degF.factor, degF.offset) == (1.8, -459.67)
    # modal quantities of mass-normalized modes: kg^(1/2), not expressible as a BaseUnit
    assert units["m.kg0.5"].baseUnit is None and units["N/kg0.5"].baseUnit is None
    vr = built["vr"]
    assert vr["q_modal[1]"].unit == "m.kg0.5" and vr["Q[1]"].unit == "N/kg0.5"
    assert "q_1'' + ... = Q_1" in vr["Q[1]"].description
    for v in md.modelVariables:
        assert v.description, v.name
        if v.type == "Real":
            unit = v.unit or (v.declaredType.unit if v.declaredType else None)
            assert unit in units, v.name
    assert vr["delta_T"].displayUnit == "degF"
    # (fmpy 0.3.32 does not parse relativeQuantity on variables; read the XML)
    import xml.etree.ElementTree as ET

    root = ET.fromstring(zipfile.ZipFile(built["fmu"]).read("modelDescription.xml"))
    dT = root.find("ModelVariables/ScalarVariable[@name='delta_T']/Real")
    assert dT.get("relativeQuantity") == "true"
    assert float(vr["mach"].min) == 1.0 and float(vr["q_inf"].min) == 0.0
    assert float(vr["piston_order"].max) == 3
    # start values: Mach 12 at 85,000 ft (ISO 2533 via ambiance)
    ambiance = pytest.importorskip("ambiance")
    atm = ambiance.Atmosphere(25908.0)
    # 16-digit literals against the ISA formulas (about 8 libm calls and operations):
    # rounding(16)
    assert float(vr["a_inf"].start) == pytest.approx(float(atm.speed_of_sound[0]), rel=rounding(16))
    assert float(vr["q_inf"].start) == pytest.approx(
        0.7 * float(atm.pressure[0]) * 144.0, rel=rounding(16)
    )
    assert float(vr["mach"].start) == 12.0 and float(vr["delta_T"].start) == 0.0


def test_declared_ranges_are_the_documented_limits(built):
    """min/max in modelDescription.xml are the limits of docs/model.md §10, written
    here from the document: 0 < taper <= 1, |sweep| < 60 deg, plate_thickness > 0,
    piston_order 1..3, 0 <= n_modes <= terms^2 <= 14^2, |alpha| <= pi/2, mach >= 1,
    q_inf >= 0, a_inf > 0 (an XML range cannot say "exclusive": see the next test)."""
    vr = built["vr"]
    rng = lambda name: tuple(None if x is None else float(x) for x in (vr[name].min, vr[name].max))
    assert rng("taper") == (0.0, 1.0)
    # the limits in radians, from degrees: a rounding or two
    assert rng("sweep") == pytest.approx((-math.pi / 3, math.pi / 3), rel=rounding(2))
    assert rng("plate_thickness") == (0.0, None)
    assert rng("piston_order") == (1.0, 3.0)
    assert rng("n_modes") == (0.0, 196.0)
    assert rng("alpha") == pytest.approx((-math.pi / 2, math.pi / 2), rel=rounding(2))
    assert rng("mach") == (1.0, None) and rng("q_inf") == (0.0, None)
    assert rng("a_inf") == (0.0, None)


@pytest.mark.parametrize(
    "params,accepted",
    [
        ({"taper": 1.0}, True),  # (0, 1]: 1 is allowed, 0 is not
        ({"taper": 0.0}, False),
        ({"sweep": math.radians(59.9)}, True),  # |sweep| < 60 deg
        ({"sweep": math.pi / 3}, False),
        ({"sweep": -math.pi / 3}, False),
        ({"plate_thickness": 0.0}, False),  # > 0
        ({"piston_order": 1}, True),
        ({"piston_order": 0}, False),
        ({"n_modes": 0}, True),  # 0 = the full Ritz basis
    ],
)
def test_the_running_fmu_applies_the_documented_bounds(built, params, accepted):
    inst = Inst(built, "bounds", init=False)
    try:
        inst.initialize(params)
        status = OK
    except FMICallException as e:
        status = e.status
    name, value = next(iter(params.items()))
    if accepted:
        assert status == OK and inst.step() == OK, inst.messages
    else:
        assert status == ERROR
        assert any(
            f"parameter '{name}' = {value!r} is outside the allowed range" in m
            for _, m in inst.messages
        ), inst.messages
    inst.free()


@pytest.mark.parametrize(
    "inputs,fragment",
    [
        ({"mach": 35.0}, "mach * thickness_ratio = 1.176 > 1: piston theory loses accuracy"),
        ({"alpha": 0.1}, "|mach * alpha| = 1.2 > 1: piston theory loses accuracy"),
    ],
    ids=["mach_thickness", "mach_alpha"],
)
def test_piston_theory_accuracy_warning(built, inputs, fragment):
    """M tau_w > 1 or |M alpha| > 1: one fmi2Warning message (the step returns fmi2Warning,
    which fmpy accepts), none while the condition holds, again when it returns."""
    inst = Inst(built, "acc")
    run(inst, 5)
    assert not inst.new_messages()
    inst.set(**inputs)
    assert inst.step() == WARNING
    msgs = inst.new_messages()
    assert [s for s, m in msgs] == [WARNING] and fragment in msgs[0][1], msgs
    assert "reported once until the condition clears" in msgs[0][1]
    for _ in range(5):  # still outside: warned once
        inst.set(**inputs)
        assert inst.step() == OK
    assert not inst.new_messages()
    assert all(math.isfinite(y) for y in inst.get(real_outputs(built)))
    inst.set(mach=12.0)
    run(inst, 5)  # back in range: steps go on
    assert not inst.new_messages()
    inst.set(**inputs)  # a new episode: warned again
    assert inst.step() == WARNING
    assert [s for s, m in inst.new_messages()] == [WARNING]
    inst.free()


def test_model_structure(built):
    md = built["md"]
    deps = {u.variable.name: {d.name for d in u.dependencies} for u in md.outputs}
    init = {u.variable.name: {d.name for d in u.dependencies} for u in md.initialUnknowns}
    n = sum(1 for name in deps if name.startswith("Q["))
    assert set(deps) == set(init) == {v.name for v in md.modelVariables if v.causality == "output"}
    for name in ["tip_displacement"] + [f"q_modal[{k}]" for k in range(1, n + 1)]:
        assert deps[name] == set() and init[name] == set(), name  # state only
    load = {"alpha", "alpha_dot", "h_dot", "mach", "q_inf", "a_inf"}
    assert deps["lift"] == deps["pivot_moment"] == load
    assert deps["Q[1]"] == load | {"alpha_ddot", "h_ddot"}
    assert deps["stability_margin"] == {"mach", "q_inf", "a_inf", "delta_T"}
    assert deps["buckled"] == {"delta_T"}
    params = {v.name for v in md.modelVariables if v.causality == "parameter"}
    assert init["lift"] == load | params


def test_dependencies_match_the_model(built, model):
    """Declared direct dependencies agree with D and with the delta_T dependence of C, D;
    A is affine in delta_T with the slope the FMU steps with."""
    n = model.n
    A, B, C, D = model.state_space(12.0, Q_START, A_85KFT, 0.0)
    A2, B2, C2, D2 = model.state_space(12.0, Q_START, A_85KFT, 50.0)
    assert np.array_equal(B, B2) and np.array_equal(C, C2) and np.array_equal(D, D2)
    # two sums of the same few terms: rounding(8) of their absolute values, entry by entry
    KT = model.thermal_state_matrix()
    assert np.all(np.abs(A2 - (A + 50.0 * KT)) <= rounding(8) * (np.abs(A) + 50.0 * np.abs(KT)))
    deps = {u.variable.name: {d.name for d in u.dependencies} for u in built["md"].outputs}
    rows = {
        "tip_displacement": 0,
        "lift": n + 1,
        "pivot_moment": n + 2,
        **{f"Q[{k}]": k for k in range(1, min(n, 8) + 1)},
    }
    for name, r in rows.items():
        for j, inp in enumerate(RIGID):
            if inp not in deps[name]:
                assert D[r, j] == 0.0, (name, inp)
    assert not np.any(C[1 : n + 1])  # Q: inputs only
    assert not np.any(D[0])  # tip: state only


# ---------------------------------------------------------------------------
# running
# ---------------------------------------------------------------------------

FRESH = r"""
import importlib.abc, importlib.util, json, sys
sys.path[:] = [p for p in sys.path if 'fmu_src' not in p and p not in ('', '.')]
import numpy, scipy, scipy.linalg, fmpy, fmpy.simulation, fmpy.fmi2, fmpy.model_description
assert importlib.util.find_spec('hsvcs') is None, 'hsvcs must not be importable in the host'
# (pythonfmu is installed here, but the FMU embeds its own)
assert importlib.util.find_spec('pythonfmu') is not None
allowed = set(sys.stdlib_module_names) | {'numpy', 'scipy', '_hsvcs_fmu', 'pythonfmu',
                                          'HSVControlSurface'}
class Block(importlib.abc.MetaPathFinder):
    # fail imports of anything but stdlib/numpy/scipy made by code inside the FMU
    def find_spec(self, name, path, target=None):
        if name.split('.')[0] in allowed:
            return None
        f = sys._getframe(1)
        while f is not None and f.f_code.co_filename.startswith('<frozen'):
            f = f.f_back
        if f is not None and '/resources/' in f.f_code.co_filename:
            raise ImportError(f'{f.f_code.co_filename} imports {name!r}: the FMU may only '
                              f'need numpy and scipy')
        return None
sys.meta_path.insert(0, Block())
sys.modules.pop('pythonfmu', None)
res = fmpy.simulate_fmu(sys.argv[1], stop_time=0.2, output_interval=1e-3,
                        start_values={'alpha': 0.01}, output=['tip_displacement', 'lift'])
import _hsvcs_fmu as hsvcs, pythonfmu
print(json.dumps({'hsvcs': hsvcs.__file__, 'pythonfmu': pythonfmu.__file__,
                  'tip': res['tip_displacement'].tolist(), 'lift': res['lift'].tolist()}))
"""


def test_simulates_in_a_fresh_process(built, tmp_path):
    r = subprocess.run(
        [PY, "-c", FRESH, str(built["fmu"])],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    out = json.loads(r.stdout.strip().splitlines()[-1])
    assert "fmu_src" not in out["hsvcs"] and "resources" in out["hsvcs"]  # embedded package
    assert "resources" in out["pythonfmu"]
    tip, lift = np.array(out["tip"]), np.array(out["lift"])
    assert len(tip) == 201 and np.isfinite(tip).all() and np.abs(tip).max() > 0
    assert lift[0] > 0


def test_fmu_contents(built):
    names = zipfile.ZipFile(built["fmu"]).namelist()
    assert "resources/_hsvcs_fmu/fmu/slave.py" in names
    assert "resources/_hsvcs_fmu/analysis/response.py" in names
    assert not any(n.startswith("resources/_hsvcs_fmu/fmu/scripts") for n in names)
    assert (
        "resources/HSVControlSurface.py" in names
        and "binaries/linux64/HSVControlSurface.so" in names
    )
    assert not any("__pycache__" in n or n.endswith(".pyc") for n in names)


def test_get_set_state_rollback(built):
    inst = Inst(built)
    run(inst, 300)
    s = inst.fmu.getFMUstate()
    t0 = inst.t
    a = run(inst, 200)
    inst.fmu.setFMUstate(s)
    inst.t = t0
    b = run(inst, 200)
    inst.fmu.freeFMUstate(s)
    assert np.array_equal(a, b)
    inst.free()


def test_serialize_into_second_instance(built):
    i1 = Inst(built, "first")
    run(i1, 300)
    blob = i1.fmu.serializeFMUstate(s := i1.fmu.getFMUstate())
    i1.fmu.freeFMUstate(s)
    state = json.loads(blob)
    assert state["format"] == "hsvcs.fmu.state" and len(state["x"]) > 0
    # second instance with other parameters: the state carries the parameters
    i2 = Inst(built, "second", params={"plate_thickness": 0.05})
    s2 = i2.fmu.deSerializeFMUstate(blob)
    i2.fmu.setFMUstate(s2)
    i2.fmu.freeFMUstate(s2)
    i2.t = i1.t
    names = real_outputs(built)
    assert i2.get(names) == i1.get(names)
    assert np.array_equal(run(i1, 200), run(i2, 200))
    i1.free()
    i2.free()


def test_invalid_state_and_access_errors_keep_the_instance(built):
    """Foreign state bytes and mistyped accesses: fmi2Error with a message, no fmi2Fatal,
    state kept."""
    inst = Inst(built)
    ref = Inst(built, "ref")
    run(inst, 50)
    run(ref, 50)
    inst.new_messages()
    bad = inst.fmu.deSerializeFMUstate(b"not a state")
    with pytest.raises(FMICallException) as e:
        inst.fmu.setFMUstate(bad)
    assert e.value.status == ERROR
    inst.fmu.freeFMUstate(bad)
    assert any(s == ERROR and "previous state is kept" in m for s, m in inst.new_messages())
    with pytest.raises(FMICallException):
        inst.fmu.getInteger([inst.vr["lift"].valueReference])  # wrong type
    assert any(s == ERROR and "get_integer" in m for s, m in inst.new_messages())
    assert np.array_equal(run(inst, 20), run(ref, 20))


def test_load_free_load_again(built):
    def two_runs() -> list[np.ndarray]:
        insts = [Inst(built, f"inst{k}") for k in range(2)]
        res = [run(i, 100, record=["tip_displacement", "lift"]) for i in insts]
        for i in insts:
            i.free()
        return res

    first = two_runs()
    second = two_runs()
    assert np.array_equal(first[0], first[1])
    assert np.array_equal(first[0], second[0]) and np.array_equal(first[1], second[1])


def test_instances_with_different_parameters_do_not_interfere(built):
    names = ["tip_displacement", "lift", "Q[1]", "q_modal[1]", "stability_margin"]
    alone_a = run(Inst(built, "a"), 150, record=names)
    alone_b = run(
        Inst(built, "b", params={"plate_thickness": 0.05, "n_modes": 4}), 150, record=names
    )
    a = Inst(built, "a2")
    b = Inst(built, "b2", params={"plate_thickness": 0.05, "n_modes": 4})
    ra, rb = [], []
    for _ in range(150):  # interleaved
        ra.append(run(a, 1, record=names)[0])
        rb.append(run(b, 1, record=names)[0])
    assert np.array_equal(np.array(ra), alone_a) and np.array_equal(np.array(rb), alone_b)
    assert not np.allclose(alone_a, alone_b)
    assert b.get(["q_modal[5]"]) == [0.0]  # beyond n_modes = 4


def test_outputs_feed_through_without_a_step(built):
    inst = Inst(built)
    lift0 = inst.get(["lift"])[0]
    inst.set(alpha=0.02)
    assert inst.get(["lift"])[0] != lift0  # direct feedthrough, no doStep
    assert inst.get(["tip_displacement"]) == [0.0]


# ---------------------------------------------------------------------------
# bad inputs
# ---------------------------------------------------------------------------

BAD = [
    # (inputs, step, expected status, message fragment)
    ({"alpha": float("nan")}, 1e-3, ERROR, "input 'alpha' = nan is not a finite number"),
    ({"mach": float("inf")}, 1e-3, ERROR, "input 'mach' = inf is not a finite number"),
    ({"h_ddot": float("-inf")}, 1e-3, ERROR, "input 'h_ddot' = -inf is not a finite number"),
    ({"mach": 0.5}, 1e-3, ERROR, "input 'mach' = 0.5 is outside the allowed range [1, inf)"),
    (
        {"q_inf": -10.0},
        1e-3,
        ERROR,
        "input 'q_inf' = -10.0 is outside the allowed range [0, inf) Pa",
    ),
    ({"a_inf": 0.0}, 1e-3, ERROR, "input 'a_inf' = 0.0 is outside the allowed range (0, inf) m/s"),
    ({"a_inf": -300.0}, 1e-3, ERROR, "input 'a_inf' = -300.0 is outside"),
    (
        {"alpha": 2.0},
        1e-3,
        ERROR,
        "input 'alpha' = 2.0 is outside the allowed range [-1.5708, 1.5708] rad",
    ),
    ({}, 0.0, ERROR, "communication step size h = 0.0 s is not allowed"),
    ({}, -1e-3, ERROR, "communication step size h = -0.001 s is not allowed"),
    ({"mach": 1.5}, 1e-3, WARNING, "input 'mach' = 1.5 is below 2: piston theory is not valid"),
]


@pytest.mark.parametrize("bad,h,status,fragment", BAD, ids=[b[3][:40] for b in BAD])
def test_bad_input(built, bad, h, status, fragment):
    names = real_outputs(built)
    ref = Inst(built, "ref")
    inst = Inst(built, "bad")
    run(ref, 20)
    run(inst, 20)
    before = inst.get(names)
    inst.new_messages()
    inst.set(**bad)
    st = inst.step(h)
    msgs = inst.new_messages()
    assert st == status
    assert any(fragment in m for _, m in msgs), msgs
    assert any(s == status for s, _ in msgs), msgs
    if status == ERROR:
        assert "returns fmi2Error, the state is kept" in " ".join(m for _, m in msgs)
        assert inst.get(["tip_displacement", "q_modal[1]"]) == [
            before[0],
            before[names.index("q_modal[1]")],
        ]
        # the next valid step works and continues from the kept state
        t = inst.t
        inst.set(
            **{
                "mach": 12.0,
                "q_inf": float(built["vr"]["q_inf"].start),
                "a_inf": float(built["vr"]["a_inf"].start),
                **manoeuvre(t),
            }
        )
        ref.set(**manoeuvre(t))
        assert inst.step(1e-3) == OK and ref.step(1e-3) == OK
        assert inst.get(names) == ref.get(names)
    ref.free()
    inst.free()


def test_buckling_warning_and_flag(built, model):
    inst = Inst(built)
    tb = model.buckling_t_ref
    assert tb is not None and tb > 0
    run(inst, 5)
    assert not inst.get_bool("buckled")
    inst.new_messages()
    inst.set(delta_T=1.01 * tb)
    assert inst.get_bool("buckled")
    assert inst.step() == WARNING
    msgs = inst.new_messages()
    assert any(
        s == WARNING and "buckling temperature" in m and "'delta_T'" in m for s, m in msgs
    ), msgs
    assert inst.step() == OK and not inst.new_messages()  # warned once
    inst.set(delta_T=0.0)
    assert not inst.get_bool("buckled") and inst.step() == OK
    inst.free()


def test_shipped_config_by_name(built):
    """config = the name of a configuration shipped in the FMU, or its path: the same model."""
    from importlib import resources

    shipped = Path(str(resources.files("hsvcs") / "data"))  # the installed package's copy
    names = ["tip_displacement", "lift", "Q[1]", "stability_margin"]
    by_name = run(Inst(built, "name", params={"config": "taper_075_sweep_5"}), 50, record=names)
    by_path = run(
        Inst(built, "path", params={"config": str(shipped / "taper_075_sweep_5.toml")}),
        50,
        record=names,
    )
    square = run(Inst(built, "square"), 50, record=names)
    assert np.array_equal(by_name, by_path) and not np.allclose(by_name, square)


@pytest.mark.parametrize(
    "params,fragment",
    [
        (
            {"config": "no_such_config.toml"},
            "parameter 'config' = 'no_such_config.toml' is neither a file nor a shipped",
        ),
        ({"config": "BADTOML"}, "cannot load the model (parameter 'config'"),
        ({"n_modes": 30}, "cannot load the model (parameter 'config' = '', 'n_modes' = 30)"),
        ({"temperature_profile": "hot"}, "parameter 'temperature_profile' = 'hot' is not allowed"),
        ({"piston_order": 5}, "parameter 'piston_order' = 5 is outside the allowed range [1, 3]"),
        (
            {"plate_thickness": -0.01},
            "parameter 'plate_thickness' = -0.01 is outside the allowed range",
        ),
        ({"taper": 1.5}, "parameter 'taper' = 1.5 is outside the allowed range (0, 1]"),
        (
            {"sweep": 1.2},
            "parameter 'sweep' = 1.2 is outside the allowed range (-1.0472, 1.0472) rad",
        ),
    ],
)
def test_bad_configuration(built, tmp_path, params, fragment):
    if params.get("config") == "BADTOML":
        bad = tmp_path / "bad.toml"
        bad.write_text("this is = = not toml [\n")
        params = {"config": str(bad)}
    inst = Inst(built, "cfg", init=False)
    with pytest.raises(FMICallException) as e:  # exitInitializationMode: fmi2Error
        inst.initialize(params)
    assert e.value.status == ERROR
    msgs = inst.new_messages()
    assert any(s == ERROR and fragment in m for s, m in msgs), msgs
    assert inst.step() == ERROR  # and so is every step
    assert any("returns fmi2Error" in m for _, m in inst.new_messages())
    # recovery: fmi2Reset, valid parameters, next step works
    inst.fmu.reset()
    inst.initialize()
    assert inst.step() == OK
    inst.free()


PROBE_RUN = r"""
import json, sys
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave
fmu = sys.argv[1]
md = read_model_description(fmu)
f = FMU2Slave(guid=md.guid, unzipDirectory=extract(fmu), modelIdentifier="Probe",
              instanceName="probe")
f.instantiate()
f.setupExperiment(startTime=0.0)
f.enterInitializationMode()
f.exitInitializationMode()
statuses = []
for u in (0.0, 1.0, 2.0):
    f.setReal([0], [u])
    try:
        f.doStep(0.0, 0.1)
        statuses.append(0)
    except FMICallException as e:
        statuses.append(e.status)
print(json.dumps(statuses))   # no fmi2FreeInstance after fmi2Fatal (FMI 2.0 forbids it)
"""


def test_pythonfmu_status_mapping(tmp_path):
    """Documents pythonfmu 0.7: do_step False -> fmi2Discard; an exception -> fmi2Fatal.

    Runs in a subprocess: after the exception pythonfmu 0.7.0 has released the
    Python objects of the instance but keeps using them, and the host later
    crashes (seen as a segfault in the garbage collector). This is why the slave
    never lets an exception escape a step.
    """
    src = tmp_path / "Probe.py"
    src.write_text(
        textwrap.dedent("""
        from pythonfmu import Fmi2Slave, Fmi2Causality, Real
        class Probe(Fmi2Slave):
            def __init__(self, **kw):
                super().__init__(**kw)
                self.u = 0.0
                self.register_variable(Real("u", causality=Fmi2Causality.input))
            def do_step(self, t, h):
                if self.u == 1.0:
                    return False
                if self.u == 2.0:
                    raise ValueError("boom")
                return True
        """)
    )
    r = subprocess.run(
        [
            PY,
            "-c",
            "from pythonfmu.builder import FmuBuilder;"
            f"FmuBuilder.build_FMU({str(src)!r}, dest={str(tmp_path)!r})",
        ],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 0, r.stderr
    r = subprocess.run(
        [PY, "-c", PROBE_RUN, str(tmp_path / "Probe.fmu")],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert json.loads(r.stdout.strip().splitlines()[0]) == [OK, DISCARD, FATAL], r.stdout + r.stderr


@pytest.mark.parametrize("h,t_end", [(1e-4, 0.03), (1e-3, 0.2), (1e-2, 0.5)])
def test_accuracy_against_solve_ivp_with_held_inputs(built, model, h, t_end):
    """Tip displacement of the manoeuvre with heating (from 100 K) against solve_ivp
    (rtol 1e-10) on the same model with the inputs held over each step (ZOH)."""
    from scipy.integrate import solve_ivp

    n = model.n
    inst = Inst(built)
    x = np.zeros(2 * n)
    tip, tip_ref = [], []
    nsteps = int(round(t_end / h))
    for k in range(nsteps):
        m = manoeuvre(k * h)
        m["delta_T"] += 100.0
        inst.set(**m)
        assert inst.step(h) == OK
        tip.append(inst.get(["tip_displacement"])[0])
        A, B, C, D = model.state_space(12.0, Q_START, A_85KFT, m["delta_T"])
        u = np.array([m[r] for r in RIGID])
        sol = solve_ivp(
            lambda t, y, A=A, B=B, u=u: A @ y + B @ u,
            (0.0, h),
            x,
            method="DOP853",
            rtol=1e-10,
            atol=1e-16,
        )
        x = sol.y[:, -1]
        tip_ref.append(C[0] @ x + D[0] @ u)
    tip, tip_ref = np.array(tip), np.array(tip_ref)
    peak = np.abs(tip_ref).max()
    assert peak > 0
    assert np.abs(tip - tip_ref).max() <= 1e-8 * peak
    inst.free()


# ---------------------------------------------------------------------------
# consistency with the p-method
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("t_ref", [0.0, 100.0])
def test_free_response_agrees_with_the_p_method(built, model, t_ref):
    """At a fixed delta_T, 3 % above the flutter Mach of the p-method (constant altitude
    85,000 ft, q = gamma p M^2 / 2) the free response to a small disturbance grows, 3 %
    below it decays, and stability_margin changes sign between them.

    Disturbance: a plunge-velocity burst h_dot = 0.1 m/s sin(2 pi f t) of 10 cycles at the
    p-method's flutter frequency f (a pulse would mostly excite the well-damped first mode),
    then zero rigid inputs. The run lasts long enough for the growth rate of the frozen
    eigenvalues at +-3 % to change the amplitude by e^0.3 between the first and the last
    second; late in the run the envelope follows that rate."""
    fp = flutter_point(model, t_ref, THESIS_ALTITUDE_M)
    assert fp.kind == "flutter"
    p, _, a, _ = standard_atmosphere(THESIS_ALTITUDE_M)
    gamma = model.config.discretization.gamma

    def condition(factor: float) -> tuple[float, float, float]:
        mach = factor * fp.mach
        return mach, 0.5 * gamma * p * mach**2, a

    rates = {
        f: float(np.linalg.eigvals(model.state_matrix(*condition(f), t_ref)).real.max())
        for f in (0.97, 1.03)
    }
    assert rates[0.97] < 0.0 < rates[1.03]
    h = 2e-3
    nsteps = int(math.ceil((1.0 + 0.3 / min(abs(r) for r in rates.values())) / h))
    t = h * np.arange(1, nsteps + 1)
    burst = 10.0 / fp.frequency_hz

    def envelope(t0: float, t1: float) -> float:
        return float(np.abs(tip[(t > t0) & (t <= t1)]).max())

    for factor, rate in rates.items():
        mach, q, a_inf = condition(factor)
        inst = Inst(
            built,
            f"M{factor}",
            inputs={"mach": mach, "q_inf": q, "a_inf": a_inf, "delta_T": t_ref},
        )
        margin = inst.get(["stability_margin"])[0]
        assert margin == pytest.approx(-rate, rel=1e-9)
        tip = np.empty(nsteps)
        for k in range(nsteps):
            tk = k * h
            inst.set(
                h_dot=0.1 * math.sin(2 * math.pi * fp.frequency_hz * tk) if tk < burst else 0.0
            )
            assert inst.step(h) == OK
            tip[k] = inst.get(["tip_displacement"])[0]
        inst.free()
        T = t[-1]
        ratio = envelope(T - 1.0, T) / envelope(0.0, 1.0)
        if factor > 1.0:
            assert margin < 0.0 and ratio > 1.0  # grows: flutter
        else:
            assert margin > 0.0 and ratio < 1.0  # decays
        late_rate = math.log(envelope(T - 1.0, T) / envelope(T - 3.0, T - 2.0)) / 2.0
        assert late_rate == pytest.approx(rate, rel=0.25)


def test_variables_doc_table_is_generated_from_the_fmu(fmu_path):
    # docs/variables.md's FMU table is hsvcs.build.variables_table of the built FMU, not
    # hand-written (python build_fmu.py --variables-doc regenerates it)
    from hsvcs import build

    text = (ROOT / build.DEFAULT_VARIABLES_DOC).read_text()
    i, j = text.index(build.TABLE_START), text.index(build.TABLE_END)
    assert text[i + len(build.TABLE_START) : j].strip() == build.variables_table(fmu_path).strip()


def test_variables_doc_table_rows_have_seven_cells_and_pipes_are_escaped():
    # GitHub Markdown: a bare | ends a cell (|mach * alpha| once broke the mach row); \| is |
    import re

    from hsvcs.build import DEFAULT_VARIABLES_DOC, TABLE_END, TABLE_START, _cell

    text = (ROOT / DEFAULT_VARIABLES_DOC).read_text()
    table = text[text.index(TABLE_START) + len(TABLE_START) : text.index(TABLE_END)]
    for row in table.strip().splitlines():
        assert len(re.split(r"(?<!\\)\|", row)) == 9, row  # 7 cells between 8 bars
    assert _cell("abs: |mach * alpha| > 1") == r"abs: \|mach * alpha\| > 1"


COEXIST = r"""
import json, sys
from fmpy import simulate_fmu
import hsvcs.model.system                                     # the host's own package first
res = simulate_fmu(sys.argv[1], stop_time=0.05, output=['tip_displacement'])
from hsvcs.analysis.boundary import flutter_point      # still the host's, after the FMU ran
import hsvcs, _hsvcs_fmu
print(json.dumps({'host': hsvcs.__file__, 'fmu': _hsvcs_fmu.__file__,
                  'M': flutter_point(hsvcs.model.system.load_model(None), 0.0).mach}))
"""


def test_fmu_and_host_package_coexist_in_one_process(built, tmp_path):
    # An FMU loaded into a Python host runs its embedded copy (_hsvcs_fmu) and leaves the
    # host's hsvcs alone, before and after the FMU's unzip directory is removed.
    r = subprocess.run(
        [PY, "-c", COEXIST, str(built["fmu"])],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr[-3000:]
    out = json.loads(r.stdout.strip().splitlines()[-1])
    assert "fmu_src" in out["host"] and "resources" in out["fmu"]
    assert 40 < out["M"] < 80
