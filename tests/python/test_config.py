import pytest

from pcdp.config import PLANNERS, ConfigError, ModelConfig, TrainConfig
from pcdp.model import PolicyNetwork, count_parameters


def test_presets_and_round_trip():
    for name in ("paper", "cpu"):
        cfg = ModelConfig.preset(name)
        assert ModelConfig.from_dict(cfg.to_dict()) == cfg
    assert ModelConfig.preset("paper").planners == PLANNERS
    assert ModelConfig.preset("cpu").null_planner_id == 8


def test_paper_preset_has_dares_size():
    n = count_parameters(PolicyNetwork(ModelConfig.preset("paper")))
    assert 11.5e6 < n < 13.5e6


def test_errors_quote_the_bad_value():
    with pytest.raises(ConfigError, match="1.5"):
        ModelConfig(dropout=1.5)
    with pytest.raises(ConfigError, match="-3"):
        ModelConfig(encoder_layers=-3)
    with pytest.raises(ConfigError, match="not divisible"):
        ModelConfig(model_dim=30, denoiser_heads=4)
    with pytest.raises(ConfigError, match="'huge'"):
        ModelConfig.preset("huge")
    with pytest.raises(ConfigError, match="1.5"):
        TrainConfig(planner_dropout=1.5)
    with pytest.raises(ConfigError, match="bogus"):
        ModelConfig.from_dict({"bogus": 1})


def test_cpu_training_preset_scales_warmup():
    cfg = TrainConfig.preset("cpu", steps=4000)
    assert cfg.warmup_steps == 200 and cfg.steps == 4000
    assert TrainConfig.preset("paper").warmup_steps == 2000
