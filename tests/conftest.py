"""Fixtures shared by the tests: one trial of a composed config, and resolved config files as a run writes them."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest
from support import BITTLE, resolved_config

from sweep import compose_config, run_trial


@pytest.fixture
def trial() -> Callable[..., dict]:
    """``trial(*overrides, seed=0)``: the row of one trial of ``config.yaml`` with Hydra overrides."""

    def run(*overrides: str, seed: int = 0) -> dict:
        return run_trial(compose_config(list(overrides)), seed)

    return run


@pytest.fixture
def config_file(tmp_path) -> Callable[..., Path]:
    """``config_file(overrides, name="best.yaml")``: a resolved config file in this test's folder."""
    return lambda overrides, name="best.yaml": resolved_config(tmp_path / name, overrides)


@pytest.fixture(scope="session")
def bittle_config_file(tmp_path_factory) -> Path:
    """The Bittle's default config as a resolved file (one per test session)."""
    return resolved_config(tmp_path_factory.mktemp("bittle") / "best.yaml", BITTLE)
