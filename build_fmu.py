"""Build the HSVControlSurface co-simulation FMU from a checkout: ``hsvcs build-fmu``
(:mod:`hsvcs.build`) with this checkout's models/ and docs/variables.md as defaults.

    python build_fmu.py [--dest models/HSVControlSurface.fmu] [--variables-doc [docs/variables.md]]
    python build_fmu.py --native [--dest models/] [--config NAME_OR_FILE ...]
"""

from pathlib import Path

from hsvcs.build import main

if __name__ == "__main__":
    raise SystemExit(main(root=Path(__file__).resolve().parent))
