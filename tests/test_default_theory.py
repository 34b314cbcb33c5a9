"""Issue 19's default: a configuration that does not say ``[aerodynamics] theory`` takes local
piston theory; the thesis' configurations say classical; every default model (no config, the
FMUs' ``config = ""``, the builds) is the one shipped file DEFAULT_CONFIG (docs/configurations.md).
"""

from __future__ import annotations

import argparse
import re
import tomllib
from pathlib import Path

import pytest

from hsvcs.analysis.studies import THESIS_GEOMETRIES, thesis_config
from hsvcs.build import data_dir
from hsvcs.cli.common import load_cli_config
from hsvcs.fmu.slave import load_for_fmu
from hsvcs.fmu.variables import SPEC_BY_NAME, VARIABLES
from hsvcs.model.config import (
    DEFAULT_CONFIG,
    SurfaceConfig,
    from_mapping,
    load_config,
    resolve_config_name,
    shipped_configs,
    thesis_defaults,
)
from hsvcs.model.system import load_model
from hsvcs.native import generator
from hsvcs.validation.scenarios import config_sha256

ROOT = Path(__file__).resolve().parents[1]
PLATE = "[planform]\ntaper = 0.75\n\n[discretization]\nn_modes = 8\n"
"""A user's plate that says nothing about the aerodynamics (n_modes fixed: quick)."""


def test_a_config_built_in_python_is_local():
    assert SurfaceConfig().aerodynamics.theory == "local"
    assert from_mapping({}).aerodynamics.theory == "local"
    assert from_mapping({"aerodynamics": {}}).aerodynamics.theory == "local"


@pytest.mark.parametrize("aero", ["", "\n[aerodynamics]\n", '\n[aerodynamics]\ntheory = "local"\n'])
def test_a_file_that_does_not_say_theory_is_local(tmp_path, aero):
    """No [aerodynamics] table, an empty one: the same configuration as saying 'local'; the
    model and the CLI (no --aero) follow it."""
    p = tmp_path / "mine.toml"
    p.write_text(PLATE + aero)
    cfg = load_config(p)
    assert cfg.aerodynamics.theory == "local"
    said = from_mapping(tomllib.loads(PLATE + '[aerodynamics]\ntheory = "local"\n'), str(p))
    assert cfg == said
    assert load_model(p).theory == "local"
    args = argparse.Namespace(config=str(p), aero=None)
    assert load_cli_config(args).aerodynamics.theory == "local"
    args = argparse.Namespace(config=str(p), aero="classical")
    assert load_cli_config(args).aerodynamics.theory == "classical"


def test_the_thesis_configurations_say_classical():
    """Every shipped file (and its models/ link) writes theory = "classical" itself."""
    names = shipped_configs()
    assert DEFAULT_CONFIG in names
    for name in names:
        text = resolve_config_name(name).read_text(encoding="utf-8")
        assert tomllib.loads(text)["aerodynamics"]["theory"] == "classical", name
        assert load_config(name).aerodynamics.theory == "classical", name
        link = ROOT / "models" / f"{name}.toml"
        assert link.read_text(encoding="utf-8") == text, name
    for name in THESIS_GEOMETRIES:
        assert thesis_config(name).aerodynamics.theory == "classical", name
        assert thesis_config(name, theory="local").aerodynamics.theory == "local", name


def test_no_config_is_the_shipped_default_file():
    """load_config(None) is the file DEFAULT_CONFIG, field for field, and the thesis' Table 1
    built in Python (thesis_defaults) is that file too."""
    shipped = load_config(DEFAULT_CONFIG)
    assert load_config(None) == shipped == thesis_defaults()
    assert config_sha256(load_config(None)) == config_sha256(shipped)
    assert load_model(None).config == shipped


def test_the_pythonfmu_fmus_default_parameters_load_the_default_file():
    """config = "" and no parameter set (a host that sets nothing): the model of the file."""
    params = {s.name: s.start for s in VARIABLES if s.causality == "parameter"}
    assert params["config"] == ""
    model, _ = load_for_fmu(params, set(), SPEC_BY_NAME, None)
    assert model.config == load_config(DEFAULT_CONFIG)
    assert model.theory == "classical"


def test_the_native_fmus_default_is_the_default_file_and_its_theory(tmp_path):
    """The native generator's config = "" is DEFAULT_CONFIG wherever it is in the baked list,
    and aero_theory starts at the default configuration's theory: 'local' for a design of
    one's own that does not say, 'classical' for the square plate."""
    mine = tmp_path / "mine.toml"
    mine.write_text(PLATE)
    baked = generator.load_configs([str(mine), DEFAULT_CONFIG], data_dir())
    assert baked[1].model.config == load_config(DEFAULT_CONFIG)

    def default_and_start(configs: list[generator.BakedConfig]) -> tuple[str, str]:
        files, _ = generator.generate(configs, 8)
        index = re.search(r"CFG_DEFAULT\s+(\d+)", files["sources/model_config.h"])
        start = re.search(
            r'name="aero_theory".*?<String start="(\w+)"', files["modelDescription.xml"], re.S
        )
        assert index is not None and start is not None
        return configs[int(index.group(1))].name, start.group(1)

    assert default_and_start(baked) == (DEFAULT_CONFIG, "classical")
    assert default_and_start(baked[:1]) == ("mine", "local")
