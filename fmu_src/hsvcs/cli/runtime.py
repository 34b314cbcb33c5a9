"""The compiled runtime for ``hsvcs heating``, ``hsvcs margin --heating aerodynamic`` and
``hsvcs study heating`` (issue 21; docs/cli.md, "Computed heating").

The installed package holds no binary: ``libhsvcs_runtime.so`` is built with the pythonfmu
FMU (:func:`hsvcs.native.build.build_runtime`). The CLI builds the same library once into
the user cache (:func:`cache_dir`; one ``hsvcs: note:`` line on stderr says so before the
~7 s build), under a name keyed by the package's sources (:func:`source_key`: their
sizes and modification times, ~1 ms; a changed or reinstalled package builds anew), and
steps the chordwise field with it (:class:`hsvcs.fmu.compiled.CompiledThermal`: the same
ROS2 step as the Python path, equal to rounding). Without a C compiler, with
``HSVCS_FMU_RUNTIME=python`` (:data:`hsvcs.fmu.compiled.FORCE_ENV`, the FMU's switch) or
``--runtime python``, the field is integrated in Python; a compiler that is missing or a
build that fails is said once on stderr.

The cache is shared by processes and installs: a build writes a temporary file and
renames it into place (atomic; builds are serialized by a lock file where ``fcntl``
exists), and then prunes the cache (:func:`prune`: the :data:`KEEP` most recently used
libraries stay, temporary files of killed builds go after :data:`STALE_TEMP_S`). A
library that vanishes between the check and the load (another process pruned it) is
rebuilt once.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

__all__ = [
    "CACHE_ENV",
    "KEEP",
    "RUNTIMES",
    "STALE_TEMP_S",
    "cache_dir",
    "ensure_library",
    "integrator",
    "library_path",
    "prune",
    "runtime_library",
    "source_key",
]

CACHE_ENV = "HSVCS_CACHE_DIR"
"""Environment variable: the directory of the cached build (default
``$XDG_CACHE_HOME/hsvcs``, else ``~/.cache/hsvcs``)."""
RUNTIMES = ("auto", "python")
"""``--runtime``: auto (the compiled thermal step where it exists) or python (the reference)."""
KEEP = 4
"""Libraries (of other sources: other installs, versions, Pythons) a prune keeps, the most
recently used first (a load sets the file's modification time)."""
STALE_TEMP_S = 3600.0
"""Age [s] after which a build's temporary file is a killed build's and pruned."""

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
_SUFFIXES = (".py", ".c", ".h", ".toml")


def _source_files(root: Path) -> Iterator[os.DirEntry[str]]:
    with os.scandir(root) as it:
        entries = sorted(it, key=lambda e: e.name)
    for e in entries:
        if e.is_dir(follow_symlinks=False):
            if e.name != "__pycache__":
                yield from _source_files(Path(e.path))
        elif e.name.endswith(_SUFFIXES):
            yield e


def source_key() -> str:
    """sha256 (16 hex digits) of the package version, the Python version, the platform and
    every source the library is generated from (:data:`_SOURCES`: the Python, C and TOML
    files' names, sizes, inodes and modification times [ns]; stat only, no file is read).
    An edit, a reinstall or another install gives another key."""
    from .. import __version__

    h = hashlib.sha256(f"{__version__} {sys.version_info[:2]} {sys.platform}\n".encode())
    for top in _SOURCES:
        root = _PACKAGE / top
        if root.is_dir():
            files = [(Path(e.path), e.stat()) for e in _source_files(root)]
        else:
            files = [(root, root.stat())]
        for p, st in files:
            name = p.relative_to(_PACKAGE).as_posix()
            h.update(f"{name}\0{st.st_size} {st.st_ino} {st.st_mtime_ns}\n".encode())
    return h.hexdigest()[:16]


def _stem() -> str:
    """The library's file name without ``.so`` (:data:`hsvcs.fmu.compiled.LIBRARY`)."""
    from ..fmu.compiled import LIBRARY

    return Path(LIBRARY).stem


def library_path(key: str | None = None) -> Path:
    """The cached library of the sources' ``key`` (default :func:`source_key`)."""
    return cache_dir() / f"{_stem()}-{source_key() if key is None else key}.so"


def _say(why: str) -> None:
    """One line on stderr per reason and process."""
    if why not in _SAID:
        _SAID.add(why)
        print(
            f"hsvcs: note: compiled thermal step not used ({why}): the field is integrated "
            "in Python (same results to rounding)",
            file=sys.stderr,
        )


def prune(folder: Path, keep: Path, now: float | None = None) -> list[Path]:
    """Remove from ``folder`` the libraries beyond the :data:`KEEP` most recently modified
    (never ``keep``, the one about to be loaded) and the temporary files of builds older
    than :data:`STALE_TEMP_S` at ``now`` [s since the epoch]; returns what was removed.
    Files that vanish meanwhile (another process pruning) are skipped."""
    now = time.time() if now is None else now
    stem = _stem()

    def mtime(p: Path) -> float | None:
        try:
            return p.stat().st_mtime
        except OSError:
            return None

    libs = [(m, p) for p in folder.glob(f"{stem}-*.so") if (m := mtime(p)) is not None]
    libs.sort(key=lambda mp: (-mp[0], mp[1].name))
    old = [p for _, p in libs[KEEP:] if p != keep]
    temps = folder.glob(f"{stem}-*.so.*")
    old += [p for p in temps if (m := mtime(p)) is not None and m < now - STALE_TEMP_S]
    removed = []
    for p in old:
        with contextlib.suppress(OSError):
            p.unlink()
            removed.append(p)
    return removed


class _SourcesChanged(RuntimeError):
    """The package's sources changed while the library was built from them."""


@contextlib.contextmanager
def _build_lock(folder: Path) -> Iterator[None]:
    """Serialize the builds into ``folder`` (the atomic rename alone is safe; the lock only
    spares a second process the same build). A killed holder releases it."""
    try:
        import fcntl
    except ImportError:  # no flock: builds may run twice, each renames a whole file
        yield
        return
    with open(folder / f"{_stem()}.lock", "a") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


def _build(dest: Path, key: str) -> None:
    """Build the library of the sources' ``key`` into ``dest``: into a temporary file, renamed
    into place unless the sources changed meanwhile (:class:`_SourcesChanged`); then
    :func:`prune`."""
    from ..build import build_info, data_dir
    from ..native.build import build_runtime

    fd, tmp = tempfile.mkstemp(prefix=dest.name + ".", dir=dest.parent)
    os.close(fd)
    try:
        build_runtime(tmp, data_dir(), build_info()["n_exposed"])
        now = source_key()
        if now != key:
            raise _SourcesChanged(f"the sources changed during the build ({key} -> {now})")
        os.replace(tmp, dest)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    prune(dest.parent, dest)


def ensure_library(attempts: int = 3) -> Path:
    """The cached library of the current sources, built first if missing (one note on
    stderr before the build; another build of the same sources waits for the lock). Raises
    RuntimeError (no compiler, a failed build, sources changing during ``attempts`` builds)
    or OSError (an unwritable cache)."""
    for _ in range(attempts):
        key = source_key()
        path = library_path(key)
        if path.is_file():
            return path
        path.parent.mkdir(parents=True, exist_ok=True)
        note = (
            f"hsvcs: note: building the compiled thermal step once for these sources "
            f"(about 7 s) into {path.parent} (--runtime python skips it)"
        )
        if note not in _SAID:  # once per process (a failing build is then said by _say)
            _SAID.add(note)
            print(note, file=sys.stderr)
        with _build_lock(path.parent):
            if path.is_file():  # built by another process meanwhile
                return path
            try:
                _build(path, key)
            except _SourcesChanged:
                continue
        return path
    raise RuntimeError(f"the package's sources changed during {attempts} builds")


def runtime_library() -> tuple[Any, str]:
    """The loaded :class:`hsvcs.fmu.compiled.RuntimeLibrary` of the cache (built first if
    missing, rebuilt once if it vanishes before the load) and "", or None and why not."""
    from ..fmu import compiled

    if compiled.forced():
        return compiled.load_runtime(None)
    for _ in range(2):  # a library pruned before it loads is rebuilt once
        try:
            path = ensure_library()
        except (RuntimeError, OSError) as e:  # no compiler, an unwritable cache
            return None, f"the runtime could not be built: {str(e).splitlines()[0]}"
        lib, why = compiled.load_runtime(path)
        if lib is not None:
            with contextlib.suppress(OSError):  # most recently used (prune); read-only cache
                os.utime(path)
            return lib, ""
        if path.exists():  # a file that does not load
            return None, why
    return None, f"the cached runtime {path} was removed twice before it loaded (pruned?)"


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
