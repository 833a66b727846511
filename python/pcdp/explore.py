"""Multi-agent exploration with a trained policy: the PCDP loop and the DARE baselines.

Every step each agent's two observation frames go through the policy, which proposes K candidate
trajectories per agent (PCDP: one per planner id; DARE: K unconditioned samples); the team then
selects one per agent in coordination groups (``pcdp._core``: ``independent`` or the paper's joint
``exhaustive`` reranking, or ``branch_and_bound``, which picks the same combination faster), and
every agent executes the first move of its choice.

``pcdp-explore --checkpoint CKPT [--map MAP.png | --generate SEED --size-m 140] --agents 4`` runs one
episode and prints its metrics as JSON.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from typing import Any

import torch

from .checkpoint import load_checkpoint
from .data import Batch
from .policy import RECOMMENDED_DDIM_STEPS, Policy

#: How candidates are proposed.
PROPOSERS = ("pcdp", "dare")


def run_episode(
    policy: Policy,
    episode: Any,
    proposer: str = "pcdp",
    selector: str = "branch_and_bound",
    k: int = 8,
    seed: int = 0,
) -> dict[str, Any]:
    """Runs ``episode`` (a ``pcdp._core.Episode``) to its end; returns its metrics."""
    if proposer not in PROPOSERS:
        raise ValueError(f"proposer must be one of {list(PROPOSERS)}, got {proposer!r}")
    generator = torch.Generator().manual_seed(seed)
    while not episode.finished:
        obs = Batch.from_numpy(episode.observe()).observation()
        if proposer == "pcdp":
            candidates = policy.planner_candidates(obs, generator=generator)
        else:
            candidates = policy.unconditioned_candidates(obs, k=k, generator=generator)
        episode.step_candidates(candidates.numpy().astype("int64"), selector=selector)
    return episode.metrics()


def parse_args(argv: Sequence[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="pcdp-explore", description=__doc__.split("\n\n")[0])
    p.add_argument("--checkpoint", required=True)
    src = p.add_mutually_exclusive_group()
    src.add_argument("--map", help="a DARE-format map file")
    src.add_argument("--generate", type=int, default=0, help="seed of a generated map (default 0)")
    p.add_argument("--size-m", type=float, default=140.0)
    p.add_argument("--agents", type=int, default=4)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--proposer", choices=PROPOSERS, default="pcdp")
    selectors = ["independent", "exhaustive", "branch_and_bound", "anytime"]
    p.add_argument("--selector", choices=selectors, default="exhaustive")
    p.add_argument("--method", choices=["ddpm", "ddim"], default="ddim")
    p.add_argument("--steps", type=int, default=RECOMMENDED_DDIM_STEPS, help="denoising steps")
    p.add_argument("--threads", type=int, default=1)
    return p.parse_args(argv)


def main(argv: Sequence[str] | None = None) -> int:
    from . import _core

    args = parse_args(argv)
    torch.set_num_threads(args.threads)
    network, _ = load_checkpoint(args.checkpoint)
    policy = Policy(network, method=args.method, steps=args.steps)
    m = _core.Map.load(args.map) if args.map else _core.Map.generate(args.size_m, args.generate)
    episode = _core.Episode(m, agents=args.agents, seed=args.seed)
    metrics = run_episode(policy, episode, args.proposer, args.selector, seed=args.seed)
    print(json.dumps(metrics, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
