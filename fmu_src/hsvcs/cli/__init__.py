"""The ``hsvcs`` command line: :func:`main` (the console script) and :func:`build_parser`.

:mod:`.common` holds the options every subcommand shares, :mod:`.commands` the analysis
and FMU commands, :mod:`.heating` the computed-heating ones.

The other public names of 0.1's ``hsvcs.cli`` module (``load_cli_config``, ``T_MAX``,
``cmd_modes`` ...) still resolve, with a ``DeprecationWarning``, until hsvcs 0.3: import
them from :mod:`hsvcs.cli.common` or :mod:`hsvcs.cli.commands`.
"""

from __future__ import annotations

import importlib
from typing import Any

from .commands import build_parser, main

__all__ = ["build_parser", "main"]

_SUBMODULES = frozenset({"common", "commands", "convergence", "heating"})


def __getattr__(name: str) -> Any:
    """0.1's ``hsvcs.cli.<name>``: the name from :mod:`.common` or :mod:`.commands`, with a
    warning."""
    if name.startswith("_") or name in _SUBMODULES:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    for sub in ("common", "commands"):
        mod = importlib.import_module(f"{__name__}.{sub}")
        if hasattr(mod, name):
            legacy = importlib.import_module(__name__.rpartition(".")[0] + "._legacy")
            legacy.deprecated(f"{__name__}.{name}", f"{__name__}.{sub}.{name}")
            value = getattr(mod, name)
            globals()[name] = value  # warned once
            return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
