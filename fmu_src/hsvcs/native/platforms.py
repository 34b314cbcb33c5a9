"""The platforms a native FMU carries binaries for, and the cross-compiled ones.

:data:`PLATFORMS` (docs/native_fmu.md, "Platforms"): the host's binary is built by
:mod:`hsvcs.native.build` (CMake through fmpy); every other one is cross-compiled here
(:func:`compile_cross`) from the modelDescription's ``SourceFiles`` with a Debian
cross-compiler (MinGW-w64 for ``win64``, aarch64-linux-gnu-gcc for ``aarch64-linux``)
into ``binaries/<folder>`` of the same FMU: one modelDescription.xml for all of them.
Each cross-built library is checked when built (:func:`check_binary`): it exports the
FMI 2.0 functions of fmpy's ``fmi2Functions.h`` (a DLL: only those) and needs only the
platform's system libraries. Imports nothing from hsvcs's model (hsvcs.validation.hostrun
uses it to build and run hsvcs-cdriver for a platform).
"""

from __future__ import annotations

import re
import shutil
import subprocess
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from xml.etree.ElementTree import fromstring


class ToolchainError(RuntimeError):
    """The C compiler or CMake is missing."""


@dataclass(frozen=True)
class Platform:
    """A platform the native FMU can carry a binary for (``binaries/<folder>``).

    ``cc`` is the cross-compiler (on PATH; None: the host's build, CMake through fmpy);
    ``flags`` the compile and link flags besides ``-std=c99 -O3 -DNDEBUG -shared``;
    ``runner`` the command that runs an executable of the platform on this machine
    (``()``: natively) and ``runner_env`` its environment (besides HOME and PATH);
    ``system_libs`` the only libraries the binary may import (lower case); ``packages`` the
    Debian packages that give ``cc`` and ``runner``."""

    folder: str
    suffix: str
    cc: str | None
    flags: tuple[str, ...]
    runner: tuple[str, ...]
    runner_env: tuple[tuple[str, str], ...]
    system_libs: frozenset[str]
    packages: str

    def compiler(self) -> str | None:
        """The cross-compiler's path (None if not on PATH, or for the host's build)."""
        return shutil.which(self.cc) if self.cc else None

    def runner_missing(self) -> str | None:
        """Why an executable of this platform cannot be run here (None if it can)."""
        if self.runner and not shutil.which(self.runner[0]):
            return f"{self.runner[0]} not on PATH (Debian: apt-get install {self.packages})"
        return None

    def path_for_runner(self, path: Path) -> str:
        """``path`` as the platform's executables see it (Wine maps drive Z: to /)."""
        return f"Z:{path.as_posix()}" if self.suffix == ".dll" else str(path)


#: The host's binaries folder (FMI 2.0 name, as fmpy computes it) and library suffix
HOST_PLATFORM = "linux64"
_LINUX_LIBS = frozenset({"libc.so.6", "libm.so.6", "ld-linux-aarch64.so.1"})

#: Every platform a native FMU can carry (docs/native_fmu.md, "Platforms"): FMI 2.0's
#: standard names win64 and linux64; for 64-bit ARM Linux FMI 2.0 has no name ("further
#: names can be introduced by vendors"), so the folder is FMI 3.0's platform tuple
#: aarch64-linux (fmpy.platform_tuple on such a host)
PLATFORMS: dict[str, Platform] = {
    HOST_PLATFORM: Platform(HOST_PLATFORM, ".so", None, (), (), (), _LINUX_LIBS, "gcc cmake"),
    "win64": Platform(
        "win64",
        ".dll",
        "x86_64-w64-mingw32-gcc",
        # libgcc linked in: the DLL needs no MinGW DLL at run time (FMI 2.0: "shared
        # libraries should be statically linked against their dependencies"); the
        # assembler writes every vector move unaligned (vmovupd): Win64 aligns the stack to
        # 16 bytes only, and GCC may spill ymm registers with aligned moves (GCC PR 54412)
        ("-static-libgcc", "-Wa,-muse-unaligned-vector-move"),
        ("wine",),
        (("WINEDEBUG", "-all"),),
        frozenset({"kernel32.dll", "msvcrt.dll"}),
        "gcc-mingw-w64-x86-64 wine",
    ),
    "aarch64-linux": Platform(
        "aarch64-linux",
        ".so",
        "aarch64-linux-gnu-gcc",
        ("-fPIC",),
        ("qemu-aarch64", "-L", "/usr/aarch64-linux-gnu"),
        (),
        _LINUX_LIBS,
        "gcc-aarch64-linux-gnu libc6-dev-arm64-cross qemu-user",
    ),
}
CROSS_PLATFORMS = tuple(name for name in PLATFORMS if name != HOST_PLATFORM)


def platform(name: str) -> Platform:
    """The :class:`Platform` called ``name``; ValueError naming the known ones."""
    if name not in PLATFORMS:
        raise ValueError(f"platform {name!r}: not one of {', '.join(PLATFORMS)}")
    return PLATFORMS[name]


def available_platforms() -> list[str]:
    """The cross platforms whose cross-compiler is on PATH (the default build's)."""
    return [name for name in CROSS_PLATFORMS if PLATFORMS[name].compiler()]


def resolve_platforms(names: Iterable[str] | None) -> list[str]:
    """The cross platforms to build: ``names`` (checked: known, not the host's, compiler
    on PATH; ToolchainError naming the Debian packages otherwise), or by default
    (None) every one whose cross-compiler is on PATH."""
    if names is None:
        return available_platforms()
    out: list[str] = []
    for name in names:
        p = platform(name)
        if name == HOST_PLATFORM:
            continue  # always built
        if p.compiler() is None:
            raise ToolchainError(
                f"platform {name!r} needs the cross-compiler {p.cc}, not found on PATH "
                f"(Debian/Ubuntu: apt-get install {p.packages})"
            )
        if name not in out:
            out.append(name)
    return out


def fmi2_functions() -> list[str]:
    """The FMI 2.0 functions (Model Exchange and Co-Simulation) declared in fmpy's
    ``fmi2Functions.h``: what every binary must export."""
    from ..fmu.shim import fmi2_header_dir

    text = (fmi2_header_dir() / "fmi2Functions.h").read_text()
    return sorted(set(re.findall(r"FMI2_Export\s+fmi2\w+TYPE\s+(fmi2\w+)\s*;", text)))


def _tool(p: Platform, name: str) -> str:
    """The binutils tool ``name`` (objdump, nm) for platform p: the cross one beside its
    compiler, else the host's."""
    if p.cc:
        cross = shutil.which(p.cc[: -len("gcc")] + name)
        if cross:
            return cross
    found = shutil.which(name)
    if found is None:
        raise ToolchainError(f"{name} not found on PATH (Debian/Ubuntu: apt-get install binutils)")
    return found


def _run(cmd: Sequence[str]) -> str:
    r = subprocess.run(list(cmd), capture_output=True, text=True, timeout=120)
    if r.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed:\n{r.stdout}\n{r.stderr}")
    return r.stdout


def library_interface(p: Platform, lib: Path) -> tuple[list[str], list[str]]:
    """(the functions ``lib`` exports, the libraries it imports), read with the platform's
    objdump (PE export table and DLL Name lines) or nm -D / objdump -p (ELF NEEDED)."""
    if p.suffix == ".dll":
        text = _run([_tool(p, "objdump"), "-p", str(lib)])
        table = text.split("[Ordinal/Name Pointer] Table", 1)
        names = re.findall(r"^\s*\[\s*\d+\]\s+(\S+)\s*$", table[1], re.M) if len(table) > 1 else []
        imports = re.findall(r"^\s*DLL Name:\s*(\S+)", text, re.M)
    else:
        syms = _run([_tool(p, "nm"), "-D", "--defined-only", str(lib)])
        names = [ln.split()[-1] for ln in syms.splitlines() if ln.split()[1:2] == ["T"]]
        imports = re.findall(
            r"^\s*NEEDED\s+(\S+)", _run([_tool(p, "objdump"), "-p", str(lib)]), re.M
        )
    return sorted(names), sorted(imports)


def check_binary(p: Platform, lib: Path) -> None:
    """RuntimeError unless ``lib`` exports every FMI 2.0 function (and, for a DLL, which
    exports only what is marked, nothing else) and imports only ``p.system_libs``."""
    exported, imports = library_interface(p, lib)
    want = fmi2_functions()
    fmi = sorted(n for n in exported if n.startswith("fmi2"))
    if fmi != want or (p.suffix == ".dll" and exported != want):
        raise RuntimeError(
            f"{lib} ({p.folder}) exports {exported}, expected the FMI 2.0 functions {want}"
        )
    extra = sorted(i for i in imports if i.lower() not in p.system_libs)
    if extra:
        raise RuntimeError(
            f"{lib} ({p.folder}) needs {extra} at run time; allowed: {sorted(p.system_libs)}"
        )


def compile_cross(unzipdir: str | Path, name: str) -> Path:
    """Cross-compile ``unzipdir/sources`` (the modelDescription's SourceFiles) for platform
    ``name`` into ``unzipdir/binaries/<folder>/<modelIdentifier><suffix>``, check it
    (:func:`check_binary`) and return it."""
    from ..fmu.shim import compile_c

    p = platform(name)
    cc = p.compiler()
    if cc is None:
        raise ToolchainError(
            f"platform {name!r} needs {p.cc} (Debian/Ubuntu: apt-get install {p.packages})"
        )
    unzipdir = Path(unzipdir)
    md = fromstring((unzipdir / "modelDescription.xml").read_text())
    cs = md.find("CoSimulation")
    if cs is None:
        raise ValueError(f"{unzipdir}/modelDescription.xml has no CoSimulation element")
    sources = [unzipdir / "sources" / str(f.get("name")) for f in cs.iter("File")]
    out = unzipdir / "binaries" / p.folder / f"{cs.get('modelIdentifier')}{p.suffix}"
    out.parent.mkdir(parents=True, exist_ok=True)
    # the flags of the host's CMake Release build: -O3 -DNDEBUG, C99, libm
    flags = ("-O3", "-DNDEBUG", "-shared", *p.flags, f"-I{unzipdir / 'sources'}")
    compile_c(sources, out, flags=flags, libs=("-lm",), cc=cc)
    check_binary(p, out)
    return out
