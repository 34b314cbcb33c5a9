"""The pythonfmu FMU in a C host (hsvcs-cdriver, ``hsvcs/validation/cdriver.c``: a dlopen master
like the FMU Compliance Checker, fmusim or a libcosim C++ master), as docs/fmu.md
describes it:

- without a shared libpython preloaded the FMU cannot load (and says why: the shim
  logs the loader's error even with logging off);
- with LD_PRELOAD of libpython it runs, with the first ``python3`` on PATH as its
  interpreter: a venv is used only when its bin/ comes first on PATH;
- its results equal fmpy's for the same inputs.
"""

from __future__ import annotations

import os
import subprocess
import sys
import sysconfig
from pathlib import Path

import numpy as np
import pytest
from fmpy.fmi2 import FMU2Slave

LIBPYTHON = Path(sysconfig.get_config_var("LIBDIR") or "") / (
    sysconfig.get_config_var("LDLIBRARY") or ""
)
STEPS, H = 200, 1e-3
ALPHA = [0.01 * (k % 100) / 100.0 for k in range(STEPS + 1)]  # a pitch sawtooth [rad]


@pytest.fixture(scope="module")
def host(tmp_path_factory, fmu_path, alpha_job) -> dict:
    job = alpha_job(fmu_path, tmp_path_factory.mktemp("chost"), H, ALPHA)
    return {**job, "dir": job["unzipped"]}


def run_host(host: dict, env: dict[str, str]) -> subprocess.CompletedProcess:
    return subprocess.run(
        [str(host["exe"]), str(host["job"]), str(host["out"])],
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )


def clean_env(**kw: str) -> dict[str, str]:
    # OpenBLAS's kernel choice passes through (OPENBLAS_CORETYPE, OPENBLAS_L2_SIZE): the host
    # and the in-process fmpy reference run the same code and must run the same kernels to
    # agree bit for bit (another kernel rounds the last bits differently)
    blas = {k: v for k, v in os.environ.items() if k.startswith("OPENBLAS_")}
    return {"HOME": os.environ.get("HOME", "/root"), **blas, "OPENBLAS_NUM_THREADS": "1", **kw}


def test_without_libpython_the_fmu_cannot_load_and_says_why(host):
    r = run_host(host, clean_env(PATH=str(Path(sys.executable).parent) + ":/usr/bin:/bin"))
    assert r.returncode == 4, r.stdout + r.stderr  # fmi2Instantiate: NULL
    assert "cannot load" in r.stderr and "undefined symbol" in r.stderr, r.stderr


def test_with_libpython_preloaded_it_runs_and_equals_fmpy(host):
    assert LIBPYTHON.is_file(), f"this Python has no shared libpython ({LIBPYTHON})"
    env = clean_env(
        LD_PRELOAD=str(LIBPYTHON), PATH=str(Path(sys.executable).parent) + ":/usr/bin:/bin"
    )
    r = run_host(host, env)
    # rc 134 ("free(): corrupted unsorted chunks") before the shim ran pythonfmu's
    # finalizer ahead of its static destructors (docs/fmu.md, "Hosts")
    assert r.returncode == 0, r.stdout + r.stderr
    rows = np.loadtxt(host["out"], ndmin=2)
    assert rows.shape == (STEPS + 1, 2)
    md, vr = host["md"], host["vr"]
    f = FMU2Slave(
        guid=md.guid,
        unzipDirectory=host["dir"],
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName="ref",
    )
    f.instantiate()
    f.setupExperiment(startTime=0.0)
    f.enterInitializationMode()
    f.setReal([vr["alpha"]], [ALPHA[0]])
    f.exitInitializationMode()
    ref = [f.getReal([vr["tip_displacement"]])[0]]
    for k in range(STEPS):
        f.setReal([vr["alpha"]], [ALPHA[k]])
        f.doStep(k * H, H)
        ref.append(f.getReal([vr["tip_displacement"]])[0])
    f.terminate()
    f.freeInstance()
    assert np.array_equal(rows[:, 1], ref) and np.abs(ref).max() > 0


def test_the_interpreter_is_the_first_python3_on_path(host):
    """With /usr/bin first on PATH the embedded interpreter takes Debian's python3 (its
    prefix, its site-packages without numpy) although another libpython is preloaded: the
    FMU cannot import what it needs, says so with logging off, and fmi2Instantiate fails."""
    if not Path("/usr/bin/python3").exists():
        pytest.skip("no /usr/bin/python3 on this machine")
    probe = subprocess.run(["/usr/bin/python3", "-c", "import numpy"], capture_output=True)
    if probe.returncode == 0:
        pytest.skip("/usr/bin/python3 has numpy: cannot show the difference here")
    env = clean_env(
        LD_PRELOAD=str(LIBPYTHON), PATH="/usr/bin:/bin:" + str(Path(sys.executable).parent)
    )
    r = run_host(host, env)
    assert r.returncode == 4, r.stdout + r.stderr
    assert "ModuleNotFoundError" in r.stderr, r.stderr
