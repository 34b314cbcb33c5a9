"""Errors and warnings a user sees with fmpy's plain ``simulate_fmu`` call (no
debug_logging), run in a subprocess as a user would, asserting on what it prints.

A bad configuration or parameter, a NaN/infinite start value or an input outside its
range makes fmpy raise (fmi2Error from fmi2ExitInitializationMode or fmi2DoStep) and the
message, naming the variable, the value and the allowed range, is printed; warnings are
printed once per episode, for start values and for inputs alike.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from hsvcs.model.system import load_model

#: the default plate's buckling T_ref, from the model (the warning must report it)
T_BUCKLING = load_model(None).buckling_t_ref

RUNNER = r"""
import contextlib, io, json, math, sys
import numpy as np
from fmpy import simulate_fmu
fmu, cases = sys.argv[1], json.loads(sys.argv[2])
for name, case in cases.items():
    buf = io.StringIO()
    res = {"name": name}
    with contextlib.redirect_stdout(buf):
        try:
            kw = {"start_values": {k: (float(v) if v in ("nan", "inf") else v)
                                   for k, v in case.get("start", {}).items()},
                  "stop_time": case.get("stop", 0.05), "output_interval": 1e-3}
            if "input" in case:
                names = list(case["input"])
                rows = list(zip(*case["input"].values()))
                kw["input"] = np.array(rows, dtype=[(n, float) for n in names])
            r = simulate_fmu(fmu, **kw)
            res["rows"], res["t_end"] = len(r), float(r["time"][-1])
        except Exception as e:
            res["raised"] = f"{type(e).__name__}: {e}"
    res["printed"] = buf.getvalue()
    print(json.dumps(res), flush=True)
"""

T_STEP = [0.0, 0.02, 0.0201, 0.05]  # an input changes at t = 0.02 s
CASES: dict[str, dict] = {
    "misspelled config": {
        "start": {"config": "sqare"},
        "raise": "fmi2ExitInitializationMode",
        "says": ["parameter 'config' = 'sqare'", "shipped: square"],
    },
    "missing config file": {
        "start": {"config": "/no/such/plate.toml"},
        "raise": "fmi2ExitInitializationMode",
        "says": ["parameter 'config' = '/no/such/plate.toml' is neither a file nor a shipped"],
    },
    "invalid TOML": {
        "start": {"config": "BADTOML"},
        "raise": "fmi2ExitInitializationMode",
        "says": ["cannot load the model", "not valid TOML"],
    },
    "taper 1.5": {
        "start": {"taper": 1.5},
        "raise": "fmi2ExitInitializationMode",
        "says": ["parameter 'taper' = 1.5 is outside the allowed range (0, 1]"],
    },
    "n_modes 500": {
        "start": {"n_modes": 500},
        "raise": "fmi2ExitInitializationMode",
        "says": ["parameter 'n_modes' = 500 is outside the allowed range [0, 196]"],
    },
    "profile": {
        "start": {"temperature_profile": "hot"},
        "raise": "fmi2ExitInitializationMode",
        "says": [
            "parameter 'temperature_profile' = 'hot' is not allowed: allowed 'edge' or 'uniform'"
        ],
    },
    "NaN start": {
        "start": {"alpha": "nan"},
        "raise": "fmi2ExitInitializationMode",
        "says": ["input 'alpha' = nan is not a finite number"],
    },
    "inf start": {
        "start": {"q_inf": "inf"},
        "raise": "fmi2ExitInitializationMode",
        "says": ["input 'q_inf' = inf is not a finite number"],
    },
    "Mach below 1 mid-run": {
        "input": {"time": T_STEP, "mach": [12.0, 12.0, 0.5, 0.5]},
        "raise": "fmi2DoStep",
        "says": ["input 'mach' = 0.5 is outside the allowed range [1, inf)", "returns fmi2Error"],
    },
    "q_inf negative mid-run": {
        "input": {"time": T_STEP, "q_inf": [1e5, 1e5, -1.0, -1.0]},
        "raise": "fmi2DoStep",
        "says": ["input 'q_inf' = -1.0 is outside the allowed range [0, inf) Pa"],
    },
    "a_inf zero mid-run": {
        "input": {"time": T_STEP, "a_inf": [300.0, 300.0, 0.0, 0.0]},
        "raise": "fmi2DoStep",
        "says": ["input 'a_inf' = 0.0 is outside the allowed range (0, inf) m/s"],
    },
    "alpha 2 rad mid-run": {
        "input": {"time": T_STEP, "alpha": [0.0, 0.0, 2.0, 2.0]},
        "raise": "fmi2DoStep",
        "says": ["input 'alpha' = 2.0 is outside the allowed range [-1.5708, 1.5708] rad"],
    },
    "Mach 1.5 start": {"start": {"mach": 1.5}, "warns": ["input 'mach' = 1.5 is below 2"]},
    "Mach 1.5 input": {
        "input": {"time": T_STEP, "mach": [12.0, 12.0, 1.5, 1.5]},
        "warns": ["input 'mach' = 1.5 is below 2"],
    },
    "piston range start": {
        "start": {"mach": 35.0},
        "warns": ["mach * thickness_ratio = 1.176 > 1"],
    },
    "piston range input": {
        "input": {"time": T_STEP, "alpha": [0.0, 0.0, 0.1, 0.1]},
        "warns": ["|mach * alpha| = 1.2 > 1"],
    },
    "buckled start": {
        "start": {"delta_T": 1.1 * T_BUCKLING},
        "warns": [f"buckling temperature {T_BUCKLING:.6g} K"],
    },
    "buckled input": {
        "input": {"time": T_STEP, "delta_T": [0.0, 0.0, 1.1 * T_BUCKLING, 1.1 * T_BUCKLING]},
        "warns": [f"buckling temperature {T_BUCKLING:.6g} K"],
    },
    "valid run": {"start": {"alpha": 0.01}, "warns": []},
    "heating value": {
        "start": {"heating": "computed"},
        "raise": "fmi2ExitInitializationMode",
        "says": [
            "parameter 'heating' = 'computed' is not allowed: allowed 'prescribed' or 'aerodynamic'"
        ],
    },
    "thermal_step 0": {
        "start": {"thermal_step": 0.0},
        "raise": "fmi2ExitInitializationMode",
        "says": ["parameter 'thermal_step' = 0.0 is outside the allowed range (0, 1] s"],
    },
    "detached shock mid-run": {
        "start": {"heating": "aerodynamic"},
        "input": {"time": T_STEP, "mach": [12.0, 12.0, 2.0, 2.0], "alpha": [0.0, 0.0, 0.5, 0.5]},
        "raise": "fmi2DoStep",
        "says": [
            "inputs 'mach' = 2.0, 'alpha' = 0.5 rad: the shock on the lower front face detaches",
            "returns fmi2Error",
        ],
    },
    "delta_T with aerodynamic heating": {
        "start": {"heating": "aerodynamic", "delta_T": 50.0},
        "warns": ["input 'delta_T' = 50.0 K is ignored: parameter 'heating' = 'aerodynamic'"],
    },
    "aerodynamic valid run": {"start": {"heating": "aerodynamic", "alpha": 0.01}, "warns": []},
}


@pytest.fixture(scope="module")
def results(fmu_path, tmp_path_factory) -> dict[str, dict]:
    d = tmp_path_factory.mktemp("errors")
    bad = d / "bad.toml"
    bad.write_text("this is = = not toml [\n")
    cases = {
        k: {kk: vv for kk, vv in c.items() if kk in ("start", "input", "stop")}
        for k, c in CASES.items()
    }
    cases["invalid TOML"]["start"] = {"config": str(bad)}
    r = subprocess.run(
        [sys.executable, "-c", RUNNER, str(fmu_path), json.dumps(cases)],
        cwd=d,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr[-3000:]
    out = [json.loads(line) for line in r.stdout.splitlines() if line.startswith("{")]
    return {o["name"]: o for o in out}


@pytest.mark.parametrize("name", list(CASES))
def test_plain_simulate_fmu_reports(results, name):
    case, res = CASES[name], results[name]
    printed = res["printed"]
    if "raise" in case:
        assert "raised" in res, res
        assert f"{case['raise']} failed with status 3 (error)" in res["raised"]
        assert printed.count("[ERROR]") >= 1
    else:
        assert "raised" not in res, res
        assert res["rows"] == 51 and abs(res["t_end"] - 0.05) < 1e-12  # nothing truncated
        assert "[ERROR]" not in printed
        assert printed.count("[WARNING]") == len(case["warns"]), printed  # once, not per step
    for fragment in case.get("says", []) + case.get("warns", []):
        assert fragment in printed, printed


def test_build_info_missing_or_inconsistent_is_an_error(tmp_path):
    from hsvcs.fmu.slave import read_build_info

    with pytest.raises(ValueError, match="build info .* cannot be read"):
        read_build_info(tmp_path)
    (tmp_path / "hsvcs_fmu.json").write_text('{"n_exposed": 0, "version": "1"}')
    with pytest.raises(ValueError, match=r"n_exposed = 0 \(expected an integer in \[1, 196\]\)"):
        read_build_info(tmp_path)
    (tmp_path / "hsvcs_fmu.json").write_text('{"n_exposed": 15}')
    with pytest.raises(ValueError, match="no 'version'"):
        read_build_info(tmp_path)


def test_an_fmu_without_build_info_says_so(fmu_path, tmp_path):
    """resources/hsvcs_fmu.json removed: instantiation fails, and the reason is printed
    with logging off (no silent default)."""
    import zipfile

    bad = tmp_path / "HSVControlSurface.fmu"
    with zipfile.ZipFile(fmu_path) as src, zipfile.ZipFile(bad, "w") as dst:
        for item in src.infolist():
            if not item.filename.endswith("hsvcs_fmu.json"):
                dst.writestr(item, src.read(item))
    code = "import sys; from fmpy import simulate_fmu; simulate_fmu(sys.argv[1], stop_time=0.01)"
    r = subprocess.run(
        [sys.executable, "-c", code, str(bad)],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode != 0
    assert "hsvcs_fmu.json cannot be read" in r.stdout + r.stderr, r.stdout + r.stderr
