"""The exploration task both environment classes run (see :mod:`pcdp.env`): the episode of
``pcdp._core.Episode``, its spaces, rewards and seeds, and the numbers of the spaces."""

from __future__ import annotations

import math
import warnings
from typing import TYPE_CHECKING, Any

import numpy as np
from gymnasium import spaces

from ..constants import (
    DEFAULT_SIZE_M,
    FEATURE_SCALE_M,
    MAX_AGENTS,
    MAX_CANDIDATES,
    MAX_OFFSET,
    MAX_STEPS,
    MAX_VISIBLE_FRONTIERS,
    NUM_BINS,
    NUM_OFFSETS,
    PRED_HORIZON,
    UTILITY_SCALE,
)

if TYPE_CHECKING:
    from .._core import Episode, Map, PlannerName, ScoreName, SelectorName
    from ..gif import GifRecorder

#: Offsets (di, dj) of the 25 actions, in action order.
OFFSETS = np.array(
    [(k % NUM_BINS - MAX_OFFSET, k // NUM_BINS - MAX_OFFSET) for k in range(NUM_OFFSETS)], dtype=np.int64
)
#: Steps of one trajectory action (``T_p``).
TRAJECTORY_STEPS = PRED_HORIZON
#: The Gymnasium id of :class:`ExplorationEnv` (registered by ``import pcdp``).
ENV_ID = "pcdp/Exploration-v0"
#: Seeds are unsigned 64-bit integers.
MAX_SEED = 2**64 - 1
#: Metrics of ``Episode.metrics`` that are wall-clock timings (left out of ``info``).
WALL_CLOCK_METRICS = ("wall_s", "plan_ms_per_step")
#: Belief codes of the state: unknown, free, occupied.
UNKNOWN, FREE, OCCUPIED = 0, 1, 2
#: One agent's observation: ``features``, ``node_mask``, ``neighbours``, ``current``, ``action_mask``.
Observation = dict[str, np.ndarray]


def _core() -> Any:
    """The native module, imported on first use."""
    from .. import _core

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
        size_m: float = DEFAULT_SIZE_M,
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
            candidates = _integer(candidates, "candidates", 1, MAX_CANDIDATES)
        if max_steps is not None:
            max_steps = _integer(max_steps, "max_steps", 1, MAX_STEPS)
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
        return [int((dj + MAX_OFFSET) * NUM_BINS + (di + MAX_OFFSET)) for di, dj in moves]

    def info(self, final: bool) -> dict[str, Any]:
        ep = self.live("info()")
        info: dict[str, Any] = {"step": ep.steps, "travel_m": list(ep.travel_m)}
        if final:
            info["metrics"] = {k: v for k, v in ep.metrics().items() if k not in WALL_CLOCK_METRICS}
        return info

    def render(self) -> np.ndarray:
        """The belief, frontiers, agents and trails as RGB uint8 [H, W, 3] (:mod:`pcdp.gif`'s
        picture, one pixel per cell)."""
        from ..gif import GifRecorder

        episode = self.live("render()")
        if self.recorder is None:
            self.recorder = GifRecorder(scale=1, legend=False)
        self.recorder.add(episode, self.before)
        return np.asarray(self.recorder.frames.pop())
