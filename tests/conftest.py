"""Fixtures every test folder shares."""

from __future__ import annotations

import copy
from collections.abc import Callable

import pytest
import yaml

from rig.config import DEFAULT_CONFIG, ConfigError
from rig.loading import config_from_dict


@pytest.fixture
def raw() -> dict:
    """The default config as the plain mapping the YAML file holds."""
    return yaml.safe_load(DEFAULT_CONFIG.read_text())


@pytest.fixture
def config_error(raw: dict) -> Callable[[Callable[[dict], object]], str]:
    """The ConfigError message for the default config changed by `mutate` (which must make it invalid)."""

    def error(mutate: Callable[[dict], object]) -> str:
        data = copy.deepcopy(raw)
        mutate(data)
        with pytest.raises(ConfigError) as info:
            config_from_dict(data, "test.yaml")
        return str(info.value)

    return error
