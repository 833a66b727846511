import pytest
import torch

from pcdp.config import ModelConfig


@pytest.fixture(autouse=True)
def _one_thread():
    torch.set_num_threads(1)
    torch.manual_seed(0)


@pytest.fixture
def tiny_config() -> ModelConfig:
    """A very small model: fast on one core, same structure as the presets."""
    return ModelConfig.preset("tiny")


@pytest.fixture
def tiny_models(tiny_config, tmp_path):
    """Untrained tiny checkpoints of every evaluation model (the pcdp ones conditioned, dare not)."""
    from dataclasses import replace

    from pcdp.checkpoint import save_checkpoint
    from pcdp.methods import MODELS
    from pcdp.model import PolicyNetwork

    paths = {}
    for name in MODELS:
        conditioned = name.startswith("pcdp")
        path = tmp_path / f"{name}.safetensors"
        config = replace(tiny_config, condition_on_planner=conditioned, planner_pooling=conditioned)
        save_checkpoint(path, PolicyNetwork(config))
        paths[name] = path
    return paths


@pytest.fixture
def tiny_models_dir(tiny_models):
    """The folder of :func:`tiny_models` with its models index (``index.json``), as
    ``--models DIR`` takes it."""
    import json

    folder = next(iter(tiny_models.values())).parent
    index = [{"name": name, "file": path.name} for name, path in tiny_models.items()]
    (folder / "index.json").write_text(json.dumps(index))
    return folder


@pytest.fixture
def no_torch_env(tmp_path):
    """The environment of a subprocess in which ``import torch`` fails (a module that raises
    shadows the installed torch): what a venv with only the wheel sees."""
    import os

    shadow = tmp_path / "no-torch" / "torch"
    shadow.mkdir(parents=True)
    (shadow / "__init__.py").write_text("raise ImportError('no torch here')")
    return {**os.environ, "PYTHONPATH": str(shadow.parent)}
