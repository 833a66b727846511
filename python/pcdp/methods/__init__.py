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

from .episodes import StepHook, planner_plan, propose, run_diffusion_episode
from .presets import CLASSICAL_METHODS, DIFFUSION_METHODS, MODELS, DiffusionMethod, model_path

__all__ = [
    "CLASSICAL_METHODS",
    "DIFFUSION_METHODS",
    "MODELS",
    "DiffusionMethod",
    "StepHook",
    "model_path",
    "planner_plan",
    "propose",
    "run_diffusion_episode",
]
