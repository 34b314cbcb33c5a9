"""Build the HSVControlSurface co-simulation FMU.

    python build_fmu.py [--dest models/HSVControlSurface.fmu]

The FMU embeds the ``hsvcs`` package and pythonfmu in ``resources/``; pythonfmu
puts ``resources/`` first on sys.path when the FMU is instantiated, so the FMU
runs where only numpy and scipy are installed next to Python. The
configurations ``models/*.toml`` are shipped as ``resources/hsvcs/data/`` (the
``config`` parameter accepts their names, e.g. ``taper_075_sweep_5``), and the
number of exposed modes n (Q[k], q_modal[k]; = n of the default configuration)
is written to ``resources/hsvcs_fmu.json``.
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
MODELS = HERE / "models"
DEFAULT_DEST = MODELS / "HSVControlSurface.fmu"

_IGNORE = shutil.ignore_patterns("__pycache__", "*.pyc", "*.pyo", "*.egg-info", ".*")


def default_n_modes() -> int:
    """n of the built FMU: the number of modes of the default configuration."""
    if str(SRC) not in sys.path:
        sys.path.insert(0, str(SRC))
    from hsvcs.system import load_model

    return int(load_model(None).n)


def build_fmu(script: str | Path, dest: str | Path, extra_packages: tuple[str, ...] = (),
              extra_files: dict[str, str] | None = None) -> Path:
    """Build the pythonfmu slave ``script`` into ``dest`` (a .fmu path or a directory).

    The FMU's resources hold the ``hsvcs`` package (with ``models/*.toml`` as
    ``hsvcs/data/``), the installed pure-Python packages named in
    ``extra_packages`` and ``extra_files`` (name -> text)."""
    import importlib

    from pythonfmu.builder import FmuBuilder

    script, dest = Path(script), Path(dest)
    if dest.suffix != ".fmu":
        dest = dest / f"{script.stem}.fmu"
    dest.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="hsvcs_fmu_") as tmp:
        stage = Path(tmp)
        files = [stage / "hsvcs"]
        shutil.copytree(SRC / "hsvcs", stage / "hsvcs", ignore=_IGNORE)
        data = stage / "hsvcs" / "data"
        data.mkdir(exist_ok=True)
        for cfg in sorted(MODELS.glob("*.toml")):
            shutil.copy2(cfg, data / cfg.name)
        for name in extra_packages:
            src = Path(importlib.import_module(name).__file__).parent
            shutil.copytree(src, stage / name, ignore=_IGNORE)
            files.append(stage / name)
        for name, text in (extra_files or {}).items():
            (stage / name).write_text(text)
            files.append(stage / name)
        out = FmuBuilder.build_FMU(
            script, dest=dest, project_files=files,
            canGetAndSetFMUstate=True, canSerializeFMUstate=True,
            canHandleVariableCommunicationStepSize=True)
    return Path(out)


def build(dest: str | Path = DEFAULT_DEST) -> Path:
    """Build HSVControlSurface.fmu at ``dest`` (a .fmu path or a directory)."""
    info = {"n_exposed": default_n_modes()}
    return build_fmu(SCRIPT, dest, extra_files={"hsvcs_fmu.json": json.dumps(info) + "\n"})


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dest", default=str(DEFAULT_DEST), help="FMU file or directory")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    path = build(args.dest)
    print(f"wrote {path} ({path.stat().st_size / 1024:.0f} KiB) in {time.perf_counter() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
