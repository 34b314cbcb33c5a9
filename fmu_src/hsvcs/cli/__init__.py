"""The ``hsvcs`` command line: :func:`main` (the console script) and :func:`build_parser`.

:mod:`.common` holds the options every subcommand shares, :mod:`.commands` the analysis
and FMU commands, :mod:`.heating` the computed-heating ones.
"""

from __future__ import annotations

from .commands import build_parser, main

__all__ = ["build_parser", "main"]
