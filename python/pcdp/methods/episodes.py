"""Runs a diffusion method on an episode: candidates from the policy (:func:`propose`), a classical
planner's plan as one more candidate (:func:`planner_plan`) and the team's joint selection
(:func:`run_diffusion_episode`)."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np
import torch

from ..policy import Policy
from ..training.data import Batch
from .presets import DiffusionMethod

if TYPE_CHECKING:
    from .._core import Episode, PlannerName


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
