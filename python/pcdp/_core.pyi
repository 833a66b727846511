"""Type stubs of the native extension ``pcdp._core`` (the Rust simulator, demonstrations,
reranking and evaluation). Units: cells are 0.4 m (``CELL_SIZE_M``), lattice nodes 4 m apart
(``NODE_SPACING_CELLS`` cells), distances in metres, times in seconds unless named ``_ms``."""

from collections.abc import Sequence
from os import PathLike
from pathlib import Path
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

__version__: str

# Names as types, so a checker catches a misspelt one before a run. Stub-only (import them under
# ``typing.TYPE_CHECKING``); their members equal the lists below (tests/python/test_api_docs.py).
#: A classical planner (``PLANNER_NAMES``).
PlannerName = Literal[
    "nearest",
    "info_gain",
    "directional_+x",
    "directional_-x",
    "directional_+y",
    "directional_-y",
    "tare",
    "ground_truth",
    "nbvp",
]
#: A joint selection of candidates (``SELECTOR_NAMES``).
SelectorName = Literal["independent", "exhaustive", "branch_and_bound", "anytime"]
#: A candidate score (``SCORE_NAMES``).
ScoreName = Literal["paper", "frontier_gain", "coverage_tour", "team_tour"]

#: Every planner name, the eight demonstrator classes first (in class-id order).
PLANNER_NAMES: list[PlannerName]
METHOD_PRESETS: list[tuple[str, str, str]]
# The data contract (``pcdp.constants`` and ``pcdp.config.PLANNERS`` equal these; see
# tests/python/test_contract.py).
CELL_SIZE_M: float
NODE_SPACING_CELLS: int
#: Side in metres of a generated map when none is given.
DEFAULT_SIZE_M: float
#: The tools' sane bounds (``pcdp_run::bounds``).
MAX_MAPS: int
MAX_AGENTS: int
MAX_STEPS: int
MAX_EPISODES_PER_PLANNER: int
MAX_CANDIDATES: int
MAX_ROTATE_MB: int
MAX_THREADS: int
#: The joint selection's default coordination radius in metres.
COORDINATION_RADIUS_M: float
#: Demonstration runs: the default decision limit of an episode, the default file rotation in MB.
DEMO_MAX_STEPS: int
DEMO_SIZE_M: float
DEFAULT_ROTATE_MB: int
#: Planner classes in id order (the null id is their count).
DEMONSTRATOR_CLASSES: list[str]
SELECTOR_NAMES: list[SelectorName]
SCORE_NAMES: list[ScoreName]
#: Observation scales: ``dx, dy`` in metres / POSITION_SCALE_M, utility / UTILITY_SCALE.
POSITION_SCALE_M: float
UTILITY_SCALE: float
#: The most thinned frontier points a node sees (``utility`` is at most this / UTILITY_SCALE).
MAX_VISIBLE_FRONTIERS: int
#: The most planner classes a model may name.
MAX_PLANNERS: int
NODE_FEATURES: int
NODE_SPACING_M: float
NEIGHBOURHOOD: int
SELF_BIT: int
#: ``(di, dj)`` of each edge bit / ``Discrete(25)`` action.
OFFSET_OF_BIT: list[tuple[int, int]]
OBS_HORIZON: int
PRED_HORIZON: int

class MapError(ValueError): ...
class EpisodeError(ValueError): ...
class RerankError(ValueError): ...
class DatasetError(ValueError): ...
class EvalError(ValueError): ...
class ModelError(ValueError): ...
class OutputLocked(ValueError): ...

#: The lock file of a folder's single writer (evaluations, demonstrations).
LOCK_FILE: str

class OutputLock:
    """The output lock of the Rust writers: an exclusive ``flock`` on ``folder/name`` holding this
    process's id; ``OutputLocked`` names the holder. With ``remove`` the file goes on release."""

    def __init__(
        self, folder: str | PathLike[str], name: str = ".pcdp.lock", remove: bool = False
    ) -> None: ...
    @property
    def path(self) -> Path: ...
    def release(self) -> None: ...
    def __enter__(self) -> OutputLock: ...
    def __exit__(self, *exc: object) -> None: ...

#: An observation batch: ``features`` float32 [A, 2, N, 5] (dx, dy in metres / 192, utility / 39,
#: guidepost, occupancy), ``node_mask`` bool [A, 2, N], ``neighbours`` int64 [A, 2, N, 25]
#: (-1 padded), ``current`` int64 [A, 2].
Observation = dict[str, npt.NDArray[Any]]
#: Episode metrics: ``success`` bool, ``explored_rate``, ``steps``, ``travel_m`` (per agent),
#: ``d_max``, ``d_sum``, ``d_imbalance``, ``d_max_at_90`` (None if never reached), ``overlap_ratio``,
#: ``wall_s``, ``plan_ms_per_step``, ``stand_still_steps``, ``return_steps``, and their rates;
#: with physics also ``physics``: ``makespan_s``, ``driven_m``, ``collisions``, ``wall_contacts``,
#: ``near_misses``, ``blocked_hops``; with stall recovery also ``recovery_steps``.
Metrics = dict[str, Any]

class Map:
    """A DARE-format occupancy map (ground truth and start)."""

    @staticmethod
    def load(path: str | PathLike[str]) -> Map: ...
    @staticmethod
    def generate(size_m: float, seed: int) -> Map: ...
    def save(self, path: str | PathLike[str]) -> None: ...
    def truth(self) -> npt.NDArray[np.uint8]: ...
    def info(self) -> dict[str, Any]: ...
    @property
    def width(self) -> int: ...
    @property
    def height(self) -> int: ...
    @property
    def start(self) -> tuple[int, int]: ...

class Episode:
    """A multi-agent episode: shared belief and graph, several agents."""

    def __init__(
        self,
        map: Map,
        agents: int = 1,
        seed: int = 0,
        max_steps: int | None = None,
        random_start: bool = False,
        physics: bool = False,
        recovery: int | None = None,
    ) -> None: ...
    def observe(self, pad_to: int | None = None) -> Observation: ...
    def step_planner(self, name: PlannerName) -> None: ...
    def run_planner(self, name: PlannerName) -> Metrics: ...
    def planner_moves(
        self, name: PlannerName, solo: bool = False, seed: int | None = None
    ) -> npt.NDArray[np.int64]: ...
    def action_masks(self) -> npt.NDArray[np.bool_]: ...
    def step_actions(self, actions: npt.NDArray[np.int64]) -> None: ...
    def step_candidates(
        self,
        candidates: npt.NDArray[np.int64],
        selector: SelectorName = "branch_and_bound",
        radius_m: float = 25.0,
        score: ScoreName = "paper",
        travel_weight: float | None = None,
    ) -> list[int]: ...
    def add_plan_time(self, seconds: float) -> None: ...
    def copy(self, planners: Sequence[PlannerName] | None = None, sensing: bool = True) -> Episode: ...
    def belief(self) -> npt.NDArray[np.uint8]: ...
    def frontier_cells(self) -> list[tuple[int, int]]: ...
    def metrics(self) -> Metrics: ...
    @property
    def agent_cells(self) -> list[tuple[int, int]]: ...
    @property
    def finished(self) -> bool: ...
    @property
    def exploration_done(self) -> bool: ...
    @property
    def known_free_cells(self) -> int: ...
    @property
    def steps(self) -> int: ...
    @property
    def max_steps(self) -> int: ...
    @property
    def travel_m(self) -> list[float]: ...

class TeamView:
    """What a Python planner sees at one decision (``pcdp.user``): the shared graph as arrays
    over its N nodes in lattice order, every agent's node (an index) and the shared belief."""

    @property
    def step(self) -> int: ...
    @property
    def agents(self) -> npt.NDArray[np.int64]: ...
    @property
    def lattice_ids(self) -> npt.NDArray[np.int64]: ...
    @property
    def ij(self) -> npt.NDArray[np.int64]: ...
    @property
    def xy_m(self) -> npt.NDArray[np.float64]: ...
    @property
    def utility(self) -> npt.NDArray[np.int64]: ...
    @property
    def visited(self) -> npt.NDArray[np.bool_]: ...
    @property
    def neighbours(self) -> npt.NDArray[np.int64]: ...
    @property
    def hop_m(self) -> npt.NDArray[np.float64]: ...
    @property
    def belief(self) -> npt.NDArray[np.uint8]: ...

class Dataset:
    """Training windows of a demonstration folder (MCAP files)."""

    def __init__(
        self,
        path: str | PathLike[str],
        planners: Sequence[str] | None = None,
        include_failed: bool = False,
        files: Sequence[str | PathLike[str]] | None = None,
        below_index: int | None = None,
        holdout_every: int | None = None,
        holdout: bool = False,
        skip_damaged: bool = False,
    ) -> None: ...
    def __len__(self) -> int: ...
    @property
    def planner_classes(self) -> list[str]: ...
    @property
    def episodes(self) -> int: ...
    @property
    def skipped_bytes(self) -> int: ...
    def episode_index(self) -> npt.NDArray[np.int64]: ...
    def planner_index(self) -> npt.NDArray[np.int64]: ...
    def batch(self, indices: npt.NDArray[np.int64]) -> dict[str, npt.NDArray[Any]]: ...

class DemoFile:
    """One demonstration file of demonstrator take-overs (DAgger, ``pcdp.dagger``)."""

    def __init__(self, path: str | PathLike[str], metadata: dict[str, str] = ...) -> None: ...
    def record(
        self,
        episode: Episode,
        planner: str,
        index: int,
        seed: int,
        map_file: str | None = None,
        generated: tuple[int, float] | None = None,
    ) -> dict[str, Any]: ...
    def close(self) -> bool: ...

class EpisodeLog:
    """An MCAP episode log that Foxglove opens (``docs/foxglove_layout.json``)."""

    def __init__(self, path: str | PathLike[str], agents: int, start_unix_s: int | None = None) -> None: ...
    def record(
        self,
        episode: Episode,
        candidates: npt.NDArray[np.int64] | None = None,
        chosen: Sequence[int] | None = None,
        cells_before: Sequence[tuple[int, int]] | None = None,
    ) -> None: ...
    def finish(self, episode: Episode) -> None: ...

class Evaluation:
    """A resumable evaluation folder (plan, per-episode CSV, table) shared with ``pcdp eval``."""

    def __init__(
        self,
        out: str | PathLike[str],
        methods: Sequence[str],
        external: Sequence[str] = (),
        maps_dir: str | PathLike[str] | None = None,
        generate: int | None = None,
        size_m: float = 140.0,
        first: int = 0,
        count: int | None = None,
        agents: int = 4,
        seed: int = 0,
        max_steps: int | None = None,
        physics: bool = False,
        rerun: Sequence[str] = (),
        recovery: int | None = None,
        sampler: str = "ddim:10",
        sampling_seed: int = 0,
        models: str | PathLike[str] | None = None,
    ) -> None: ...
    def pending(self) -> list[tuple[int, str]]: ...
    @property
    def learned(self) -> dict[str, tuple[str, str]]: ...
    @property
    def maps(self) -> int: ...
    def map_name(self, map_index: int) -> str: ...
    def spec(self, map_index: int) -> dict[str, Any]: ...
    def episode(self, map_index: int) -> Episode: ...
    def run_classical(self, map_index: int, method: str) -> None: ...
    def run_pending(
        self, threads: int | None = None, until_map: int | None = None, progress: bool = False
    ) -> int: ...
    def record(
        self,
        map_index: int,
        method: str,
        metrics_json: str,
        spec: str | None = None,
        model_sha256: str | None = None,
    ) -> None: ...
    def finish(self) -> str: ...

class Policy:
    """A shipped model sampled by the Rust runtime (crates/pcdp-policy), no torch."""

    def __init__(self, path: str | PathLike[str], sampler: str = "ddim:10") -> None: ...
    @property
    def config(self) -> dict[str, Any]: ...
    @property
    def sampler(self) -> str: ...
    def reset(self) -> None: ...
    def sample_actions(
        self,
        obs: dict[str, np.ndarray],
        planner: np.ndarray,
        guidance: float | None = None,
        noise: np.ndarray | None = None,
        seed: int = 0,
    ) -> np.ndarray: ...

class Driver:
    """A learned method stepping an episode decision by decision, in Rust."""

    def __init__(
        self,
        method: str,
        agents: int,
        sampler: str = "ddim:10",
        seed: int = 0,
        models: str | PathLike[str] | None = None,
        checkpoint: str | None = None,
    ) -> None: ...
    @property
    def spec(self) -> str: ...
    @property
    def model(self) -> str: ...
    @property
    def model_sha256(self) -> str: ...
    def step(self, episode: Episode) -> tuple[np.ndarray, list[int]]: ...

def run_episode(
    spec: dict[str, Any],
    method: str,
    sampler: str = "ddim:10",
    sampling_seed: int = 0,
    models: str | PathLike[str] | None = None,
    model_sha256: str | None = None,
) -> str: ...
def run_user_episode(spec: dict[str, Any], planner: Any, label: str) -> str: ...
def cli(argv: list[str]) -> int: ...
def demo_files(path: str | PathLike[str]) -> list[str]: ...
def map_files(folder: str | PathLike[str], first: int = 0, count: int | None = None) -> list[str]: ...
def generate_demos(
    out: str | PathLike[str],
    maps_dir: str | PathLike[str] | None = None,
    map_count: int | None = None,
    generate: int = 20,
    size_m: float = 100.0,
    planners: str = "all",
    episodes_per_planner: int = 10,
    seed: int = 0,
    resume: bool = False,
    shard: tuple[int, int] = (1, 1),
    agents: int = 1,
    threads: int | None = None,
    max_steps: int = 256,
    rotate_mb: int = 64,
    user_planners: Sequence[tuple[str, Any]] = ...,
) -> dict[str, Any]: ...
def demo_episode_bytes(path: str | PathLike[str]) -> list[tuple[int, bytes]]: ...
def demo_planner_classes(files: Sequence[str | PathLike[str]]) -> list[str]: ...
