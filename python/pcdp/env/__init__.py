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

from .parallel import ExplorationParallelEnv, env, parallel_env
from .single import ExplorationEnv
from .task import (
    ENV_ID,
    FREE,
    MAX_AGENTS,
    MAX_SEED,
    MAX_VISIBLE_FRONTIERS,
    OCCUPIED,
    OFFSETS,
    TRAJECTORY_STEPS,
    UNKNOWN,
    WALL_CLOCK_METRICS,
    Observation,
)

__all__ = [
    "ENV_ID",
    "FREE",
    "MAX_AGENTS",
    "MAX_SEED",
    "MAX_VISIBLE_FRONTIERS",
    "OCCUPIED",
    "OFFSETS",
    "TRAJECTORY_STEPS",
    "UNKNOWN",
    "WALL_CLOCK_METRICS",
    "ExplorationEnv",
    "ExplorationParallelEnv",
    "Observation",
    "env",
    "parallel_env",
]
