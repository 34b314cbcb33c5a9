"""Build the HSVControlSurface co-simulation FMU.

    python build_fmu.py [--dest models/HSVControlSurface.fmu] [--model auto|real|standin]

The FMU embeds the ``hsvcs`` package (with its data/*.toml configs) and
pythonfmu in ``resources/``; pythonfmu puts ``resources/`` first on sys.path
when the FMU is instantiated, so the FMU runs where only numpy and scipy are
installed next to Python. ``--model`` selects the model backend, written with
the number of exposed modes n (Q[k], q_modal[k]; = n of the default
configuration) to ``resources/hsvcs_fmu.json``: ``real`` = hsvcs.system,
``standin`` = the stand-in linear model of hsvcs.fmu, ``auto`` = real if
present.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
SRC = HERE / "fmu_src"
SCRIPT = SRC / "HSVControlSurface.py"
DEFAULT_DEST = HERE / "models" / "HSVControlSurface.fmu"

_IGNORE = shutil.ignore_patterns("__pycache__", "*.pyc", "*.pyo", "*.egg-info", ".*")


def default_n_modes(model: str) -> int:
    """n of the built FMU: the number of modes of the default configuration."""
    if str(SRC) not in sys.path:
        sys.path.insert(0, str(SRC))
    from hsvcs.fmu import resolve_load_model

    load_model, _ = resolve_load_model(model)
    return int(load_model(None).n)


def build(dest: str | Path = DEFAULT_DEST, model: str = "auto") -> Path:
    """Build the FMU at ``dest`` (a .fmu path or a directory); returns its path."""
    from pythonfmu.builder import FmuBuilder

    if model not in ("auto", "real", "standin"):
        raise ValueError(f"model = {model!r}: expected auto, real or standin")
    dest = Path(dest)
    if dest.suffix != ".fmu":
        dest = dest / "HSVControlSurface.fmu"
    dest.parent.mkdir(parents=True, exist_ok=True)
    if str(SRC) not in sys.path:
        sys.path.insert(0, str(SRC))
    with tempfile.TemporaryDirectory(prefix="hsvcs_fmu_") as tmp:
        stage = Path(tmp)
        shutil.copytree(SRC / "hsvcs", stage / "hsvcs", ignore=_IGNORE)
        info = {"model": model, "n_exposed": default_n_modes(model)}
        (stage / "hsvcs_fmu.json").write_text(json.dumps(info) + "\n")
        out = FmuBuilder.build_FMU(
            SCRIPT, dest=dest,
            project_files=[stage / "hsvcs", stage / "hsvcs_fmu.json"],
            canGetAndSetFMUstate=True, canSerializeFMUstate=True,
            canHandleVariableCommunicationStepSize=True)
    return Path(out)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dest", default=str(DEFAULT_DEST), help="FMU file or directory")
    ap.add_argument("--model", default="auto", choices=("auto", "real", "standin"))
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    path = build(args.dest, args.model)
    print(f"wrote {path} ({path.stat().st_size / 1024:.0f} KiB, model={args.model}) "
          f"in {time.perf_counter() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
