"""Shared fixtures: the checkout root, built surfaces (cached per session), the FMU,
the SSP ascent in libcosim; and the freeing of FMU instances (tests/fmu_instance.py).

Tests name the shipped configurations ("square", "taper_075", ...), so they run
against the package data, not a path into the checkout. OPENBLAS_NUM_THREADS=1
is set before numpy loads: the matrices are small, BLAS threads only cost.
"""

from __future__ import annotations

import os

# small matrices: BLAS threads only fight (~1.25x faster with one on 2 cores, README); set
# before numpy loads, and inherited by the subprocesses the tests start
os.environ["OPENBLAS_NUM_THREADS"] = "1"
os.environ.setdefault("OMP_NUM_THREADS", "1")
# the CLI's build of the compiled runtime (hsvcs.cli.runtime; the `runtime` fixture): one per
# source key, shared by the workers and kept between runs, never in the user's home
os.environ.setdefault("HSVCS_CACHE_DIR", f"/tmp/hsvcs-test-cache-{os.getuid()}")

import csv
import shutil
import subprocess
import sys
import zipfile
from collections.abc import Callable
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import fmu_instance
from hsvcs.model.config import SurfaceConfig, load_config
from hsvcs.model.surface import SurfaceMatrices, build_surface

_ROOT = Path(__file__).resolve().parents[1]


@cache
def _surface(name: str = "square", **overrides: Any) -> SurfaceMatrices:
    cfg = load_config(name)
    if overrides:
        cfg = cfg.with_overrides(**overrides)
    return build_surface(cfg)


@pytest.fixture(scope="session")
def root() -> Path:
    """The checkout's root folder (pyproject.toml, README.md, examples/), read only."""
    return _ROOT


@pytest.fixture(scope="session")
def surface_of() -> Callable[..., SurfaceMatrices]:
    """``surface_of(name, **overrides)``: the built surface of a shipped configuration
    with flat overrides (cached for the session)."""
    return _surface


#: a design of the user's own, no shipped configuration (issue 20): taper 0.5, sweep 0.3 rad,
#: a 50 mm plate
USER_DESIGN_TOML = """\
# a design of the user's own: no shipped configuration
name = "my_design"

[planform]
span = 3.15
root_chord = 3.15
taper = 0.5
sweep = 0.3
plate_thickness = 0.05

[airfoil]
thickness_ratio = 0.0336
"""


def _write_user_design(folder: Path, extra: str = "") -> Path:
    p = folder / "my_design.toml"
    p.write_text(USER_DESIGN_TOML + extra)
    return p


@pytest.fixture(scope="session")
def user_design() -> Callable[..., Path]:
    """``user_design(folder, extra="")``: writes the design of the user's own
    (:data:`USER_DESIGN_TOML`, then the TOML text ``extra``) to folder/my_design.toml and
    returns that path."""
    return _write_user_design


def _alpha_job(fmu: Path, folder: Path, step: float, alphas: list[float]) -> dict[str, Any]:
    from fmpy import extract, read_model_description

    from hsvcs.validation.hostrun import build_cdriver

    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzipped = extract(str(fmu), str(folder / "x"))
    job = folder / "job.txt"
    lines = [
        f"{unzipped} {md.coSimulation.modelIdentifier} {md.guid} 0.0 {step!r} {len(alphas) - 1}",
        f"I 1 {vr['alpha']}",
        f"O 1 {vr['tip_displacement']}",
        *(repr(a) for a in alphas),
    ]
    job.write_text("\n".join(lines) + "\n")
    exe = build_cdriver(folder)
    return {
        "exe": exe,
        "job": job,
        "out": folder / "out.txt",
        "unzipped": unzipped,
        "md": md,
        "vr": vr,
    }


@pytest.fixture(scope="session")
def alpha_job() -> Callable[..., dict[str, Any]]:
    """``alpha_job(fmu, folder, step, alphas)``: hsvcs-cdriver compiled into ``folder``
    and its job file: the FMU unzipped there, ``len(alphas) - 1`` steps of ``step`` [s] from
    t = 0 with the input alpha [rad] = ``alphas`` at the communication points, the output
    tip_displacement. Returns exe, job, out (the results file), unzipped, md, vr (the value
    references by name)."""
    return _alpha_job


@pytest.fixture(scope="session")
def runtime() -> Path:
    """libhsvcs_runtime.so as ``hsvcs build-fmu`` builds it into the FMU, from the CLI's cache
    (:func:`hsvcs.cli.runtime.ensure_library` under HSVCS_CACHE_DIR): built once per source
    key for every worker and run (the workers' builds are serialized by a lock and land by
    an atomic rename)."""
    if not (shutil.which("gcc") or shutil.which("cc")):
        pytest.fail("no C compiler: the compiled runtime cannot be built (apt-get install gcc)")
    from hsvcs.cli.runtime import ensure_library

    return ensure_library()


@pytest.fixture(scope="session")
def square() -> SurfaceMatrices:
    return _surface("square")


@pytest.fixture(scope="session")
def default_config() -> SurfaceConfig:
    return SurfaceConfig()


@pytest.fixture(scope="session")
def fmu_path(tmp_path_factory) -> Path:
    """HSVControlSurface.fmu built by build_fmu.py in a fresh process, once per session."""
    d = tmp_path_factory.mktemp("fmu")
    fmu = d / "HSVControlSurface.fmu"
    r = subprocess.run(
        [sys.executable, str(_ROOT / "build_fmu.py"), "--dest", str(fmu)],
        cwd=d,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 0, r.stdout + r.stderr
    return fmu


@pytest.fixture(scope="session")
def fig15_result(fmu_path):
    """Thesis Fig. 15 simulated through the session's FMU (hsvcs.analysis.fig15.run), once per
    session."""
    from hsvcs.analysis import fig15

    return fig15.run(fmu=fmu_path)


@pytest.fixture(autouse=True)
def _free_fmu_instances():
    """Free every FMU instance a test created (the FMU holds pointers to its callbacks)."""
    yield
    fmu_instance.free_live()


def _ascent_cosim(
    out: Path, *build_args: str, stop: float, step: float, surface: Path | None = None
) -> dict[str, np.ndarray]:
    out.mkdir(parents=True, exist_ok=True)
    ex = _ROOT / "examples" / "ssp"
    subprocess.run(
        [sys.executable, str(ex / "build_ssp.py"), "--out", str(out), *build_args],
        check=True,
        capture_output=True,
        text=True,
        timeout=120,
    )
    ssp = out / "ascent.ssp"
    if surface is not None:
        ssp = out / "swapped.ssp"
        with (
            zipfile.ZipFile(out / "ascent.ssp") as zin,
            zipfile.ZipFile(ssp, "w", zipfile.ZIP_DEFLATED) as zout,
        ):
            for item in zin.namelist():
                if item == "resources/HSVControlSurface.fmu":
                    zout.write(surface, item)
                else:
                    zout.writestr(item, zin.read(item))
    r = subprocess.run(
        [
            sys.executable,
            str(ex / "run_ssp.py"),
            "--ssp",
            str(ssp),
            "--stop",
            str(stop),
            "--step",
            str(step),
            "--out",
            str(out),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr[-3000:]
    with (out / "ascent_cosim.csv").open() as fh:
        rows = list(csv.reader(fh))
    return {k: np.array([float(row[i]) for row in rows[1:]]) for i, k in enumerate(rows[0])}


@pytest.fixture(scope="session")
def ascent_cosim() -> Callable[..., dict[str, np.ndarray]]:
    """``ascent_cosim(out, *build_args, stop=, step=, surface=None)``: the SSP ascent of
    examples/ssp built into ``out`` (build_ssp.py with ``build_args``; with ``surface``,
    that FMU in place of HSVControlSurface.fmu), run by libcosim (run_ssp.py) to ``stop``
    in steps of ``step``, and its ascent_cosim.csv as {column: array}."""
    return _ascent_cosim
