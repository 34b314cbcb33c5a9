"""The import paths of hsvcs 0.1, kept for one minor version (removed in 0.3).

hsvcs 0.2 put its modules into layered subpackages (:mod:`hsvcs.model`,
:mod:`hsvcs.analysis`, :mod:`hsvcs.fmu`, :mod:`hsvcs.validation`, :mod:`hsvcs.cli`).
This folder is on ``hsvcs.__path__``, so ``import hsvcs.system`` finds
``_legacy/system.py``, which warns ``DeprecationWarning`` (naming the new path) and
puts the new module in its place: ``hsvcs.system is hsvcs.model.system``.
"""

from __future__ import annotations

import importlib
import sys
import types
import warnings
from pathlib import Path

MOVED: dict[str, tuple[str, ...]] = {
    **{
        m: (f"model.{m}",)
        for m in (
            "config limits units geometry quadrature basis structure thermal aero surface "
            "system atmosphere edgeflow heating"
        ).split()
    },
    "coupling": ("model.coupling", "analysis.heating_history"),
    **{
        m: (f"analysis.{m}",)
        for m in (
            "flutter boundary typical_section statespace response trajectory manoeuvre "
            "sweep studies fig15 plots progress"
        ).split()
    },
    "fmu_variables": ("fmu.variables",),
    "fmu_monitor": ("fmu.monitor",),
    "fmu_heating": ("fmu.heating",),
    "stepper": ("fmu.stepper",),
    "pythonfmu_shim": ("fmu.shim",),
    "scenarios": ("validation.scenarios",),
    "crosscheck": ("validation.crosscheck",),
    "hostrun": ("validation.hostrun",),
    "cli_heating": ("cli.heating",),
}
"""Old module (under hsvcs) -> the module(s) that hold its names now."""

REMOVED_IN = "0.3"
_PACKAGE = str(Path(__file__).resolve().parent.parent)  # hsvcs/ (or the FMU's _hsvcs_fmu/)


def _stacklevel() -> int:
    """stacklevel for :func:`warnings.warn` in :func:`deprecated` that names the first
    frame outside the package and the import machinery (warnings itself skips, without
    counting them, the frames of importlib's bootstrap)."""
    level = 2
    frame: types.FrameType | None = sys._getframe(2)  # the caller of deprecated()
    while frame is not None:
        name = frame.f_code.co_filename
        if "importlib" in name and "_bootstrap" in name:
            frame = frame.f_back
            continue
        if not (name.startswith(_PACKAGE) or frame.f_globals.get("__name__") == "importlib"):
            break
        frame, level = frame.f_back, level + 1
    return level


def deprecated(old: str, new: str) -> None:
    """Warn that ``old`` is deprecated in favour of ``new`` (both full dotted names)."""
    warnings.warn(
        f"{old} is deprecated and will be removed in hsvcs {REMOVED_IN}: use {new} instead",
        DeprecationWarning,
        stacklevel=_stacklevel(),
    )


def alias(name: str) -> None:
    """Called by ``_legacy/<old>.py`` running as module ``name`` (e.g. ``hsvcs.system``):
    warn, and replace it in ``sys.modules`` by its new module (or, for a module that
    was split, by a module holding the public names of each part)."""
    top, _, old = name.rpartition(".")
    targets = [f"{top}.{t}" for t in MOVED[old]]
    deprecated(name, " and ".join(targets))
    modules = [importlib.import_module(t) for t in targets]
    if len(modules) == 1:
        sys.modules[name] = modules[0]
        return
    merged = types.ModuleType(name, f"Deprecated: the names of {', '.join(targets)}.")
    for m in modules:
        for key in getattr(m, "__all__", [k for k in vars(m) if not k.startswith("_")]):
            setattr(merged, key, getattr(m, key))
    sys.modules[name] = merged
