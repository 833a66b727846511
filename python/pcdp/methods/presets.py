"""The evaluation methods of the paper's Table 1 (and ours beside them), by name.

A diffusion method is a model (a key of :data:`MODELS`), a way of proposing candidates,
a selector and a score:

- proposer ``planner``: one candidate per planner id (PCDP; ``pcdp-cfg*``: with classifier-free
  guidance of the ids); ``null``: ``K`` samples under the null id (the same network,
  unconditioned); ``sample``: ``K`` samples of an unconditioned model (DARE);
- selector ``independent``: every agent alone; ``exhaustive``: the paper's joint reranking in
  coordination groups (25 m);
- score ``paper``: overlap + 0.02 x travel of the cells each candidate crosses (the paper's);
  ``frontier_gain``: the frontier points each candidate would see, counted once per group, against
  its travel and cost to go (ours; `crates/pcdp-sim/src/selection/gain.rs`); ``coverage_tour``:
  every agent alone takes the candidate after which TARE's min-max route over the remaining
  viewpoints is shortest, a rollout with TARE's router as the base policy (ours;
  `crates/pcdp-sim/src/selection/tour.rs`); ``team_tour``: the same with the agents choosing in
  turn, each knowing the others' choices (multi-agent rollout, ours);
- ``extra``: a classical planner whose next ``T_p - 1`` moves are one more candidate per agent
  (``*-gain-tare``: hybrids of ours, the diffusion candidates beside TARE's plan).

The paper's rows keep the paper's names (``dare-independent`` is DARE as published: one sample
per agent and decision); every other configuration has a name of its own. Classical methods
(``nearest``, ``nbvp``, ``tare``, ``ground_truth``, ...) run in Rust.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import torch

from .data import Batch
from .policy import Policy

if TYPE_CHECKING:
    from ._core import Episode, PlannerName, ScoreName, SelectorName

#: The models a diffusion method can use, with their shipped files (in ``models/``).
MODELS = {
    "pcdp": "pcdp-cpu.safetensors",
    "dare": "dare-cpu.safetensors",
    "dare8k": "dare8k-cpu.safetensors",
    # pcdp-cpu fine-tuned on 4-agent team demonstrations (models/README.md).
    "pcdpteam": "pcdp-team-cpu.safetensors",
    # DAgger (pcdp.dagger): dare-cpu fine-tuned on ground-truth take-overs of its own
    # closed-loop episodes (models/README.md).
    "daredagger": "dare-dagger-cpu.safetensors",
}


def model_path(model: str) -> Path:
    """The shipped file of ``model``: in ``$PCDP_MODELS`` if set, else in the repository's
    ``models/`` (an editable install), else in ``./models``."""
    if folder := os.environ.get("PCDP_MODELS"):
        return Path(folder) / MODELS[model]
    repo = Path(__file__).resolve().parents[2] / "models"
    return (repo if repo.is_dir() else Path.cwd() / "models") / MODELS[model]


@dataclass(frozen=True)
class DiffusionMethod:
    """How one table row proposes and selects candidates."""

    model: str
    proposer: str
    selector: SelectorName
    score: ScoreName
    #: Candidates per agent; with proposer ``planner`` a multiple of the model's planner ids
    #: (that many per id).
    k: int = 8
    paper: bool = False
    #: Weight per metre of travel, if not the score's own (paper 0.02, frontier_gain 0.1).
    travel: float | None = None
    #: A classical planner whose plan (rolled out on a copy of the episode) is offered to each
    #: agent beside the K candidates.
    extra: PlannerName | None = None
    #: Classifier-free guidance scale of the planner ids (proposer ``planner`` only; None: plain
    #: conditioning, :meth:`pcdp.policy.Policy.sample_actions`).
    guidance: float | None = None

    def describe(self) -> str:
        """One line: model, proposer x K (and its guidance scale if set), selector, score (and a
        travel weight if set)."""
        travel = "" if self.travel is None else f", travel weight {self.travel}"
        extra = "" if self.extra is None else f" + {self.extra}'s plan (its state kept across decisions)"
        guided = "" if self.guidance is None else f" at guidance {self.guidance:g}"
        proposer = f"{self.proposer} x{self.k}{guided}{extra}"
        return f"{self.model} model, {proposer}, {self.selector}, {self.score} score{travel}"


#: Every diffusion method by name (the paper's rows are marked ``paper=True``).
DIFFUSION_METHODS: dict[str, DiffusionMethod] = {
    "dare-independent": DiffusionMethod("dare", "sample", "independent", "paper", k=1, paper=True),
    "dare-rerank": DiffusionMethod("dare", "sample", "exhaustive", "paper", paper=True),
    "dare8k-rerank": DiffusionMethod("dare8k", "sample", "exhaustive", "paper", paper=True),
    "pcdp-independent": DiffusionMethod("pcdp", "planner", "independent", "paper", paper=True),
    "pcdp-rerank": DiffusionMethod("pcdp", "planner", "exhaustive", "paper", paper=True),
    "pcdp-null-rerank": DiffusionMethod("pcdp", "null", "exhaustive", "paper"),
    # The paper's row with classifier-free guidance of the planner ids: halfway to the null id,
    # and twice the id's pull.
    "pcdp-cfg05-rerank": DiffusionMethod("pcdp", "planner", "exhaustive", "paper", guidance=0.5),
    "pcdp-cfg2-rerank": DiffusionMethod("pcdp", "planner", "exhaustive", "paper", guidance=2.0),
    # Stronger pulls, for choosing the scale on the validation maps (models/README.md).
    "pcdp-cfg3-rerank": DiffusionMethod("pcdp", "planner", "exhaustive", "paper", guidance=3.0),
    "pcdp-cfg4-rerank": DiffusionMethod("pcdp", "planner", "exhaustive", "paper", guidance=4.0),
    "pcdp-gain": DiffusionMethod("pcdp", "planner", "exhaustive", "frontier_gain"),
    "pcdp-null-gain": DiffusionMethod("pcdp", "null", "exhaustive", "frontier_gain"),
    "dare-gain": DiffusionMethod("dare", "sample", "exhaustive", "frontier_gain"),
    "dare8k-gain": DiffusionMethod("dare8k", "sample", "exhaustive", "frontier_gain"),
    "pcdp-tour": DiffusionMethod("pcdp", "planner", "independent", "coverage_tour"),
    "dare-tour": DiffusionMethod("dare", "sample", "independent", "coverage_tour"),
    "pcdp-gain-tare": DiffusionMethod("pcdp", "planner", "exhaustive", "frontier_gain", extra="tare"),
    "dare-gain-tare": DiffusionMethod("dare", "sample", "exhaustive", "frontier_gain", extra="tare"),
    "pcdpteam-gain-tare": DiffusionMethod("pcdpteam", "planner", "exhaustive", "frontier_gain", extra="tare"),
    "pcdpteam-tour-tare": DiffusionMethod(
        "pcdpteam", "planner", "independent", "coverage_tour", extra="tare"
    ),
    "pcdpteam-teamtour-tare": DiffusionMethod(
        "pcdpteam", "planner", "independent", "team_tour", extra="tare"
    ),
    "dare-teamtour-tare": DiffusionMethod("dare", "sample", "independent", "team_tour", extra="tare"),
    "pcdpteam2-teamtour-tare": DiffusionMethod(
        "pcdpteam", "planner", "independent", "team_tour", k=16, extra="tare"
    ),
    "pcdpteam3-teamtour-tare": DiffusionMethod(
        "pcdpteam", "planner", "independent", "team_tour", k=24, extra="tare"
    ),
    "daredagger-independent": DiffusionMethod("daredagger", "sample", "independent", "paper", k=1),
    "daredagger-rerank": DiffusionMethod("daredagger", "sample", "exhaustive", "paper"),
}

#: Classical methods of the paper's table (any name of ``pcdp._core.PLANNER_NAMES`` works).
CLASSICAL_METHODS = ("nearest", "nbvp", "tare", "ground_truth")


def propose(policy: Policy, method: DiffusionMethod, obs: Batch, generator: torch.Generator) -> torch.Tensor:
    """Candidate offsets ``[A, K, T_p - 1, 2]`` for one decision of every agent (from the current
    action on, see :meth:`pcdp.policy.Policy.sample`)."""
    if method.proposer == "planner":
        if not policy.config.condition_on_planner:
            raise ValueError(f"{method.describe()}: the model is not planner-conditioned")
        per_planner, rest = divmod(method.k, policy.config.num_planners)
        if rest or not per_planner:
            ids = policy.config.num_planners
            raise ValueError(f"{method.describe()}: K must be a multiple of the model's {ids} planner ids")
        return policy.planner_candidates(
            obs, generator=generator, per_planner=per_planner, guidance=method.guidance
        )
    if method.guidance is not None:
        raise ValueError(f"{method.describe()}: guidance needs planner ids (proposer 'planner')")
    if method.proposer in ("null", "sample"):
        return policy.unconditioned_candidates(obs, k=method.k, generator=generator)
    raise ValueError(f"unknown proposer {method.proposer!r}")


def planner_plan(
    episode: Episode,
    planner: PlannerName,
    steps: int,
    solo: bool = False,
    seed: int | None = None,
    sensing: bool = True,
) -> np.ndarray:
    """The offsets ``[A, steps, 2]`` that classical ``planner`` would move every agent by in the
    next ``steps`` decisions; stays once the episode would be finished.

    The first decision is the episode's own kept planner (so a stateful planner such as TARE
    carries its tour and warm start from decision to decision, as in its own row; its time
    counts as the episode's planning time); the rest is rolled out on a copy of the episode,
    which senses as it goes and carries that planner's state, and its time is added too. With
    ``solo`` every agent is planned as if it explored alone (``Episode.planner_moves(solo=True)``:
    a single-agent demonstrator on the shared belief) and the roll-out moves every agent so;
    ``seed`` picks a planner instance of its own (default: the episode's seed). Without
    ``sensing`` the roll-out does not sense as it goes (``Episode.copy(sensing=False)``): the
    later moves are planned on the current belief alone, as a model sees it, instead of with
    what the true map would show on the way."""
    plan = np.zeros((len(episode.agent_cells), steps, 2), dtype=np.int64)
    if episode.finished or steps == 0:
        return plan
    plan[:, 0] = episode.planner_moves(planner, solo, seed)
    t = time.perf_counter()
    sim = episode.copy(planners=[planner], sensing=sensing)  # only this planner's state travels
    sim.step_actions(plan[:, 0])
    for k in range(1, steps):
        if sim.finished:
            break
        plan[:, k] = sim.planner_moves(planner, solo, seed)
        sim.step_actions(plan[:, k])
    episode.add_plan_time(time.perf_counter() - t)
    return plan


#: Called after every decision with (the episode after the move, every agent's cell before it,
#: the candidates ``[A, K, T_p - 1, 2]``, the chosen index per agent).
StepHook = Callable[["Episode", list[tuple[int, int]], np.ndarray, list[int]], None]


def run_diffusion_episode(
    policy: Policy,
    method: DiffusionMethod,
    episode: Episode,
    seed: int = 0,
    on_step: StepHook | None = None,
) -> dict[str, Any]:
    """Runs ``episode`` (a ``pcdp._core.Episode``) to its end with ``method``; returns its metrics.

    The time spent sampling candidates is added to the episode's planning time, so
    ``plan_ms_per_step`` is the whole decision time (sampling and selection) per step.
    """
    generator = torch.Generator().manual_seed(seed)
    while not episode.finished:
        t = time.perf_counter()
        obs = Batch.from_numpy(episode.observe()).observation()
        candidates = propose(policy, method, obs, generator).numpy().astype(np.int64)
        episode.add_plan_time(time.perf_counter() - t)
        if method.extra is not None:
            plan = planner_plan(episode, method.extra, candidates.shape[2])
            candidates = np.concatenate([candidates, plan[:, None]], axis=1)
        cells = episode.agent_cells
        chosen = episode.step_candidates(
            candidates, selector=method.selector, score=method.score, travel_weight=method.travel
        )
        if on_step is not None:
            on_step(episode, cells, candidates, chosen)
    return episode.metrics()
