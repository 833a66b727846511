"""The shipped models without torch: :class:`Policy` samples candidates through the Rust runtime
(``pcdp._core.Policy``, crates/pcdp-policy), which reads a ``pcdp-train`` checkpoint directly.

Example::

    >>> from pcdp import Episode, Map, Policy
    >>> policy = Policy.load("pcdp")
    >>> ep = Episode(Map.generate(60.0, 1), agents=2, seed=0)
    >>> policy.planner_candidates(ep.observe(), seed=0).shape
    (2, 8, 7, 2)
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from .constants import CURRENT_STEP, MAX_OFFSET, NUM_BINS

#: The models index of a models folder.
MODELS_INDEX = "index.json"


def model_dirs() -> list[Path]:
    """Where models are looked for, in order: ``$PCDP_MODELS`` if set, the package's own
    (the wheel carries the shipped models), the repository's ``models/`` (an editable install),
    ``./models``."""
    here = Path(__file__).resolve().parent
    places = [here / "models", here.parents[1] / "models", Path.cwd() / "models"]
    if folder := os.environ.get("PCDP_MODELS"):
        places.insert(0, Path(folder))
    return places


def models_dir() -> Path:
    """``$PCDP_MODELS`` if set (with an index or not: a setting is never passed over), else the
    first folder of :func:`model_dirs` with a models index (else ``./models``)."""
    if folder := os.environ.get("PCDP_MODELS"):
        return Path(folder)
    for place in model_dirs():
        if (place / MODELS_INDEX).is_file():
            return place
    return Path.cwd() / "models"


def model_file(model: str | os.PathLike) -> Path:
    """The checkpoint of ``model``: a ``.safetensors`` path, or a name of the models index
    (``pcdp``, ``dare``, ...)."""
    if str(model).endswith(".safetensors"):
        return Path(model)
    index = models_dir() / MODELS_INDEX
    if not index.is_file():
        if os.environ.get("PCDP_MODELS"):
            raise FileNotFoundError(f"$PCDP_MODELS={os.environ['PCDP_MODELS']}: no models index {index}")
        looked = ", ".join(str(p) for p in model_dirs())
        raise FileNotFoundError(f"no models index ({MODELS_INDEX}) in any of: {looked}")
    entries = json.loads(index.read_text())
    for entry in entries:
        if entry["name"] == model:
            return index.parent / entry["file"]
    names = ", ".join(e["name"] for e in entries)
    raise ValueError(f"unknown model {model!r}; {index} names {names}")


class Policy:
    """A shipped model sampled in Rust: candidate lattice offsets for every agent of an
    observation (``Episode.observe()``)."""

    def __init__(self, core: Any) -> None:
        self._core = core

    @classmethod
    def load(cls, model: str | os.PathLike = "pcdp", sampler: str = "ddim:10") -> Policy:
        """The model ``model`` (a models-index name or a checkpoint path) with ``sampler``."""
        from . import _core

        return cls(_core.Policy(str(model_file(model)), sampler))

    @property
    def config(self) -> dict[str, Any]:
        """The model's config, as its checkpoint states it."""
        return self._core.config

    def reset(self) -> None:
        """Forgets the cached frames (between episodes)."""
        self._core.reset()

    def sample_actions(self, obs: dict, planner: np.ndarray, seed: int = 0, **kw: Any) -> np.ndarray:
        """Continuous samples ``[A, K, T_p, 10]`` for planner ids ``[A, K]`` (see
        ``pcdp._core.Policy.sample_actions``)."""
        return self._core.sample_actions(obs, np.asarray(planner, dtype=np.int64), seed=seed, **kw)

    def sample(self, obs: dict, planner: np.ndarray, seed: int = 0, **kw: Any) -> np.ndarray:
        """Candidate offsets ``[A, K, T_p - 1, 2]`` from the current action on."""
        actions = self.sample_actions(obs, planner, seed=seed, **kw)
        offsets = actions.reshape(*actions.shape[:3], 2, NUM_BINS).argmax(-1) - MAX_OFFSET
        return offsets[:, :, CURRENT_STEP:].astype(np.int64)

    def planner_candidates(
        self, obs: dict, seed: int = 0, per_planner: int = 1, guidance: float | None = None
    ) -> np.ndarray:
        """PCDP: ``per_planner`` candidates per planner id, ``[A, per_planner * P, T_p - 1, 2]``."""
        agents = len(obs["current"])
        ids = np.tile(np.arange(len(self.config["planners"])), (agents, per_planner))
        return self.sample(obs, ids, seed=seed, guidance=guidance)

    def unconditioned_candidates(self, obs: dict, k: int = 8, seed: int = 0) -> np.ndarray:
        """DARE: ``k`` samples under the null id, ``[A, k, T_p - 1, 2]``."""
        ids = np.full((len(obs["current"]), k), len(self.config["planners"]), dtype=np.int64)
        return self.sample(obs, ids, seed=seed)
