"""Standard environment APIs for the exploration task: PettingZoo (team) and Gymnasium (one agent).

Both run ``pcdp._core.Episode`` (the project's simulator; no second implementation) on a DARE-format
map file or a generated map.

- :class:`ExplorationParallelEnv`: a PettingZoo ``ParallelEnv`` with agents ``agent_0`` ...
  ``agent_{A-1}`` exploring one shared belief map.
- :class:`ExplorationEnv`: a Gymnasium ``Env`` for one agent, registered as
  ``pcdp/Exploration-v0`` (``gymnasium.make("pcdp/Exploration-v0")`` after ``import pcdp.env``).

**Observation** (per agent, a ``Dict`` space): the agent's previous and current graph frames
(``T_o = 2``; the first step repeats the current frame), padded to ``max_nodes`` nodes:

- ``features`` float32 ``[2, N, 5]``: per node ``dx``, ``dy`` (its offset from the agent's node,
  metres / 192), ``utility`` (frontier points visible from it / 39), ``guidepost`` (1 on the
  nodes of the shortest path to the nearest node with utility), ``occupancy`` (1 where another
  agent stands, -1 at the agent's own node); padding rows are 0;
- ``node_mask`` int8 ``[2, N]``: 1 for real nodes;
- ``neighbours`` int64 ``[2, N, 25]``: per node, the indices of its graph neighbours (itself
  included), ascending, padded with -1;
- ``current`` int64 ``[2]``: the agent's node index in each frame;
- ``action_mask`` int8 ``[25]``: 1 for the offsets that are edges of the agent's node (the
  stay offset 12 always).

**Action** (per agent): ``Discrete(25)``, the lattice offset ``k = (dj + 2) * 5 + (di + 2)``
(``di`` along x, ``dj`` along y, each -2..=2, 4 m per step; ``k = 12`` stays). A move that is not
an edge is repaired as DARE does (the neighbour whose direction matches best; see
``pcdp_sim::selection::first_move``); ``action_mask`` says which moves need no repair. With
``candidates=K`` an action is instead ``MultiDiscrete([25] * 8K)``: K trajectories of 8 offsets,
and the team's joint selection (``selector``, default ``branch_and_bound``: the paper's exhaustive
reranking, the same choice found faster; ``score``) picks one per agent and executes its first move.

**Reward** (per agent, every step): ``area_weight`` x the team's newly explored free area (m²,
shared: the belief is shared) minus ``travel_weight`` x the agent's own travel this step (m).
Defaults 0.01 per m² and 0.1 per m.

**Episode end**: ``terminated`` when no node the team can reach has utility (exploration done),
``truncated`` at the step limit (128 decisions on maps up to 100 m, 256 above, or
``max_steps``). ``info`` holds ``step`` and ``travel_m`` (metres per agent), and at the end
``metrics``: the paper's metrics (``d_max``, ``d_sum``, ``d_imbalance`` in metres,
``overlap_ratio``, ``success``, ... as ``pcdp._core.Episode.metrics``).

Example::

    >>> from pcdp.env import ExplorationParallelEnv
    >>> env = ExplorationParallelEnv(agents=2, size_m=60.0)
    >>> obs, infos = env.reset(seed=3)
    >>> sorted(obs["agent_0"])
    ['action_mask', 'current', 'features', 'neighbours', 'node_mask']
    >>> obs, rewards, terminated, truncated, infos = env.step({a: 12 for a in env.agents})
    >>> infos["agent_0"]["step"]
    1
"""

from __future__ import annotations

import math
import warnings
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from .constants import NUM_OFFSETS

#: Offsets (di, dj) of the 25 actions, in action order.
OFFSETS = np.array([(k % 5 - 2, k // 5 - 2) for k in range(NUM_OFFSETS)], dtype=np.int64)
#: Steps of one trajectory action (``T_p``).
TRAJECTORY_STEPS = 8


def _core():
    from . import _core

    return _core


class _Task:
    """The episode, its spaces and rewards, shared by both environment classes."""

    def __init__(
        self,
        agents: int = 4,
        map_file: str | None = None,
        size_m: float = 140.0,
        map_seed: int | None = None,
        max_nodes: int | None = None,
        max_steps: int | None = None,
        random_start: bool = False,
        area_weight: float = 0.01,
        travel_weight: float = 0.1,
        candidates: int | None = None,
        selector: str = "branch_and_bound",
        score: str = "paper",
    ) -> None:
        if agents < 1:
            raise ValueError(f"agents must be at least 1, got {agents}")
        if size_m <= 0 or not math.isfinite(size_m):
            raise ValueError(f"size_m must be a positive number of metres, got {size_m}")
        if candidates is not None and candidates < 1:
            raise ValueError(f"candidates must be at least 1, got {candidates}")
        self.agents = agents
        self.defaults = {"map_file": map_file, "size_m": size_m, "map_seed": map_seed}
        self.max_steps = max_steps
        self.random_start = random_start
        self.area_weight = area_weight
        self.travel_weight = travel_weight
        self.candidates = candidates
        self.selector = selector
        self.score = score
        if max_nodes is None:
            width, height = self._first_map_size()
            cells = _core().NODE_SPACING_CELLS
            max_nodes = math.ceil(width / cells) * math.ceil(height / cells)
        self.max_nodes = max_nodes
        self.episode = None
        n = max_nodes
        self.observation_space = spaces.Dict(
            {
                "features": spaces.Box(-np.inf, np.inf, (2, n, 5), np.float32),
                "node_mask": spaces.MultiBinary((2, n)),
                "neighbours": spaces.Box(-1, n - 1, (2, n, NUM_OFFSETS), np.int64),
                "current": spaces.Box(0, n - 1, (2,), np.int64),
                "action_mask": spaces.MultiBinary(NUM_OFFSETS),
            }
        )
        if candidates is None:
            self.action_space = spaces.Discrete(NUM_OFFSETS)
        else:
            self.action_space = spaces.MultiDiscrete([NUM_OFFSETS] * (TRAJECTORY_STEPS * candidates))

    def _first_map_size(self) -> tuple[int, int]:
        core = _core()
        if self.defaults["map_file"] is not None:
            m = core.Map.load(self.defaults["map_file"])
        else:
            m = core.Map.generate(self.defaults["size_m"], 0)
        return m.width, m.height

    def reset(self, seed: int | None, options: dict[str, Any] | None) -> tuple[list[dict], dict]:
        """A new episode (map, start) from the seed and options; the agents' observations and info."""
        core = _core()
        unknown = sorted(set(options or {}) - set(self.defaults))
        if unknown:  # ignored, as environment APIs do, but said
            warnings.warn(
                f"ignoring unknown reset options {unknown}; known: {sorted(self.defaults)}", stacklevel=3
            )
        opts = {**self.defaults, **{k: v for k, v in (options or {}).items() if k in self.defaults}}
        episode_seed = 0 if seed is None else int(seed)
        if opts["map_file"] is not None:
            m = core.Map.load(opts["map_file"])
        else:
            map_seed = episode_seed if opts["map_seed"] is None else int(opts["map_seed"])
            m = core.Map.generate(float(opts["size_m"]), map_seed)
        self.episode = core.Episode(
            m,
            agents=self.agents,
            seed=episode_seed,
            max_steps=self.max_steps,
            random_start=self.random_start,
        )
        self.cell_area = core.CELL_SIZE_M**2
        self.before = self.episode.agent_cells
        self.recorder = None
        self.known = self.episode.known_free_cells
        self.travel = np.asarray(self.episode.travel_m)
        obs = self.observe()
        return obs, self.info(final=False)

    def observe(self) -> list[dict[str, np.ndarray]]:
        ep = self.episode
        raw = ep.observe(pad_to=self.max_nodes)
        n = raw["features"].shape[2]
        if n > self.max_nodes:
            raise ValueError(
                f"the graph has {n} nodes but the observation space holds max_nodes={self.max_nodes}; "
                "build the environment with a larger max_nodes (or the largest map as map_file)"
            )
        mask = raw["node_mask"].view(np.int8)
        action_mask = ep.action_masks().view(np.int8)
        return [
            {
                "features": raw["features"][i],
                "node_mask": mask[i],
                "neighbours": raw["neighbours"][i],
                "current": raw["current"][i],
                "action_mask": action_mask[i],
            }
            for i in range(self.agents)
        ]

    def step(self, actions: list[Any]) -> tuple[list[dict], np.ndarray, bool, bool, dict]:
        """Executes one action per agent; observations, rewards [A], terminated, truncated, info."""
        ep = self.episode
        if ep is None:
            raise RuntimeError("call reset() before step()")
        if ep.finished:
            raise RuntimeError("the episode has ended; call reset()")
        self.before = ep.agent_cells
        if self.candidates is None:
            moves = np.empty((self.agents, 2), np.int64)
            for i, k in enumerate(actions):
                k = int(k)
                if not 0 <= k < NUM_OFFSETS:
                    raise ValueError(f"agent {i}: action {k} is outside 0..{NUM_OFFSETS - 1}")
                moves[i] = OFFSETS[k]
            ep.step_actions(moves)
        else:
            traj = np.asarray(actions, dtype=np.int64).reshape(self.agents, self.candidates, TRAJECTORY_STEPS)
            if traj.min() < 0 or traj.max() >= NUM_OFFSETS:
                raise ValueError(f"trajectory actions must lie in 0..{NUM_OFFSETS - 1}")
            ep.step_candidates(OFFSETS[traj], selector=self.selector, score=self.score)
        known = ep.known_free_cells
        travel = np.asarray(ep.travel_m)
        area = (known - self.known) * self.cell_area
        rewards = self.area_weight * area - self.travel_weight * (travel - self.travel)
        self.known, self.travel = known, travel
        terminated = ep.exploration_done
        truncated = not terminated and ep.steps >= ep.max_steps
        return self.observe(), rewards, terminated, truncated, self.info(final=terminated or truncated)

    def planner_actions(self, name: str) -> list[int]:
        """Every agent's action under the classical planner ``name`` (its next hop as a
        ``Discrete(25)`` action; the planner keeps its state across calls)."""
        if self.episode is None:
            raise RuntimeError("call reset() before planner_actions()")
        moves = self.episode.planner_moves(name)
        return [int((dj + 2) * 5 + (di + 2)) for di, dj in moves]

    def info(self, final: bool) -> dict[str, Any]:
        ep = self.episode
        info: dict[str, Any] = {"step": ep.steps, "travel_m": list(ep.travel_m)}
        if final:
            info["metrics"] = ep.metrics()
        return info

    def render(self) -> np.ndarray:
        """The belief, frontiers, agents and trails as RGB uint8 [H, W, 3] (:mod:`pcdp.gif`'s
        picture, one pixel per cell)."""
        from .gif import GifRecorder

        if self.episode is None:
            raise RuntimeError("call reset() before render()")
        if self.recorder is None:
            self.recorder = GifRecorder(scale=1)
        self.recorder.add(self.episode, self.before)
        return np.asarray(self.recorder.frames.pop())


class ExplorationParallelEnv(ParallelEnv):
    """PettingZoo ``ParallelEnv``: ``agents`` robots explore one map with a shared belief.

    Options (keywords; an unknown one is a TypeError): ``agents`` (team size), ``map_file`` (a DARE-
    format PNG) or a generated map of ``size_m`` metres (seed ``map_seed``, else the ``reset`` seed),
    ``max_nodes`` (observation padding; default: every lattice point of the first map), ``max_steps``,
    ``random_start`` (one agent at a random node instead of DARE's start), ``area_weight`` (reward per
    m² newly explored), ``travel_weight`` (cost per m travelled), ``candidates`` (None:
    ``Discrete(25)`` moves; K: K 8-step trajectories per agent resolved by the joint selection
    ``selector`` with ``score``), ``render_mode`` (None or ``"rgb_array"``). ``reset(options=...)``
    may override ``map_file``, ``size_m`` and ``map_seed``. See the module documentation for the
    spaces.
    """

    metadata = {"name": "pcdp_exploration_v0", "render_modes": ["rgb_array"], "is_parallelizable": True}

    def __init__(self, agents: int = 4, render_mode: str | None = None, **options: Any) -> None:
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.render_mode = render_mode
        self._task = _Task(agents, **options)
        self.possible_agents = [f"agent_{i}" for i in range(agents)]
        self.agents: list[str] = []

    def observation_space(self, agent: str) -> spaces.Dict:
        """The (shared, always the same) observation space of every agent."""
        return self._task.observation_space

    def action_space(self, agent: str) -> spaces.Space:
        """The (shared, always the same) action space of every agent."""
        return self._task.action_space

    def reset(self, seed: int | None = None, options: dict[str, Any] | None = None):
        """Starts a new episode: ``seed`` seeds the start (and the generated map unless ``map_seed``),
        ``options`` may set ``map_file``, ``size_m``, ``map_seed``; returns observations and infos per
        agent."""
        obs, info = self._task.reset(seed, options)
        self.agents = list(self.possible_agents)
        return dict(zip(self.agents, obs, strict=True)), {a: dict(info) for a in self.agents}

    def step(self, actions: dict[str, Any]):
        """One decision for every live agent (``actions``: agent -> action); returns observations,
        rewards, terminations, truncations and infos per agent. At the end ``agents`` becomes empty."""
        if not self.agents:
            raise RuntimeError("the episode has ended; call reset()")
        missing = [a for a in self.agents if a not in actions]
        if missing:
            raise ValueError(f"no action for {missing}")
        obs, rewards, terminated, truncated, info = self._task.step([actions[a] for a in self.agents])
        agents = self.agents
        if terminated or truncated:
            self.agents = []
        return (
            dict(zip(agents, obs, strict=True)),
            {a: float(r) for a, r in zip(agents, rewards, strict=True)},
            {a: terminated for a in agents},
            {a: truncated for a in agents},
            {a: dict(info) for a in agents},
        )

    def planner_actions(self, name: str) -> dict[str, int]:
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

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Starts a new episode (see :meth:`ExplorationParallelEnv.reset`); returns the observation and
        info."""
        super().reset(seed=seed)
        obs, info = self._task.reset(seed, options)
        return obs[0], info

    def step(self, action):
        """One move (or trajectories with ``candidates``); returns observation, reward, terminated,
        truncated, info."""
        actions = [action] if self._task.candidates is None else [np.asarray(action)]
        obs, rewards, terminated, truncated, info = self._task.step(actions)
        return obs[0], float(rewards[0]), terminated, truncated, info

    def planner_actions(self, name: str) -> int:
        """The action the classical planner ``name`` would take now."""
        return self._task.planner_actions(name)[0]

    def render(self) -> np.ndarray | None:
        """The belief, frontiers and the agent's trail as RGB uint8 [H, W, 3] with
        ``render_mode="rgb_array"``, else None."""
        return self._task.render() if self.render_mode == "rgb_array" else None


gymnasium.register(id="pcdp/Exploration-v0", entry_point="pcdp.env:ExplorationEnv")
