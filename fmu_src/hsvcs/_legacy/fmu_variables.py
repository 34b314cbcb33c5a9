"""Deprecated: use ``hsvcs.fmu.variables`` (this alias goes in hsvcs 0.3)."""

import importlib

importlib.import_module(__name__.rpartition(".")[0] + "._legacy").alias(__name__)
