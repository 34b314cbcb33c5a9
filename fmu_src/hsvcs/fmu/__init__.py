"""The pythonfmu FMU's runtime (docs/fmu.md).

- :mod:`.variables`: the variable table both FMUs are generated from;
- :mod:`.stepper`: the exact held-input stepper (:mod:`.compiled`: its compiled runtime);
  :mod:`.heating`: the wall temperatures and the aerodynamic-heating field;
  :mod:`.monitor`: the validity warnings;
- :mod:`.slave`: :class:`~.slave.SlaveCore`, the coordinator the slave script adapts;
- :mod:`.shim`: the C shim in front of pythonfmu's binary (:mod:`.fastpath`: the block by
  which it serves the per-step calls in C); ``scripts/``: the pythonfmu
  slaves (package data, they import the FMU's private copy ``_hsvcs_fmu``).

``hsvcs.fmu.SlaveCore`` and the other names of 0.1's ``hsvcs.fmu`` module still resolve,
with a ``DeprecationWarning``, until hsvcs 0.3: import them from :mod:`hsvcs.fmu.slave`.
"""

from __future__ import annotations

import importlib
from typing import Any

_SUBMODULES = frozenset(
    {"compiled", "fastpath", "heating", "monitor", "shim", "slave", "stepper", "variables"}
)


def __getattr__(name: str) -> Any:
    """0.1's ``hsvcs.fmu.<name>``: the name from :mod:`.slave`, with a warning."""
    if name.startswith("_") or name in _SUBMODULES:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    slave = importlib.import_module(f"{__name__}.slave")
    if not hasattr(slave, name):
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    legacy = importlib.import_module(__name__.rpartition(".")[0] + "._legacy")
    legacy.deprecated(f"{__name__}.{name}", f"{__name__}.slave.{name}")
    value = getattr(slave, name)
    globals()[name] = value  # warned once
    return value
