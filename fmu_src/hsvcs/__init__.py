"""hsvcs: aerothermoelastic reduced-order model of a hypersonic control surface (SI units).

The model is described in docs/model.md. The package is layered, each layer importing
only from those below it:

- :mod:`hsvcs.model`: the physics (configuration, structure, thermal, aerodynamics,
  heating, the reduced model), plain numpy/scipy;
- :mod:`hsvcs.analysis`: what uses the model to answer a question (flutter boundaries,
  responses, trajectories, studies, plots);
- :mod:`hsvcs.fmu`: the pythonfmu FMU's runtime; :mod:`hsvcs.native`: the native C FMU;
- :mod:`hsvcs.validation`: reference scenarios and the FMU cross-check;
- :mod:`hsvcs.build` (``hsvcs build-fmu``) and :mod:`hsvcs.cli` (the ``hsvcs`` command).
"""

from __future__ import annotations

import os as _os
from importlib.metadata import PackageNotFoundError, version

try:
    __version__: str = version("hsvcs")
    """The package version; its one source is ``[project] version`` in pyproject.toml."""
except PackageNotFoundError:  # a copy that is not installed (the FMU's private _hsvcs_fmu)
    __version__ = "0+unknown"

# the 0.1 import paths (hsvcs.system, hsvcs.boundary, ...): deprecated aliases, see _legacy
__path__.append(_os.path.join(_os.path.dirname(__file__), "_legacy"))
