"""Shared fixtures. Before torch is imported: torch's CPU kernels pinned to AVX2 (ATen's
dispatch and oneDNN's ISA) on x86-64, the ISA whose kernels the Rust runtime computes operation
for operation (docs/results.md, "Bit for bit with torch"): on an AVX-512 CPU torch's default
kernels sum in 16 lanes, and its candidates differ from its own AVX2 ones (by up to 1.1e-4 after
DDIM-10 on the shipped PCDP model, measured on Zen 5). An explicit setting in the environment
wins."""

import os
import platform

if platform.machine() in ("x86_64", "AMD64"):
    os.environ.setdefault("ATEN_CPU_CAPABILITY", "avx2")
    os.environ.setdefault("ONEDNN_MAX_CPU_ISA", "AVX2")

import pytest  # noqa: E402
import torch  # noqa: E402

from pcdp.config import ModelConfig  # noqa: E402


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
