"""The native FMU's binaries for other platforms, run (issue 22; docs/native_fmu.md, "Platforms").

One FMU built by ``build_fmu.py --native`` carries ``binaries/linux64`` (the host's) and,
by default, every platform whose cross-compiler is on PATH: ``win64`` (MinGW-w64) and
``aarch64-linux`` (aarch64-linux-gnu-gcc). Each cross binary is run here, in an
hsvcs-cdriver cross-compiled by the same compiler: the win64 one under Wine, the arm64 one
under qemu-aarch64. References are outside the cross binaries: the linux64 binary's
outputs on two shipped scenarios of issue 17 (one held condition, one moving), the FMI 2.0
function list of fmpy's ``fmi2Functions.h``, and fmpy's validator. A platform whose
cross-compiler or runner is missing is skipped, naming the Debian packages, unless it is
listed in ``HSVCS_REQUIRE_PLATFORMS`` (comma separated): then that is a failure. .ci/run
installs the packages and sets it, so CI runs every test here.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy.validation import validate_fmu

from hsvcs.native.platforms import (
    CROSS_PLATFORMS,
    HOST_PLATFORM,
    PLATFORMS,
    ToolchainError,
    available_platforms,
    fmi2_functions,
    library_interface,
    resolve_platforms,
)
from hsvcs.validation.hostrun import Experiment, run_cdriver
from hsvcs.validation.scenarios import fmu_scenarios

ROOT = Path(__file__).resolve().parents[1]
MODEL_IDENTIFIER = "HSVControlSurfaceNative"
#: issue 17's scenarios: one at a held condition, one whose condition changes every step
SCENARIOS = ("pitch_step", "ascent")
#: issue 22's acceptance bound for a cross binary against the linux64 one, per output,
#: relative to that output's peak (the same C sources, other compilers and libm: the
#: difference is rounding, far below it; observed: bit-identical)
OF_PEAK = 1e-12


def _build(dest: Path, *options: str) -> Path:
    r = subprocess.run(
        [sys.executable, str(ROOT / "build_fmu.py"), "--native", "--dest", str(dest), *options],
        cwd=dest.parent,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r.returncode == 0, r.stdout + r.stderr
    return dest / f"{MODEL_IDENTIFIER}.fmu"


REQUIRED = {n for n in os.environ.get("HSVCS_REQUIRE_PLATFORMS", "").split(",") if n}


def _missing(names: list[str], why: str) -> None:
    """Fail if one of ``names`` is required (HSVCS_REQUIRE_PLATFORMS), else skip."""
    if REQUIRED & set(names):
        pytest.fail(f"{why}; HSVCS_REQUIRE_PLATFORMS={','.join(sorted(REQUIRED))}")
    pytest.skip(why)


def _require(name: str, run: bool = True) -> None:
    """Skip unless platform ``name``'s cross-compiler (and with ``run`` its runner) is here."""
    p = PLATFORMS[name]
    if p.compiler() is None:
        _missing([name], f"{name}: {p.cc} not on PATH (Debian: apt-get install {p.packages})")
    why = p.runner_missing() if run else None
    if why:
        _missing([name], f"{name}: {why}")


@pytest.fixture(scope="module")
def multi(tmp_path_factory) -> Path:
    """The default native build: the host's binary and every available cross platform's."""
    if not available_platforms():
        _missing(
            list(CROSS_PLATFORMS),
            "no cross-compiler on PATH (Debian: apt-get install "
            + " ".join(PLATFORMS[n].packages for n in CROSS_PLATFORMS)
            + ")",
        )
    return _build(tmp_path_factory.mktemp("platforms") / "all")


@pytest.fixture(scope="module")
def wineprefix(tmp_path_factory) -> Path:
    """A Wine prefix of this test module's own (Wine creates it at the first run)."""
    return tmp_path_factory.mktemp("wineprefix")


@pytest.fixture(scope="module")
def unzipped(multi, tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("unzipped")
    with zipfile.ZipFile(multi) as z:
        z.extractall(d)
    return d


def _lib(unzipped: Path, name: str) -> Path:
    p = PLATFORMS[name]
    return unzipped / "binaries" / p.folder / f"{MODEL_IDENTIFIER}{p.suffix}"


def test_the_default_build_carries_every_platform_with_a_cross_compiler(multi):
    with zipfile.ZipFile(multi) as z:
        names = z.namelist()
    libs = sorted(n for n in names if n.startswith("binaries/"))
    want = [HOST_PLATFORM, *available_platforms()]
    assert libs == sorted(
        f"binaries/{PLATFORMS[n].folder}/{MODEL_IDENTIFIER}{PLATFORMS[n].suffix}" for n in want
    )
    # one FMU, one modelDescription for every platform's binary
    assert names.count("modelDescription.xml") == 1


@pytest.mark.parametrize("name", CROSS_PLATFORMS)
def test_a_cross_binary_exports_the_fmi2_functions_and_needs_only_system_libraries(name, unzipped):
    _require(name, run=False)
    want = fmi2_functions()
    # fmpy's header declares the 44 functions of FMI 2.0 (common, ME and CS)
    assert len(want) == 44 and {"fmi2DoStep", "fmi2GetDerivatives"} <= set(want)
    host, host_imports = library_interface(PLATFORMS[HOST_PLATFORM], _lib(unzipped, HOST_PLATFORM))
    exported, imports = library_interface(PLATFORMS[name], _lib(unzipped, name))
    assert sorted(n for n in host if n.startswith("fmi2")) == want
    assert sorted(n for n in exported if n.startswith("fmi2")) == want
    if PLATFORMS[name].suffix == ".dll":
        # dllexport marks only the FMI functions: nothing else leaks out of the DLL, and
        # libgcc is linked in (no libgcc_s_seh-1.dll / libwinpthread-1.dll beside it)
        assert exported == want
        assert sorted(i.lower() for i in imports) == ["kernel32.dll", "msvcrt.dll"]
    else:
        assert set(imports) <= {"libc.so.6", "libm.so.6"} and "libc.so.6" in imports
        assert set(host_imports) <= {"libc.so.6", "libm.so.6"}


def _experiment(folder: Path, name: str) -> Experiment:
    meta = json.loads((folder / "scenario.json").read_text())
    return Experiment(
        str(folder / f"{name}_in.csv"),
        str(folder / f"{name}_ref.csv"),
        str(folder / f"{name}_ref.opt"),
        meta["parameters"],
    )


@pytest.fixture(scope="module")
def scenarios(multi, tmp_path_factory):
    found = fmu_scenarios(multi, tmp_path_factory.mktemp("scenarios"))
    assert set(SCENARIOS) <= set(found)
    return {n: _experiment(found[n].folder, n) for n in SCENARIOS}


@pytest.fixture(scope="module")
def host_runs(multi, scenarios):
    """The linux64 binary's outputs, in the host's hsvcs-cdriver."""
    return {n: run_cdriver(str(multi), ex) for n, ex in scenarios.items()}


@pytest.mark.parametrize("scenario", SCENARIOS)
@pytest.mark.parametrize("name", CROSS_PLATFORMS)
def test_a_cross_binary_run_in_its_own_c_host_equals_the_linux64_one(
    name, scenario, multi, scenarios, host_runs, wineprefix
):
    _require(name)
    ex = scenarios[scenario]
    ref = host_runs[scenario]
    got = run_cdriver(str(multi), ex, name, wineprefix=wineprefix)
    assert got.shape == ref.shape == (ex.n + 1, 1 + len(ex.outputs))
    # the same communication points (both hosts print t with %.17g from the same formula)
    assert np.array_equal(got[:, 0], ref[:, 0])
    peak = np.max(np.abs(ref[:, 1:]), axis=0)
    assert np.all(peak > 0), "every recorded output moves in these scenarios"
    worst = np.max(np.abs(got[:, 1:] - ref[:, 1:]), axis=0) / peak
    assert np.all(worst <= OF_PEAK), dict(zip(ex.outputs, worst.tolist(), strict=True))


def test_one_model_description_for_every_platform(multi, tmp_path):
    """The modelDescription does not depend on which binaries the FMU carries: the host's
    binary alone (``--platform linux64``) comes with the same bytes."""
    few = [HOST_PLATFORM]
    other = _build(tmp_path / "few", f"--platform={HOST_PLATFORM}")
    with zipfile.ZipFile(multi) as a, zipfile.ZipFile(other) as b:
        assert a.read("modelDescription.xml") == b.read("modelDescription.xml")
        got = sorted(n for n in b.namelist() if n.startswith("binaries/"))
    assert got == sorted(
        f"binaries/{PLATFORMS[n].folder}/{MODEL_IDENTIFIER}{PLATFORMS[n].suffix}" for n in few
    )


def test_fmpy_validates_the_multi_platform_fmu(multi):
    assert validate_fmu(str(multi)) == []


def test_check_fmu_passes_on_the_multi_platform_fmu(multi):
    r = subprocess.run(
        [sys.executable, "-m", "hsvcs.cli", "check-fmu", str(multi)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r.returncode == 0, r.stdout + r.stderr
    assert re.search(r"^all \d+ passed$", r.stdout, re.M), r.stdout


def test_a_platform_without_its_cross_compiler_is_a_clear_error(monkeypatch, tmp_path):
    monkeypatch.setenv("PATH", str(tmp_path))  # an empty folder: no compiler at all
    assert available_platforms() == []
    for name in CROSS_PLATFORMS:
        p = PLATFORMS[name]
        with pytest.raises(ToolchainError, match=f"platform '{name}' needs the cross-compiler"):
            resolve_platforms([name])
        with pytest.raises(ToolchainError) as err:
            resolve_platforms([name])
        assert p.cc is not None and p.cc in str(err.value) and p.packages in str(err.value)
    # the host's binary is always built, so naming it alone asks for no cross build
    assert resolve_platforms([HOST_PLATFORM]) == []


def test_an_unknown_platform_is_refused_naming_the_known_ones(tmp_path):
    r = subprocess.run(
        [sys.executable, str(ROOT / "build_fmu.py"), "--native", "--platform", "win32"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 2
    assert "win32" in r.stderr and all(n in r.stderr for n in PLATFORMS)
    r = subprocess.run(
        [sys.executable, str(ROOT / "build_fmu.py"), "--platform", "win64"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 2 and "--platform needs --native" in r.stderr
