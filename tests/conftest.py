"""Shared fixtures: model configurations and built surfaces (cached per session)."""
from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import pytest

from hsvcs.config import SurfaceConfig, load_config
from hsvcs.surface import SurfaceMatrices, build_surface

ROOT = Path(__file__).resolve().parents[1]
MODELS = ROOT / "models"


@lru_cache(maxsize=None)
def surface(name: str = "square", **overrides) -> SurfaceMatrices:
    """Built surface of models/<name>.toml with overrides (cached)."""
    cfg = load_config(MODELS / f"{name}.toml")
    if overrides:
        cfg = cfg.with_overrides(**overrides)
    return build_surface(cfg)


@pytest.fixture(scope="session")
def square() -> SurfaceMatrices:
    return surface("square")


@pytest.fixture(scope="session")
def default_config() -> SurfaceConfig:
    return SurfaceConfig()
