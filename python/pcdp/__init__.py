"""pcdp: planner-conditioned diffusion policy for coordinated multi-agent exploration.

The public names: the simulator's :class:`Map`, :class:`Episode` and the demonstration
:class:`Dataset` (from the native extension ``pcdp._core``), their error classes, and the model
and training configs, and :class:`Policy`: a shipped model sampled by the Rust runtime, no torch
(``TorchPolicy`` is training's torch sampler). The diffusion model and its training are pure
PyTorch and import without the extension; the native names load on first use, so ``import pcdp``
works without it (and without torch). ``import pcdp`` registers the Gymnasium environment
``pcdp/Exploration-v0`` (:mod:`pcdp.env`).

    >>> import pcdp
    >>> pcdp.ModelConfig.preset("cpu").condition_on_planner
    True
"""

from importlib import import_module
from importlib.metadata import PackageNotFoundError, version
from typing import Any

from .config import PLANNERS, ConfigError, ModelConfig, TrainConfig

try:
    #: The package version: the Rust workspace's (maturin takes it from Cargo.toml).
    __version__ = version("pcdp")
except PackageNotFoundError:  # a source tree on sys.path without an install
    __version__ = "0+unknown"

#: Names served by the native extension (loaded on first access).
_NATIVE = (
    *("Map", "Episode", "Dataset", "TeamView"),
    *("MapError", "EpisodeError", "RerankError", "DatasetError", "EvalError", "ModelError"),
)
#: Names served by pure-Python modules that import torch (loaded on first access).
_LAZY = {"CheckpointError": "checkpoint", "Policy": "runtime", "TorchPolicy": "policy"}


def _register_environments() -> None:
    """Registers :class:`pcdp.env.ExplorationEnv` with Gymnasium (by name: nothing of it loads
    until ``gymnasium.make``)."""
    try:
        import gymnasium
    except ImportError:  # an install without the environment dependencies
        return
    if "pcdp/Exploration-v0" not in gymnasium.registry:
        gymnasium.register(id="pcdp/Exploration-v0", entry_point="pcdp.env:ExplorationEnv")


_register_environments()


def __getattr__(name: str) -> Any:
    if name in _NATIVE:
        return getattr(import_module("._core", __name__), name)
    if name == "TorchPolicy":  # the torch sampler of training (pcdp.policy.Policy)
        return import_module(".policy", __name__).Policy
    if name in _LAZY:
        return getattr(import_module("." + _LAZY[name], __name__), name)
    raise AttributeError(f"module 'pcdp' has no attribute {name!r}")


__all__ = [
    "PLANNERS",
    "CheckpointError",
    "ConfigError",
    "ModelConfig",
    "Policy",
    "TorchPolicy",
    "TrainConfig",
    "__version__",
    *_NATIVE,
]
