"""The native FMU's run-time choice of instruction set (docs/native_fmu.md, "Tests and
numbers"): on x86 with GCC the moving-condition step (Taylor series, assembly) and the
turbulent heating flux are compiled for the baseline ISA and for AVX / AVX2 without FMA,
chosen by the CPU at run time. Both must give the same bits, so that no result depends on
the machine: the generated sources compiled once as shipped and once with -DHSVN_NO_AVX
(baseline only) step tests/native_driver.c's moving scenario in both heating modes to
identical outputs (which path the shipped build takes on this CPU does not matter: on a
CPU without AVX both builds run the baseline and the test holds trivially)."""

from __future__ import annotations

import platform
import subprocess
from pathlib import Path
from xml.etree.ElementTree import fromstring

import pytest

from hsvcs.build import data_dir, default_n_modes
from hsvcs.fmu.shim import compile_c
from hsvcs.native import generator

ROOT = Path(__file__).resolve().parents[1]

pytestmark = pytest.mark.skipif(
    platform.machine() not in ("x86_64", "AMD64"), reason="the AVX variants exist on x86 only"
)


@pytest.fixture(scope="module")
def builds(tmp_path_factory) -> dict[str, object]:
    """The square plate's native sources compiled as shipped and baseline-only, the C
    driver, the GUID and the value references."""
    tmp = tmp_path_factory.mktemp("isa")
    files, guid = generator.generate(
        generator.load_configs(["square"], data_dir()), default_n_modes()
    )
    src = tmp / "sources"
    src.mkdir()
    for name, text in files.items():
        if name.startswith("sources/"):
            (src / Path(name).name).write_text(text)
    md = fromstring(files["modelDescription.xml"])
    vr = {v.get("name"): v.get("valueReference") for v in md.iter("ScalarVariable")}
    libs = {}
    for key, extra in (("shipped", ()), ("baseline", ("-DHSVN_NO_AVX",))):
        libs[key] = compile_c(
            [src / f for f in generator.SOURCE_FILES],
            tmp / f"{key}.so",
            flags=("-O3", "-DNDEBUG", "-shared", "-fPIC", f"-I{src}", *extra),
            libs=("-lm",),
        )
    exe = compile_c(
        [ROOT / "tests" / "native_driver.c"],
        tmp / "native_driver",
        flags=("-D_POSIX_C_SOURCE=200809L", "-Wall"),
        libs=("-ldl", "-lm"),
    )
    return {"libs": libs, "exe": exe, "guid": guid, "vr": vr}


def _run(b: dict, lib: Path, mode: str, extra: list[str]) -> str:
    vr = b["vr"]
    outs = ("tip_displacement", "lift", "pivot_moment", "q_modal[1]", "config")
    r = subprocess.run(
        [str(b["exe"]), str(lib), b["guid"], "1500", mode, *(vr[k] for k in outs), *extra],
        capture_output=True,
        text=True,
        timeout=120,
        check=True,
    )
    assert len(r.stdout.splitlines()) == 1500
    return r.stdout


@pytest.mark.parametrize("heating", ["prescribed", "aerodynamic"])
def test_avx_and_baseline_builds_step_to_the_same_bits(builds, heating) -> None:
    vr = builds["vr"]
    if heating == "prescribed":
        mode, extra = "print", []
    else:  # thermal_step 1 ms: a field update (flux, ROS2 step, KT) every step
        mode = "aeroprint"
        extra = ["", vr["heating"], "aerodynamic", vr["thermal_step"], "0.001"]
    shipped = _run(builds, builds["libs"]["shipped"], mode, extra)
    baseline = _run(builds, builds["libs"]["baseline"], mode, extra)
    assert shipped == baseline
