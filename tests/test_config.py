"""Configuration loading and validation."""

from __future__ import annotations

import math

import pytest

from hsvcs.model.config import ConfigError, SurfaceConfig, from_mapping, load_config


def test_shipped_configs_load_and_square_is_the_default():
    from hsvcs.model.config import shipped_configs

    for name in shipped_configs():
        assert load_config(name).name == name
    sq = load_config("square")
    assert sq.material == SurfaceConfig().material
    assert sq.planform == SurfaceConfig().planform
    assert sq.discretization == SurfaceConfig().discretization


def test_shipped_names_and_paths_give_the_same_configuration(tmp_path, root):
    from hsvcs.model.config import resolve_config_name, shipped_configs

    assert set(shipped_configs()) == {
        "square",
        "taper_085",
        "taper_075",
        "taper_075_sweep_5",
        "validation_r050_sweep_10",
    }
    assert (
        load_config("taper_075")
        == load_config("taper_075.toml")
        == load_config(root / "models" / "taper_075.toml")
    )
    assert resolve_config_name("square").name == "square.toml"
    local = tmp_path / "square"  # an existing file wins over a shipped name
    local.write_text('name = "mine"\n[planform]\ntaper = 0.9\n')
    assert load_config(local).planform.taper == 0.9


def test_thesis_sweep_reading():
    # docs/model.md §2: thesis theta = -Lambda at the quarter chord.
    cfg = load_config("taper_075_sweep_5")
    assert cfg.planform.sweep == pytest.approx(math.radians(-5))
    assert cfg.planform.sweep_reference == 0.25
    cfg = load_config("validation_r050_sweep_10")
    assert cfg.planform.sweep == pytest.approx(math.radians(-10))
    assert cfg.planform.taper == 0.5


@pytest.mark.parametrize(
    "data, key, value",
    [
        ({"planform": {"span": -1.0}}, "planform.span", "-1.0"),
        ({"planform": {"root_chord": 0.0}}, "planform.root_chord", "0.0"),
        ({"planform": {"plate_thickness": -0.01}}, "planform.plate_thickness", "-0.01"),
        ({"planform": {"taper": 1.2}}, "planform.taper", "1.2"),
        ({"planform": {"taper": 0.0}}, "planform.taper", "0.0"),
        ({"planform": {"sweep": 1.1}}, "planform.sweep", "1.1"),
        ({"planform": {"sweep": -1.05}}, "planform.sweep", "-1.05"),
        ({"material": {"poisson_ratio": 0.5}}, "material.poisson_ratio", "0.5"),
        ({"material": {"poisson_ratio": 0.0}}, "material.poisson_ratio", "0.0"),
        ({"discretization": {"terms": 0}}, "discretization.terms", "0"),
        ({"discretization": {"stress_terms": 0}}, "discretization.stress_terms", "0"),
        ({"discretization": {"piston_order": 4}}, "discretization.piston_order", "4"),
        (
            {"heating": {"profile": "table", "eta": [0.0, 0.6, 0.5], "tau": [1, 0, 1]}},
            "heating.eta",
            "0.6",
        ),
        (
            {"heating": {"profile": "table", "eta": [0.0, 0.5, 1.2], "tau": [1, 0, 1]}},
            "heating.eta",
            "1.2",
        ),
        (
            {"heating": {"profile": "table", "eta": [-0.1, 0.5, 1.0], "tau": [1, 0, 1]}},
            "heating.eta",
            "-0.1",
        ),
    ],
)
def test_bad_values_name_key_value_and_range(data, key, value):
    with pytest.raises(ConfigError) as err:
        from_mapping(data, source="bad.toml")
    msg = str(err.value)
    assert key in msg and value in msg and "allowed" in msg


def test_unknown_keys_are_errors():
    with pytest.raises(ConfigError, match="planform.spam"):
        from_mapping({"planform": {"spam": 1.0}})
    with pytest.raises(ConfigError, match="geometry"):
        from_mapping({"geometry": {}})
    with pytest.raises(ConfigError, match="unknown override"):
        SurfaceConfig().with_overrides(wingspan=3.0)


def test_overrides_are_validated():
    assert SurfaceConfig().with_overrides(taper=0.75).planform.taper == 0.75
    with pytest.raises(ConfigError, match="taper"):
        SurfaceConfig().with_overrides(taper=2.0)


def test_unreadable_files(tmp_path):
    with pytest.raises(
        ConfigError,
        match="neither a file nor a shipped configuration "
        r"\(shipped: square, ",
    ):
        load_config(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[planform\nspan = ")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_config(bad)


def test_temperature_profiles():
    import numpy as np

    from hsvcs.model.config import Heating

    eta = np.array([0.0, 0.25, 0.5, 1.0])
    np.testing.assert_allclose(Heating().tau_of_eta(eta), [1.35, 1.35 / 4, 0.0, 1.35])
    np.testing.assert_allclose(Heating("uniform", 2.0).tau_of_eta(eta), 2.0)
    tab = Heating("table", 2.0, eta=(0.0, 0.5, 1.0), tau=(1.0, 0.0, 0.5))
    np.testing.assert_allclose(tab.tau_of_eta(eta), [2.0, 1.0, 0.0, 1.0])
