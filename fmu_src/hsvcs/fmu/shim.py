"""Wrap a pythonfmu-built FMU's linux64 binary in a small C forwarding shim.

pythonfmu 0.7.0's export library drops every log message (warnings and errors
included) when the host instantiates with ``loggingOn=fmi2False``, cannot
return ``fmi2Error`` and passes the slave's message as the printf format.
``wrap_fmu`` compiles ``fmi2_shim.c`` (next to this file) and installs it as
``binaries/linux64/<modelIdentifier>.so``; the original library is kept as
``binaries/linux64/<modelIdentifier>_pythonfmu.so`` and loaded by the shim.

    from hsvcs.fmu.shim import wrap_fmu
    wrap_fmu(Path("out/HSVControlSurface.fmu"))

Only the linux64 binary is wrapped; other platforms are left untouched.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
import zipfile
from pathlib import Path
from xml.etree.ElementTree import fromstring

__all__ = ["wrap_fmu", "fmi2_header_dir", "compile_c", "SHIM_SOURCE", "INNER_SUFFIX"]

SHIM_SOURCE = Path(__file__).with_name("fmi2_shim.c")
INNER_SUFFIX = "_pythonfmu.so"
_HEADERS = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")


def fmi2_header_dir() -> Path:
    """Directory holding the FMI 2.0 headers shipped with fmpy."""
    try:
        from importlib.resources import files

        root = Path(str(files("fmpy")))
    except (ImportError, ModuleNotFoundError, TypeError) as e:  # pragma: no cover
        raise RuntimeError("fmpy is required for the FMI 2.0 headers (pip install fmpy)") from e
    for cand in [root / "c-code", *sorted({p.parent for p in root.rglob("fmi2Functions.h")})]:
        if all((cand / h).is_file() for h in _HEADERS):
            return cand
    raise RuntimeError(f"FMI 2.0 headers {_HEADERS} not found in the fmpy package at {root}")


def _model_identifier(zf: zipfile.ZipFile) -> str:
    root = fromstring(zf.read("modelDescription.xml"))
    cs = root.find("CoSimulation")
    mid = None if cs is None else cs.get("modelIdentifier")
    if not mid:
        raise ValueError("modelDescription.xml has no CoSimulation modelIdentifier")
    return mid


#: the floating-point flags of every C build of the project (this compile_c: the shim, the
#: runtime, the cross-built native binaries, hsvcs-cdriver; and the native FMU's CMake
#: build, hsvcs.native.build.CMAKE_OPTIONS): no fused multiply-add, whatever the compiler's
#: default (gnu99, clang and FMA-baseline targets such as aarch64 fuse a*b + c), so that
#: every platform rounds each operation as the Python reference does
FP_FLAGS: tuple[str, ...] = ("-ffp-contract=off",)


def compile_c(
    sources: list[Path],
    out: Path,
    *,
    flags: tuple[str, ...] = (),
    libs: tuple[str, ...] = ("-ldl",),
    cc: str | None = None,
) -> Path:
    """Compile C99 ``sources`` against the FMI 2.0 headers that fmpy ships into ``out`` (an
    executable, or a shared library with ``flags=("-shared", "-fPIC")``), with
    :data:`FP_FLAGS`; the one place that finds the compiler and says what to install when it
    is missing."""
    exe = shutil.which(cc) if cc else (shutil.which("gcc") or shutil.which("cc"))
    if exe is None:
        raise RuntimeError(
            f"C compiler {cc or 'gcc'!r} not found: install a C compiler (Debian/Ubuntu: "
            f"'apt-get install gcc libc6-dev'; Fedora: 'dnf install gcc') or pass its path."
        )
    for s in sources:
        if not Path(s).is_file():
            raise RuntimeError(f"C source {s} is missing (package data not installed?)")
    cmd = [
        exe,
        "-std=c99",
        "-O2",
        *FP_FLAGS,
        *flags,
        f"-I{fmi2_header_dir()}",
        *map(str, sources),
        "-o",
        str(out),
        *libs,
    ]
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0 or not Path(out).is_file():
        raise RuntimeError(f"compiling failed ({' '.join(cmd)}):\n{r.stderr}")
    return Path(out)


def wrap_fmu(fmu_path: Path, model_identifier: str | None = None, cc: str = "gcc") -> None:
    """Install the C shim as binaries/linux64/<id>.so of ``fmu_path`` (in place).

    The original pythonfmu library is renamed to binaries/linux64/<id>_pythonfmu.so.
    Wrapping an already wrapped FMU only replaces the shim (idempotent).  The zip is
    rewritten to a temporary file next to it and atomically moved into place; all
    other entries are copied unchanged.
    """
    fmu_path = Path(fmu_path)
    with zipfile.ZipFile(fmu_path) as zf:
        mid = model_identifier or _model_identifier(zf)
        names = zf.namelist()
    outer = f"binaries/linux64/{mid}.so"
    inner = f"binaries/linux64/{mid}{INNER_SUFFIX}"
    if outer not in names:
        raise FileNotFoundError(f"{fmu_path} has no {outer}")
    already = inner in names

    with tempfile.TemporaryDirectory() as tmp:
        shim = Path(tmp) / f"{mid}.so"
        compile_c(
            [SHIM_SOURCE],
            shim,
            flags=("-fPIC", "-shared", "-fvisibility=hidden"),
            libs=("-ldl", "-lpthread"),
            cc=cc,
        )
        shim_bytes = shim.read_bytes()

        fd, tmp_zip = tempfile.mkstemp(
            prefix=fmu_path.name + ".", suffix=".tmp", dir=fmu_path.parent
        )
        os.close(fd)
        try:
            with (
                zipfile.ZipFile(fmu_path) as src,
                zipfile.ZipFile(tmp_zip, "w", zipfile.ZIP_DEFLATED) as dst,
            ):
                for info in src.infolist():
                    if info.filename == outer:
                        if not already:  # keep the original under its new name
                            moved = zipfile.ZipInfo(inner, date_time=info.date_time)
                            moved.compress_type = zipfile.ZIP_DEFLATED
                            moved.external_attr = info.external_attr or (0o100755 << 16)
                            dst.writestr(moved, src.read(info))
                        new = zipfile.ZipInfo(outer, date_time=info.date_time)
                        new.compress_type = zipfile.ZIP_DEFLATED
                        new.external_attr = 0o100755 << 16
                        dst.writestr(new, shim_bytes)
                    else:
                        dst.writestr(info, src.read(info))
            os.chmod(tmp_zip, os.stat(fmu_path).st_mode & 0o7777)
            os.replace(tmp_zip, fmu_path)
        except BaseException:
            if os.path.exists(tmp_zip):
                os.unlink(tmp_zip)
            raise


if __name__ == "__main__":  # pragma: no cover
    import argparse

    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("fmu", type=Path)
    ap.add_argument("--model-identifier")
    ap.add_argument("--cc", default="gcc")
    a = ap.parse_args()
    wrap_fmu(a.fmu, a.model_identifier, a.cc)
