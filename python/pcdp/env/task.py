"""Standard environment APIs for the exploration task: PettingZoo (team) and Gymnasium (one agent).

Both run ``pcdp._core.Episode`` (the project's simulator; no second implementation) on a DARE-format
map file or a generated map.

- :class:`ExplorationParallelEnv`: a PettingZoo ``ParallelEnv`` with agents ``agent_0`` ...
  ``agent_{A-1}`` exploring one shared belief map; :func:`parallel_env` and :func:`env` (its AEC
  form) are the PettingZoo factories.
- :class:`ExplorationEnv`: a Gymnasium ``Env`` for one agent, registered as
  ``pcdp/Exploration-v0`` by ``import pcdp`` (``gymnasium.make("pcdp/Exploration-v0")``).

**Spaces** are fixed by the first map (``map_file``, or a generated map of ``size_m``): a reset to
a map wider or taller than it, or whose graph can hold more than ``max_nodes`` nodes (its free
lattice points), fails at ``reset()``. Build the environment with the largest map you reset to.

**Observation** (per agent, a ``Dict`` space): the agent's previous and current graph frames
(``T_o = 2``; the first step repeats the current frame), padded to ``max_nodes`` nodes:

- ``features`` float32 ``[2, N, 5]``: per node ``dx``, ``dy`` (its offset from the agent's node,
  metres / 192, within the first map's extent), ``utility`` (frontier points visible from it /
  39, at most 484 / 39), ``guidepost`` (1 on the nodes of the shortest path to the nearest node
  with utility), ``occupancy`` (1 where another agent stands, -1 at the agent's own node);
  padding rows are 0;
- ``node_mask`` int8 ``[2, N]``: 1 for real nodes;
- ``neighbours`` int64 ``[2, N, 25]``: per node, the indices of its graph neighbours (itself
  included), ascending, padded with -1;
- ``current`` int64 ``[2]``: the agent's node index in each frame;
- ``action_mask`` int8 ``[25]``: 1 for the offsets that are edges of the agent's node (the
  stay offset 12 always); ``action_masks()`` gives the same as booleans, for maskable trainers.

**State** (``state()``, ``state_space``): the team's shared belief, uint8 ``[H, W]`` of the first
map's size: 0 unknown, 1 free, 2 occupied (also outside a smaller map).

**Action** (per agent): ``Discrete(25)``, an integer (a float or bool is refused), the lattice
offset ``k = (dj + 2) * 5 + (di + 2)`` (``di`` along x, ``dj`` along y, each -2..=2, 4 m per
step; ``k = 12`` stays). A move that is not an edge is repaired as DARE does (the neighbour whose
direction matches best; see ``pcdp_sim::moves::first_move``); ``action_mask`` says which
moves need no repair. With ``candidates=K`` an action is instead ``MultiDiscrete([25] * 8K)``: K
trajectories of 8 offsets, and the team's joint selection (``selector``, default
``branch_and_bound``: the paper's exhaustive reranking, the same choice found faster; ``score``)
picks one per agent and executes its first move.

**Reward** (per agent, every step): ``area_weight`` x the team's newly explored free area (m²,
shared: the belief is shared) minus ``travel_weight`` x the agent's own travel this step (m).
Defaults 0.01 per m² and 0.1 per m.

**Seeding** (Gymnasium's convention): ``reset(seed=S)`` seeds the environment's ``np_random`` and
plays episode ``S`` (start, and the generated map unless ``map_seed``); a ``reset()`` without a
seed plays the episode of the next seed drawn from ``np_random``, so the episodes after one seeded
reset differ and repeat with the seed. ``info["seed"]`` at a reset is the episode's seed.

**Episode end**: ``terminated`` when no node the team can reach has utility (exploration done),
``truncated`` at the step limit (128 decisions on maps up to 100 m, 256 above, or
``max_steps``). ``info`` holds ``step`` and ``travel_m`` (metres per agent), and at the end
``metrics``: the paper's metrics (``d_max``, ``d_sum``, ``d_imbalance`` in metres,
``overlap_ratio``, ``success``, ... as ``pcdp._core.Episode.metrics``, less its wall-clock
timings, so that the info of a seed is reproducible).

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
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import gymnasium
import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from pettingzoo import ParallelEnv

from .constants import FEATURE_SCALE_M, NUM_OFFSETS, UTILITY_SCALE

if TYPE_CHECKING:
    from pettingzoo import AECEnv

    from ._core import Episode, Map, PlannerName, ScoreName, SelectorName
    from .gif import GifRecorder

#: Offsets (di, dj) of the 25 actions, in action order.
OFFSETS = np.array([(k % 5 - 2, k // 5 - 2) for k in range(NUM_OFFSETS)], dtype=np.int64)
#: Steps of one trajectory action (``T_p``).
TRAJECTORY_STEPS = 8
#: The Gymnasium id of :class:`ExplorationEnv` (registered by ``import pcdp``).
ENV_ID = "pcdp/Exploration-v0"
#: Seeds are unsigned 64-bit integers.
MAX_SEED = 2**64 - 1
#: The most agents of one episode (``pcdp_sim::bounds::MAX_AGENTS``).
MAX_AGENTS = 64
#: The most thinned frontier points a node sees: one per 1.6 m bin within 16 m, at most 22 bins
#: per axis.
MAX_VISIBLE_FRONTIERS = 22 * 22
#: Metrics of ``Episode.metrics`` that are wall-clock timings (left out of ``info``).
WALL_CLOCK_METRICS = ("wall_s", "plan_ms_per_step")
#: Belief codes of the state: unknown, free, occupied.
UNKNOWN, FREE, OCCUPIED = 0, 1, 2
#: One agent's observation: ``features``, ``node_mask``, ``neighbours``, ``current``, ``action_mask``.
Observation = dict[str, np.ndarray]


def _core() -> Any:
    """The native module, imported on first use."""
    from . import _core

    return _core


def _integer(value: Any, what: str, low: int, high: int) -> int:
    """``value`` as an int if it is an integer (a Python or NumPy integer, or a 0-d integer array)
    in ``low..=high``; a float, bool or other value is a TypeError, one out of range a ValueError."""
    ok = isinstance(value, int | np.integer) or (
        isinstance(value, np.ndarray) and value.shape == () and np.issubdtype(value.dtype, np.integer)
    )
    if not ok or isinstance(value, bool | np.bool_):
        raise TypeError(f"{what} must be an integer in {low}..={high}, got {value!r}")
    v = int(value)
    if not low <= v <= high:
        raise ValueError(f"{what} must be in {low}..={high}, got {v}")
    return v


def _seed(value: Any, what: str = "seed") -> int | None:
    return None if value is None else _integer(value, what, 0, MAX_SEED)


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
        selector: SelectorName = "branch_and_bound",
        score: ScoreName = "paper",
    ) -> None:
        agents = _integer(agents, "agents", 1, MAX_AGENTS)
        if size_m <= 0 or not math.isfinite(size_m):
            raise ValueError(f"size_m must be a positive number of metres, got {size_m}")
        if candidates is not None:
            candidates = _integer(candidates, "candidates", 1, 256)
        if max_steps is not None:
            max_steps = _integer(max_steps, "max_steps", 1, 1_000_000)
        self.agents = agents
        self.defaults = {"map_file": map_file, "size_m": size_m, "map_seed": _seed(map_seed, "map_seed")}
        self.max_steps = max_steps
        self.random_start = random_start
        self.area_weight = area_weight
        self.travel_weight = travel_weight
        self.candidates = candidates
        self.selector = selector
        self.score = score
        core = _core()
        first = core.Map.load(map_file) if map_file is not None else core.Map.generate(size_m, 0)
        self.height, self.width = first.height, first.width
        cells = core.NODE_SPACING_CELLS
        if max_nodes is None:  # every lattice point of the first map
            max_nodes = math.ceil(self.width / cells) * math.ceil(self.height / cells)
        self.max_nodes = n = _integer(max_nodes, "max_nodes", 1, 2**31 - 1)
        self.episode: Episode | None = None
        self.recorder: GifRecorder | None = None
        self.cell_area = core.CELL_SIZE_M**2
        # dx, dy within the first map's extent; utility at most MAX_VISIBLE_FRONTIERS / 39.
        dx = self.width * core.CELL_SIZE_M / FEATURE_SCALE_M
        dy = self.height * core.CELL_SIZE_M / FEATURE_SCALE_M
        low = np.broadcast_to(np.array([-dx, -dy, 0.0, 0.0, -1.0], np.float32), (2, n, 5))
        high = np.broadcast_to(
            np.array([dx, dy, MAX_VISIBLE_FRONTIERS / UTILITY_SCALE, 1.0, 1.0], np.float32), (2, n, 5)
        )
        self.observation_space = spaces.Dict(
            {
                "features": spaces.Box(low, high, (2, n, 5), np.float32),
                "node_mask": spaces.MultiBinary((2, n)),
                "neighbours": spaces.Box(-1, n - 1, (2, n, NUM_OFFSETS), np.int64),
                "current": spaces.Box(0, n - 1, (2,), np.int64),
                "action_mask": spaces.MultiBinary(NUM_OFFSETS),
            }
        )
        self.state_space = spaces.Box(UNKNOWN, OCCUPIED, (self.height, self.width), np.uint8)
        self.action_space: spaces.Discrete | spaces.MultiDiscrete
        if candidates is None:
            self.action_space = spaces.Discrete(NUM_OFFSETS)
        else:
            self.action_space = spaces.MultiDiscrete([NUM_OFFSETS] * (TRAJECTORY_STEPS * candidates))

    def reset(
        self, seed: int | None, options: dict[str, Any] | None, rng: np.random.Generator
    ) -> tuple[list[Observation], dict[str, Any]]:
        """A new episode (map, start) from the seed (else the next seed of ``rng``) and options;
        the agents' observations and info. A failed reset leaves no episode."""
        self.episode = None
        core = _core()
        unknown = sorted(set(options or {}) - set(self.defaults))
        if unknown:  # ignored, as environment APIs do, but said
            warnings.warn(
                f"ignoring unknown reset options {unknown}; known: {sorted(self.defaults)}", stacklevel=3
            )
        opts = {**self.defaults, **{k: v for k, v in (options or {}).items() if k in self.defaults}}
        episode_seed = int(rng.integers(0, 2**63)) if seed is None else seed
        if opts["map_file"] is not None:
            m = core.Map.load(opts["map_file"])
        else:
            map_seed = _seed(opts["map_seed"], "map_seed")
            m = core.Map.generate(float(opts["size_m"]), episode_seed if map_seed is None else map_seed)
        self._check_fits(m)
        episode = core.Episode(
            m,
            agents=self.agents,
            seed=episode_seed,
            max_steps=self.max_steps,
            random_start=self.random_start,
        )
        self.episode = episode
        self.before = episode.agent_cells
        self.recorder = None
        self.known = episode.known_free_cells
        self.travel = np.asarray(episode.travel_m)
        obs = self.observe()
        return obs, {**self.info(final=False), "seed": episode_seed}

    def _check_fits(self, m: Map) -> None:
        """A ValueError unless map ``m`` fits the spaces: no wider or taller than the first map,
        and no more free lattice points (the most nodes its graph can have) than ``max_nodes``."""
        if m.width > self.width or m.height > self.height:
            raise ValueError(
                f"the map is {m.width} x {m.height} cells but the spaces hold {self.width} x {self.height} "
                "(the first map's size); build the environment with the largest map (map_file or size_m)"
            )
        cells = _core().NODE_SPACING_CELLS
        x, y = m.start
        nodes = int(np.count_nonzero(m.truth()[y % cells :: cells, x % cells :: cells] == FREE))
        if nodes > self.max_nodes:
            raise ValueError(
                f"the map's graph can have {nodes} nodes but the observation space holds "
                f"max_nodes={self.max_nodes}; build the environment with a larger max_nodes "
                "(or the largest map as map_file or size_m)"
            )

    def live(self, what: str) -> Episode:
        """The running episode (a RuntimeError naming ``what`` if there is none)."""
        if self.episode is None:
            raise RuntimeError(f"no episode: call reset() before {what} (a failed reset leaves none)")
        return self.episode

    def observe(self) -> list[Observation]:
        ep = self.live("observe()")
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

    def step(
        self, actions: list[Any], names: list[str]
    ) -> tuple[list[Observation], np.ndarray, bool, bool, dict[str, Any]]:
        """Executes one action per agent; observations, rewards [A], terminated, truncated, info."""
        ep = self.live("step()")
        if ep.finished:
            raise RuntimeError("the episode has ended; call reset()")
        top = NUM_OFFSETS - 1
        if self.candidates is None:
            moves = np.empty((self.agents, 2), np.int64)
            for i, (name, k) in enumerate(zip(names, actions, strict=True)):
                moves[i] = OFFSETS[_integer(k, f"{name}: the action", 0, top)]
            self.before = ep.agent_cells
            ep.step_actions(moves)
        else:
            size = self.candidates * TRAJECTORY_STEPS
            flat = np.empty((self.agents, size), np.int64)
            for i, (name, a) in enumerate(zip(names, actions, strict=True)):
                a = np.asarray(a)
                if not np.issubdtype(a.dtype, np.integer) or a.size != size:
                    raise TypeError(f"{name}: an action must be {size} integers in 0..={top}, got {a!r}")
                if a.min() < 0 or a.max() > top:
                    raise ValueError(f"{name}: trajectory actions must lie in 0..{top}")
                flat[i] = a.reshape(-1)
            traj = flat.reshape(self.agents, self.candidates, TRAJECTORY_STEPS)
            self.before = ep.agent_cells
            ep.step_candidates(OFFSETS[traj], selector=self.selector, score=self.score)
        known = ep.known_free_cells
        travel = np.asarray(ep.travel_m)
        area = (known - self.known) * self.cell_area
        rewards = self.area_weight * area - self.travel_weight * (travel - self.travel)
        self.known, self.travel = known, travel
        terminated = ep.exploration_done
        truncated = not terminated and ep.steps >= ep.max_steps
        return self.observe(), rewards, terminated, truncated, self.info(final=terminated or truncated)

    def action_masks(self) -> np.ndarray:
        """Per agent, the actions that need no repair, bool: ``[A, 25]``; with ``candidates``
        ``[A, 8K * 25]`` (each trajectory's first offset masked, its later ones all allowed, as a
        maskable trainer flattens a ``MultiDiscrete``)."""
        masks = self.live("action_masks()").action_masks().astype(bool)
        if self.candidates is None:
            return masks
        steps = np.ones((self.agents, self.candidates, TRAJECTORY_STEPS, NUM_OFFSETS), bool)
        steps[:, :, 0] = masks[:, None]
        return steps.reshape(self.agents, -1)

    def state(self) -> np.ndarray:
        """The shared belief padded to the state space (see the module documentation)."""
        belief = np.asarray(self.live("state()").belief())
        state = np.full(self.state_space.shape, OCCUPIED, np.uint8)
        state[: belief.shape[0], : belief.shape[1]] = belief
        return state

    def planner_actions(self, name: PlannerName) -> list[int]:
        """Every agent's action under the classical planner ``name`` (its next hop as a
        ``Discrete(25)`` action; the planner keeps its state across calls)."""
        moves = self.live("planner_actions()").planner_moves(name)
        return [int((dj + 2) * 5 + (di + 2)) for di, dj in moves]

    def info(self, final: bool) -> dict[str, Any]:
        ep = self.live("info()")
        info: dict[str, Any] = {"step": ep.steps, "travel_m": list(ep.travel_m)}
        if final:
            info["metrics"] = {k: v for k, v in ep.metrics().items() if k not in WALL_CLOCK_METRICS}
        return info

    def render(self) -> np.ndarray:
        """The belief, frontiers, agents and trails as RGB uint8 [H, W, 3] (:mod:`pcdp.gif`'s
        picture, one pixel per cell)."""
        from .gif import GifRecorder

        episode = self.live("render()")
        if self.recorder is None:
            self.recorder = GifRecorder(scale=1, legend=False)
        self.recorder.add(episode, self.before)
        return np.asarray(self.recorder.frames.pop())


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
