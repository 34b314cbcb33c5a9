"""The compiled runtime for ``hsvcs heating``, ``hsvcs margin --heating aerodynamic`` and
``hsvcs study heating`` (issue 21; docs/cli.md, "Computed heating").

The installed package holds no binary: ``libhsvcs_runtime.so`` is built with the pythonfmu
FMU (:func:`hsvcs.native.build.build_runtime`). The CLI builds the same library once into
the user cache (:func:`cache_dir`), under a name keyed by the hash of the package's
sources (:func:`source_key`: a changed or reinstalled package builds anew), and steps the
chordwise field with it (:class:`hsvcs.fmu.compiled.CompiledThermal`: the same ROS2 step
as the Python path, equal to rounding). Without a C compiler, with
``HSVCS_FMU_RUNTIME=python`` (:data:`hsvcs.fmu.compiled.FORCE_ENV`, the FMU's switch) or
``--runtime python``, the field is integrated in Python; a compiler that is missing or a
build that fails is said once on stderr.
"""

from __future__ import annotations

import hashlib
import os
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

__all__ = [
    "CACHE_ENV",
    "RUNTIMES",
    "cache_dir",
    "integrator",
    "runtime_library",
    "source_key",
]

CACHE_ENV = "HSVCS_CACHE_DIR"
"""Environment variable: the directory of the cached build (default
``$XDG_CACHE_HOME/hsvcs``, else ``~/.cache/hsvcs``)."""
RUNTIMES = ("auto", "python")
"""``--runtime``: auto (the compiled thermal step where it exists) or python (the reference)."""

_PACKAGE = Path(__file__).resolve().parents[1]
_SAID: set[str] = set()


def cache_dir() -> Path:
    """Where the CLI keeps its build of the compiled runtime."""
    env = os.environ.get(CACHE_ENV, "").strip()
    if env:
        return Path(env)
    xdg = os.environ.get("XDG_CACHE_HOME", "").strip()
    return (Path(xdg) if xdg else Path.home() / ".cache") / "hsvcs"


#: what the library is generated from (hsvcs.native.generator reads the model, the FMU's
#: variable table and messages, the shipped configurations): folders and files of the package
_SOURCES = ("model", "fmu", "native", "data", "__init__.py", "build.py")


def source_key() -> str:
    """sha256 (16 hex digits) of every source the library is generated from
    (:data:`_SOURCES`: the Python, C and TOML files, names and contents), the Python
    version and the platform."""
    h = hashlib.sha256(f"{sys.version_info[:2]} {sys.platform}\n".encode())
    for top in _SOURCES:
        root = _PACKAGE / top
        for p in sorted(root.rglob("*")) if root.is_dir() else [root]:
            if p.suffix in (".py", ".c", ".h", ".toml") and "__pycache__" not in p.parts:
                h.update(p.relative_to(_PACKAGE).as_posix().encode() + b"\0" + p.read_bytes())
    return h.hexdigest()[:16]


def _say(why: str) -> None:
    """One line on stderr per reason and process."""
    if why not in _SAID:
        _SAID.add(why)
        print(
            f"hsvcs: note: compiled thermal step not used ({why}): the field is integrated "
            "in Python (same results to rounding)",
            file=sys.stderr,
        )


def _build(dest: Path) -> None:
    """Build the library into ``dest`` atomically (a concurrent build writes its own file)."""
    from ..build import build_info, data_dir
    from ..native.build import build_runtime

    dest.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=dest.name + ".", dir=dest.parent)
    os.close(fd)
    try:
        build_runtime(tmp, data_dir(), build_info()["n_exposed"])
        os.replace(tmp, dest)
        for old in dest.parent.glob(f"{dest.name.split('-')[0]}-*.so"):
            if old != dest:  # the builds of other sources
                old.unlink(missing_ok=True)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def runtime_library() -> tuple[Any, str]:
    """The loaded :class:`hsvcs.fmu.compiled.RuntimeLibrary` of the cache (built first if
    missing) and "", or None and why not."""
    from ..fmu.compiled import LIBRARY, forced, load_runtime

    if forced():
        return load_runtime(None)
    path = cache_dir() / f"{Path(LIBRARY).stem}-{source_key()}.so"
    if not path.is_file():
        try:
            _build(path)
        except (RuntimeError, OSError) as e:  # no compiler, an unwritable cache
            return None, f"the runtime could not be built: {str(e).splitlines()[0]}"
    return load_runtime(path)


def integrator(runtime: str = "auto") -> Callable[[Any], Any] | None:
    """``runtime`` (:data:`RUNTIMES`) as what :func:`hsvcs.analysis.heating_history.heating_history`
    takes: a function of a :class:`hsvcs.model.coupling.ThermalCoupling` giving its
    :data:`~hsvcs.analysis.heating_history.FieldAdvance`, compiled where the library takes
    the coupling (else the Python one), or None (the Python path) for ``python``, with
    HSVCS_FMU_RUNTIME=python or when the library cannot be had (said once)."""
    if runtime == "python":
        return None
    lib, why = runtime_library()
    if lib is None:
        from ..fmu.compiled import forced

        if not forced():  # asked for: nothing to say
            _say(why)
        return None

    def of(coupling: Any) -> Any:
        from ..analysis.heating_history import python_advance
        from ..fmu.compiled import CompiledThermal

        fallback = python_advance(coupling)
        try:
            return CompiledThermal(lib, coupling, fallback)
        except ValueError as e:  # e.g. more cells than the library takes
            _say(str(e))
            return fallback

    return of
