"""pcdp: planner-conditioned diffusion policy for coordinated multi-agent exploration.

The diffusion model, training and sampling are pure PyTorch and import without the native
extension; ``pcdp._core`` (simulator, demonstrations, reranking) is imported only where real data
is needed.
"""

from .config import PLANNERS, ConfigError, ModelConfig, TrainConfig

__all__ = ["PLANNERS", "ConfigError", "ModelConfig", "TrainConfig"]
