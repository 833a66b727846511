"""pcdp: planner-conditioned diffusion policy for coordinated multi-agent exploration.

The diffusion model, training and sampling are pure PyTorch and import without the native
extension; ``pcdp._core`` (simulator, demonstrations, reranking) is imported only where real data
is needed.
"""

from importlib.metadata import PackageNotFoundError, version

from .config import PLANNERS, ConfigError, ModelConfig, TrainConfig

try:
    #: The package version: the Rust workspace's (maturin takes it from Cargo.toml).
    __version__ = version("pcdp")
except PackageNotFoundError:  # a source tree on sys.path without an install
    __version__ = "0+unknown"

__all__ = ["PLANNERS", "ConfigError", "ModelConfig", "TrainConfig", "__version__"]
