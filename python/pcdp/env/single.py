"""Gymnasium's interface to the task (see :mod:`pcdp.env`): :class:`ExplorationEnv`, one agent,
registered as ``pcdp/Exploration-v0``."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import gymnasium
import numpy as np

from .task import Observation, _seed, _Task

if TYPE_CHECKING:
    from .._core import PlannerName


class ExplorationEnv(gymnasium.Env):
    """Gymnasium ``Env``: one agent explores a map (:class:`ExplorationParallelEnv` with one
    agent; the same options but ``agents``, selector ``independent``). Registered as
    ``pcdp/Exploration-v0``."""

    metadata = {"render_modes": ["rgb_array"]}

    def __init__(self, render_mode: str | None = None, **options: Any) -> None:
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.render_mode = render_mode
        self._task = _Task(1, **{"selector": "independent", **options})
        self.observation_space = self._task.observation_space
        self.action_space = self._task.action_space

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Observation, dict[str, Any]]:
        """Starts a new episode (see :meth:`ExplorationParallelEnv.reset`); returns the observation and
        info."""
        self._task.episode = None
        seed = _seed(seed)
        super().reset(seed=seed)
        obs, info = self._task.reset(seed, options, self.np_random)
        return obs[0], info

    def step(self, action: Any) -> tuple[Observation, float, bool, bool, dict[str, Any]]:
        """One move (or trajectories with ``candidates``); returns observation, reward, terminated,
        truncated, info."""
        obs, rewards, terminated, truncated, info = self._task.step([action], ["agent_0"])
        return obs[0], float(rewards[0]), terminated, truncated, info

    def action_masks(self) -> np.ndarray:
        """The actions that need no repair, bool ``[25]`` (``[8K * 25]`` with ``candidates``)."""
        return self._task.action_masks()[0]

    def planner_actions(self, name: PlannerName) -> int:
        """The action the classical planner ``name`` would take now."""
        return self._task.planner_actions(name)[0]

    def render(self) -> np.ndarray | None:
        """The belief, frontiers and the agent's trail as RGB uint8 [H, W, 3] with
        ``render_mode="rgb_array"``, else None."""
        return self._task.render() if self.render_mode == "rgb_array" else None
