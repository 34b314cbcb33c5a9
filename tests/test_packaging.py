"""Packaging: one version source, the licence, shipped configurations, no import side effects."""

from __future__ import annotations

import subprocess
import sys
import tomllib
from importlib import resources

from hsvcs import __version__
from hsvcs.cli import main


def test_version_has_one_source(root, capsys):
    pyproject = tomllib.loads((root / "pyproject.toml").read_text())
    assert __version__ == pyproject["project"]["version"]
    try:
        main(["--version"])
    except SystemExit as exc:
        assert exc.code == 0
    assert capsys.readouterr().out.strip() == f"hsvcs {pyproject['project']['version']}"


def test_license_file_matches_pyproject(root):
    pyproject = tomllib.loads((root / "pyproject.toml").read_text())
    assert pyproject["project"]["license"] == "MIT"
    text = (root / "LICENSE").read_text()
    assert text.startswith("MIT License") and "WITHOUT WARRANTY OF ANY KIND" in text


def test_pythonfmu_bounded_to_the_tested_series(root):
    deps = tomllib.loads((root / "pyproject.toml").read_text())["project"]["dependencies"]
    assert "pythonfmu>=0.7,<0.8" in deps
    assert not any(d.startswith("tqdm") for d in deps)  # an extra: progress bars only


def test_configurations_ship_as_package_data(root):
    """The package data glob of pyproject covers every shipped file, and models/ holds
    the same files (links) for users of a checkout."""
    pyproject = tomllib.loads((root / "pyproject.toml").read_text())
    assert "data/*.toml" in pyproject["tool"]["setuptools"]["package-data"]["hsvcs"]
    shipped = sorted(
        p.name for p in (resources.files("hsvcs") / "data").iterdir() if p.name.endswith(".toml")
    )
    assert len(shipped) == 5
    for name in shipped:
        assert (root / "models" / name).read_bytes() == (
            resources.files("hsvcs") / "data" / name
        ).read_bytes()


def test_no_side_effects_on_import():
    """Importing the package's modules neither loads pythonfmu nor matplotlib (no backend
    is chosen for the host), and the CLI parser builds without them."""
    code = (
        "import sys\n"
        "import hsvcs.analysis.fig15, hsvcs.analysis.plots, hsvcs.analysis.studies, "
        "hsvcs.analysis.sweep, hsvcs.cli, "
        "hsvcs.analysis.boundary, hsvcs.analysis.trajectory\n"
        "hsvcs.cli.build_parser()\n"
        "bad = [m for m in ('pythonfmu', 'matplotlib', 'fmpy', 'dask', 'tqdm') "
        "if m in sys.modules]\n"
        "assert not bad, bad\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
