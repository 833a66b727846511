"""The policy network and its parts (one file per part)."""

from .conditioning import PlannerEmbedding, planner_dropout
from .denoiser import Denoiser
from .encoder import GraphEncoder
from .network import PolicyNetwork, count_parameters

__all__ = [
    "Denoiser",
    "GraphEncoder",
    "PlannerEmbedding",
    "PolicyNetwork",
    "count_parameters",
    "planner_dropout",
]
