"""The fuzz test of the native FMU (issue 17; docs/native_fmu.md, "Robustness").

Marked ``fuzz`` (about a minute; deselected by default, CI runs ``pytest -m fuzz``):
the FMU's own generated sources, compiled with AddressSanitizer and UBSan
(float-cast-overflow included, no recovery) together with our harness
(hsvcs/native/c/fuzz_harness.c), run for a fixed seed and three random ones. Any
sanitizer report, failed harness check, signal or call longer than 2 s fails,
with the seed and the command that replays it.

One test, so that the runs never share the two cores with each other (the 2 s
limit per call is measured in wall time).
"""

from __future__ import annotations

import shutil

import pytest

from hsvcs.native import fuzz

pytestmark = pytest.mark.fuzz

SECONDS = 10.0  # per seed: 4 seeds, the planted run and the builds take about a minute


def test_sanitized_native_fmu_survives_the_fuzz_harness(tmp_path):
    if not (shutil.which("gcc") or shutil.which("cc") or shutil.which("clang")):
        pytest.fail("the fuzz test needs gcc or clang (apt-get install gcc)")
    # 1. the harness can fail: with the field checks of a restored state taken out
    # (the FMU of issue 17 copied a state's body unchecked) it must find the
    # out-of-bounds accesses through the fields 'cfg' and 'n'
    planted = tmp_path / "planted"
    fuzz.build_harness(planted)
    layer = planted / "sources" / "fmi2_layer.c"
    check = "if (model_check_state("
    assert layer.read_text().count(check) == 1
    layer.write_text(layer.read_text().replace(check, "if (0 && model_check_state("))
    run = fuzz.run_seed(fuzz.compile_harness(planted), fuzz.FIXED_SEED, 6.0, threads=2)
    assert not run.ok, run.report()
    assert any(f in run.stderr for f in ("Sanitizer", "runtime error", "FAIL")), run.report()
    # 2. the FMU as generated: a fixed seed and three random ones
    seed_list = fuzz.seeds(3)
    print("fuzz seeds:", *seed_list)  # replay one: python -m hsvcs.native.fuzz --seed S
    runs = fuzz.fuzz(seed_list, SECONDS, threads=2, workdir=tmp_path / "fmu")
    reports = "\n".join(r.report() for r in runs)
    assert all(r.ok for r in runs), reports
    for r in runs:  # every seed ran cases, and mutated states reached the checks
        assert " 0 cases" not in r.stdout and " 0 mutated states refused" not in r.stdout, reports
