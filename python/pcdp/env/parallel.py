"""PettingZoo's interface to the task (see :mod:`pcdp.env`): :class:`ExplorationParallelEnv`, a
``ParallelEnv`` of a team, and its factories :func:`parallel_env` and :func:`env` (the AEC form)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from pettingzoo import ParallelEnv

from .task import Observation, _seed, _Task

if TYPE_CHECKING:
    from pettingzoo import AECEnv

    from .._core import PlannerName


class ExplorationParallelEnv(ParallelEnv):
    """PettingZoo ``ParallelEnv``: ``agents`` robots explore one map with a shared belief.

    Options (keywords; an unknown one is a TypeError): ``agents`` (team size), ``map_file`` (a DARE-
    format PNG) or a generated map of ``size_m`` metres (seed ``map_seed``, else the episode's seed),
    ``max_nodes`` (observation padding; default: every lattice point of the first map), ``max_steps``,
    ``random_start`` (one agent at a random node instead of DARE's start), ``area_weight`` (reward per
    m² newly explored), ``travel_weight`` (cost per m travelled), ``candidates`` (None:
    ``Discrete(25)`` moves; K: K 8-step trajectories per agent resolved by the joint selection
    ``selector`` with ``score``), ``render_mode`` (None or ``"rgb_array"``). ``reset(options=...)``
    may override ``map_file``, ``size_m`` and ``map_seed``. See the module documentation for the
    spaces and seeding.
    """

    metadata = {"name": "pcdp_exploration_v0", "render_modes": ["rgb_array"], "is_parallelizable": True}

    def __init__(self, agents: int = 4, render_mode: str | None = None, **options: Any) -> None:
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.render_mode = render_mode
        self._task = _Task(agents, **options)
        self.possible_agents = [f"agent_{i}" for i in range(self._task.agents)]
        self.agents: list[str] = []
        self.state_space = self._task.state_space
        self._np_random: np.random.Generator | None = None
        self.np_random_seed: int | None = None

    @property
    def np_random(self) -> np.random.Generator:
        """The generator of the seeds of seedless resets (seeded by ``reset(seed=...)``, else from
        the operating system's entropy on first use)."""
        if self._np_random is None:
            self._np_random, self.np_random_seed = seeding.np_random()
        return self._np_random

    def observation_space(self, agent: str) -> spaces.Dict:
        """The (shared, always the same) observation space of every agent."""
        return self._task.observation_space

    def action_space(self, agent: str) -> spaces.Space:
        """The (shared, always the same) action space of every agent."""
        return self._task.action_space

    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, Observation], dict[str, dict[str, Any]]]:
        """Starts a new episode: ``seed`` (an integer in 0..=2^64-1) seeds ``np_random`` and the
        episode; without it the episode's seed is drawn from ``np_random``. ``options`` may set
        ``map_file``, ``size_m``, ``map_seed``. Returns observations and infos per agent."""
        self.agents = []
        self._task.episode = None
        seed = _seed(seed)
        if seed is not None:
            self._np_random, self.np_random_seed = seeding.np_random(seed)
        obs, info = self._task.reset(seed, options, self.np_random)
        self.agents = list(self.possible_agents)
        return dict(zip(self.agents, obs, strict=True)), {a: dict(info) for a in self.agents}

    def step(
        self, actions: dict[str, Any]
    ) -> tuple[
        dict[str, Observation],
        dict[str, float],
        dict[str, bool],
        dict[str, bool],
        dict[str, dict[str, Any]],
    ]:
        """One decision for every live agent (``actions``: agent -> action); returns observations,
        rewards, terminations, truncations and infos per agent. At the end ``agents`` becomes empty."""
        if not self.agents:
            self._task.live("step()")
            raise RuntimeError("the episode has ended; call reset()")
        if not isinstance(actions, Mapping):
            raise TypeError(f"actions must be a dict of agent -> action, got {type(actions).__name__}")
        unknown = sorted(map(str, set(actions) - set(self.agents)))
        if unknown:
            raise ValueError(f"actions for unknown agents {unknown}; the agents are {self.agents}")
        missing = [a for a in self.agents if a not in actions]
        if missing:
            raise ValueError(f"no action for {missing}")
        agents = self.agents
        obs, rewards, terminated, truncated, info = self._task.step([actions[a] for a in agents], agents)
        if terminated or truncated:
            self.agents = []
        return (
            dict(zip(agents, obs, strict=True)),
            {a: float(r) for a, r in zip(agents, rewards, strict=True)},
            {a: terminated for a in agents},
            {a: truncated for a in agents},
            {a: dict(info) for a in agents},
        )

    def state(self) -> np.ndarray:
        """The global state: the team's shared belief, uint8 ``[H, W]`` (0 unknown, 1 free, 2
        occupied) in ``state_space``."""
        return self._task.state()

    def action_masks(self) -> dict[str, np.ndarray]:
        """Per live agent, the actions that need no repair (bool; see :meth:`_Task.action_masks`)."""
        if not self.agents:
            return {}
        return dict(zip(self.agents, self._task.action_masks(), strict=True))

    def planner_actions(self, name: PlannerName) -> dict[str, int]:
        """The actions the classical planner ``name`` (``nearest``, ``tare``, ...; see
        ``pcdp._core.PLANNER_NAMES``) would take now, per agent: a baseline or a teacher."""
        return dict(zip(self.agents, self._task.planner_actions(name), strict=True))

    def render(self) -> np.ndarray | None:
        """The belief, frontiers, agents and trails as RGB uint8 [H, W, 3] with
        ``render_mode="rgb_array"``, else None."""
        return self._task.render() if self.render_mode == "rgb_array" else None

    def close(self) -> None:
        """Drops the episode."""
        self._task.episode = None
        self.agents = []


def parallel_env(**options: Any) -> ExplorationParallelEnv:
    """PettingZoo's parallel factory: an :class:`ExplorationParallelEnv` with ``options``."""
    return ExplorationParallelEnv(**options)


def env(**options: Any) -> AECEnv:
    """PettingZoo's AEC factory: :func:`parallel_env` with ``options`` as an AEC environment
    (``pettingzoo.utils.parallel_to_aec``; agents act in turn, the team moves once all have)."""
    from pettingzoo.utils import parallel_to_aec

    return parallel_to_aec(parallel_env(**options))
