"""A planner list given as a string (``"nearest"``: seven one-letter planners) is refused
wherever the Python API takes a planner list."""

import pytest

from pcdp.checkpoint import load_checkpoint, save_checkpoint
from pcdp.config import ConfigError, ModelConfig
from pcdp.dagger import TakeOvers
from pcdp.model import PolicyNetwork
from pcdp.training.sources import load_demonstrations


def test_a_string_is_not_a_planner_list(tiny_config, tmp_path):
    path = tmp_path / "m.safetensors"
    save_checkpoint(path, PolicyNetwork(tiny_config))
    with pytest.raises(
        ConfigError, match=r"planners must be a list of planner names, got 'nearest' \(a string"
    ):
        load_checkpoint(path, planners="nearest")
    with pytest.raises(ConfigError, match="planners must be a list"):
        load_demonstrations(tmp_path, planners="nearest")
    with pytest.raises(ConfigError, match="experts must be a list"):
        TakeOvers(experts="ground_truth")
    with pytest.raises(ConfigError, match="planners must be a list"):
        ModelConfig.preset("tiny", planners="nearest")
    assert TakeOvers(experts=["nearest", "tare"]).experts == ("nearest", "tare")
    load_checkpoint(path, planners=list(tiny_config.planners))
