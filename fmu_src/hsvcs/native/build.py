"""Compile and package the native FMUs written by :mod:`hsvcs.native.generator`.

The platform binary is compiled with CMake through fmpy's build support
(:func:`fmpy.build.create_cmake_settings` with fmpy's ``c-code/CMakeLists.txt``,
which also provides the FMI 2.0 headers), into ``binaries/<platform>``
(``linux64`` here). The C sources stay in the FMU's ``sources/`` and are
listed in modelDescription.xml (``SourceFiles``), so that
``fmpy.build.build_platform_binary`` (or any FMI tool) can rebuild the binary
on another platform.

The other platforms' binaries (``win64``, ``aarch64-linux``) are cross-compiled
into the same FMU by :mod:`hsvcs.native.platforms` (docs/native_fmu.md, "Platforms").
"""

from __future__ import annotations

import shutil
import subprocess
import tempfile
import zipfile
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path

from ..fmu.shim import FP_FLAGS
from . import generator
from .platforms import ToolchainError, compile_cross, resolve_platforms

#: CMake cache entries of every build: C99 without GNU extensions (-std=c99, not gnu99),
#: no fused multiply-add (FP_FLAGS, as compile_c: gnu99 and clang contract by default), the
#: math library linked last
CMAKE_OPTIONS: dict[str, str] = {
    "CMAKE_C_STANDARD:STRING": "99",
    "CMAKE_C_EXTENSIONS:BOOL": "OFF",
    "CMAKE_C_FLAGS:STRING": " ".join(FP_FLAGS),
    "CMAKE_C_STANDARD_LIBRARIES:STRING": "-lm",
}


def check_toolchain() -> None:
    """Raise :class:`ToolchainError` naming what to install if cmake or a C compiler is missing."""
    missing = [
        t
        for t, names in (("cmake", ("cmake",)), ("a C compiler", ("cc", "gcc", "clang")))
        if not any(shutil.which(n) for n in names)
    ]
    if missing:
        raise ToolchainError(
            f"building the native FMU needs {' and '.join(missing)}, not found on PATH: "
            f"install them (Debian/Ubuntu: apt-get install gcc cmake; macOS: xcode-select "
            f"--install and brew install cmake; Windows: Visual Studio with C++ and CMake)"
        )


def compile_binary(unzipdir: str | Path) -> Path:
    """Compile ``unzipdir/sources`` into ``unzipdir/binaries/<platform>`` (CMake via fmpy's
    build settings); return the shared library. Raises with the compiler output on failure."""
    import fmpy
    from fmpy.build import create_cmake_settings

    check_toolchain()
    unzipdir = Path(unzipdir)
    source_dir = Path(fmpy.__file__).parent / "c-code"
    with tempfile.TemporaryDirectory(prefix="hsvcs_cmake_") as build:
        create_cmake_settings(unzipdir, build, cmake_options=dict(CMAKE_OPTIONS))
        for cmd in (
            ["cmake", "-S", str(source_dir), "-B", build],
            ["cmake", "--build", build, "--target", "install", "--config", "Release"],
        ):
            r = subprocess.run(cmd, capture_output=True, text=True)
            if r.returncode != 0:
                raise RuntimeError(f"{' '.join(cmd)} failed:\n{r.stdout}\n{r.stderr}")
    libs = (
        list((unzipdir / "binaries").rglob("*.so"))
        + list((unzipdir / "binaries").rglob("*.dll"))
        + list((unzipdir / "binaries").rglob("*.dylib"))
    )
    if not libs:
        raise RuntimeError(f"no shared library was built under {unzipdir / 'binaries'}")
    return libs[0]


def package(files: Mapping[str, str], dest: str | Path, platforms: Sequence[str] = ()) -> Path:
    """Write ``files`` ({path in the FMU: text}), compile the host's binary and those of the
    cross ``platforms`` (names in
    :data:`hsvcs.native.platforms.PLATFORMS`) and zip the FMU at ``dest``."""
    dest = Path(dest)
    dest.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="hsvcs_native_") as tmp:
        stage = Path(tmp) / "fmu"
        for rel, text in files.items():
            p = stage / rel
            p.parent.mkdir(parents=True, exist_ok=True)
            p.write_text(text)
        compile_binary(stage)
        for name in platforms:
            compile_cross(stage, name)
        tmp_zip = Path(tmp) / dest.name
        with zipfile.ZipFile(tmp_zip, "w", zipfile.ZIP_DEFLATED) as z:
            for p in sorted(stage.rglob("*")):
                if p.is_file():
                    z.write(p, p.relative_to(stage).as_posix())
        shutil.move(str(tmp_zip), dest)
    return dest


def build_native(
    dest: str | Path,
    configs: Sequence[str | Path],
    models_dir: str | Path,
    n_exposed: int,
    default: str | None = None,
    *,
    platforms: Iterable[str] | None = None,
) -> Path:
    """Build HSVControlSurfaceNative.fmu at ``dest`` (a .fmu path or a directory) with the
    configurations ``configs`` (names of ``models_dir/<name>.toml`` or TOML files), with
    the host's binary and those of the cross ``platforms`` (default: every one whose
    cross-compiler is on PATH, :func:`resolve_platforms`)."""
    dest = Path(dest)
    if dest.suffix != ".fmu":
        dest = dest / f"{generator.MODEL_IDENTIFIER}.fmu"
    check_toolchain()
    cross = resolve_platforms(platforms)
    baked = generator.load_configs(configs, Path(models_dir))
    files, _ = generator.generate(baked, n_exposed, default)
    return package(files, dest, cross)


def build_runtime(dest: str | Path, models_dir: str | Path, n_exposed: int) -> Path:
    """Compile the pythonfmu FMU's runtime library (:func:`generator.runtime_sources`, bound
    by :mod:`hsvcs.fmu.compiled`) into the file ``dest`` with the C compiler of
    :func:`hsvcs.fmu.shim.compile_c` (no CMake); only its ``hsvrt_*`` functions are exported
    (the FMI layer it links for its logging helpers stays local). Raises RuntimeError with
    the compiler's output (or what to install) on failure."""
    from ..fmu.shim import compile_c
    from ..model.config import DEFAULT_CONFIG

    dest = Path(dest)
    files = generator.runtime_sources(
        generator.load_configs([DEFAULT_CONFIG], Path(models_dir)), n_exposed
    )
    with tempfile.TemporaryDirectory(prefix="hsvcs_runtime_") as tmp:
        src = Path(tmp)
        for name, text in files.items():
            (src / name).write_text(text)
        script = src / "exports.map"
        script.write_text("{ global: hsvrt_*; local: *; };\n")
        compile_c(
            [src / f for f in generator.RUNTIME_SOURCES],
            dest,
            # -O3 (after compile_c's -O2) as the native FMU's CMake Release build: the
            # vectorized Taylor step of a moving condition takes half the time of -O2's
            flags=(
                "-O3",
                "-shared",
                "-fPIC",
                "-fvisibility=hidden",
                f"-Wl,--version-script={script}",
            ),
            libs=("-lm", "-lpthread"),
        )
    return dest


def build_trivial(dest: str | Path) -> Path:
    """Build the benchmark's trivial native FMU (1 input, 1 output) at ``dest`` (.fmu path)."""
    files, _ = generator.trivial_sources()
    return package(files, dest)
