import pytest

from pcdp.config import PLANNERS, ConfigError, ModelConfig, TrainConfig
from pcdp.model import PolicyNetwork, count_parameters


def test_presets_and_round_trip():
    for name in ("paper", "cpu", "wide", "wide-encoder"):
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


def test_wide_preset_is_cpu_with_a_larger_denoiser():
    cpu, wide = ModelConfig.preset("cpu"), ModelConfig.preset("wide")
    assert set(cpu.differences(wide)) == {"model_dim", "denoiser_layers", "denoiser_ff"}
    n_cpu, n_wide = (count_parameters(PolicyNetwork(c)) for c in (cpu, wide))
    assert 4 * n_cpu < n_wide < 5 * n_cpu
    assert TrainConfig.preset("wide", steps=4000) == TrainConfig.preset("cpu", steps=4000)


def test_wide_encoder_preset_is_cpu_with_a_larger_encoder():
    cpu, wide = ModelConfig.preset("cpu"), ModelConfig.preset("wide-encoder")
    assert set(cpu.differences(wide)) == {"encoder_dim", "encoder_layers", "encoder_ff"}
    assert wide.encoder_layers == cpu.encoder_layers + 1 and wide.encoder_dim == 2 * cpu.encoder_dim
    assert TrainConfig.preset("wide-encoder", steps=4000) == TrainConfig.preset("cpu", steps=4000)
    dare = ModelConfig.preset("wide-encoder", condition_on_planner=False)
    assert not dare.planner_pooling and dare.encoder_dim == wide.encoder_dim


def test_cpu_training_preset_scales_warmup():
    cfg = TrainConfig.preset("cpu", steps=4000)
    assert cfg.warmup_steps == 200 and cfg.steps == 4000
    assert TrainConfig.preset("paper").warmup_steps == 2000


def test_sizes_are_bounded_so_a_config_cannot_ask_for_unbounded_memory():
    from pcdp.config import MAX_PLANNERS, SIZE_LIMITS

    for name, maximum in SIZE_LIMITS.items():
        with pytest.raises(ConfigError, match=f"{name} must be at most {maximum}, got {maximum + 1}"):
            ModelConfig.preset("cpu", **{name: maximum + 1})
    ModelConfig.preset("cpu", encoder_layers=SIZE_LIMITS["encoder_layers"])  # the bound itself is fine
    with pytest.raises(ConfigError, match="planners must be a list of 1 to"):
        ModelConfig(planners=tuple(f"p{i}" for i in range(MAX_PLANNERS + 1)))
    with pytest.raises(ConfigError, match="must be a JSON object"):
        ModelConfig.from_dict([1, 2])
