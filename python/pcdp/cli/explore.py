"""``pcdp-explore``: one multi-agent episode with a trained policy, beside a classical planner.

Every step each agent's two observation frames go through the policy, which proposes K candidate
trajectories per agent (PCDP: one per planner id; DARE: K unconditioned samples); the team then
selects one per agent in coordination groups and every agent executes the first move of its
choice. ``--method`` names a row of :data:`pcdp.methods.DIFFUSION_METHODS`; without
``--checkpoint`` the model shipped in ``models/`` is used.

    pcdp-explore --generate 0 --agents 4 --gif pcdp_run.gif

prints the metrics of the episode and of ``--compare`` (default ``nearest``) on the same map and
start nodes, as JSON.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import torch

from ..checkpoint import load_checkpoint
from ..diffusion import NUM_TRAIN_TIMESTEPS
from ..methods import DIFFUSION_METHODS, model_path, run_diffusion_episode
from ..pipes import quiet_broken_pipe
from ..policy import RECOMMENDED_DDIM_STEPS, Policy
from . import AGENTS, SEED, STEPS, THREADS, command_parser, int_range, print_json_result

#: The method ``pcdp-explore`` and ``make run`` use by default (our best PCDP row).
DEFAULT_METHOD = "pcdp-gain"


def parse_args(argv: Sequence[str] | None = None) -> argparse.Namespace:
    """The command line of ``pcdp-explore`` (``--help`` lists every option with its default)."""
    p = command_parser("pcdp-explore", __doc__, readable_defaults=True)
    p.add_argument("--checkpoint", default=None, help="model file (default: the shipped model of --method)")
    src = p.add_mutually_exclusive_group()
    src.add_argument("--map", help="a DARE-format map file")
    src.add_argument("--generate", type=SEED, default=0, help="seed of a generated map")
    p.add_argument("--size-m", type=float, default=140.0, help="side of a generated map")
    p.add_argument("--agents", type=AGENTS, default=4, help="agents in the team")
    p.add_argument("--seed", type=SEED, default=0, help="episode and noise seed")
    p.add_argument(
        "--max-steps", type=STEPS, default=None, help="decision limit (default: 128/256 by map size)"
    )
    p.add_argument(
        "--method",
        choices=sorted(DIFFUSION_METHODS),
        default=DEFAULT_METHOD,
        help="diffusion method (see pcdp.methods)",
    )
    p.add_argument(
        "--sampler", choices=["ddpm", "ddim"], default="ddim", help="sampler of the diffusion policy"
    )
    p.add_argument(
        "--steps",
        type=int_range(1, NUM_TRAIN_TIMESTEPS),
        default=RECOMMENDED_DDIM_STEPS,
        help="denoising steps",
    )
    p.add_argument(
        "--compare", default="nearest", help="classical planner run on the same episode ('' for none)"
    )
    p.add_argument("--gif", default=None, help="write the run as an animated GIF here")
    p.add_argument(
        "--log",
        default=None,
        metavar="RUN.mcap",
        help="write the run as an MCAP log Foxglove opens (docs/foxglove_layout.json), candidates included",
    )
    p.add_argument("--physics", action="store_true", help="drive every hop with mecanum robots under rapier")
    p.add_argument(
        "--recovery",
        type=STEPS,
        default=None,
        metavar="W",
        help="stall recovery, as pcdp-eval --recovery: after W decisions in which no node with utility was "
        "used up every agent follows its guidepost for W decisions (default: off, the paper's configuration)",
    )
    p.add_argument("--threads", type=THREADS, default=1, help="torch CPU threads")
    p.add_argument(
        "--compile", action="store_true", help="torch.compile the denoising step (faster decisions)"
    )
    return p.parse_args(argv)


def run(args: argparse.Namespace) -> dict[str, Any]:
    """The episode of ``args``; returns ``{method: metrics, compare: metrics}``."""
    from .. import _core
    from ..gif import GifRecorder

    torch.set_num_threads(args.threads)
    checkpoint = (
        Path(args.checkpoint) if args.checkpoint else model_path(DIFFUSION_METHODS[args.method].model)
    )
    network, _ = load_checkpoint(checkpoint)
    method = DIFFUSION_METHODS[args.method]
    if method.proposer == "planner" and not network.config.condition_on_planner:
        raise ValueError(f"{checkpoint}: not planner-conditioned, {args.method} needs planner ids")
    policy = Policy(network, method=args.sampler, steps=args.steps, compile=args.compile)
    m = _core.Map.load(args.map) if args.map else _core.Map.generate(args.size_m, args.generate)
    episode = _core.Episode(
        m,
        agents=args.agents,
        seed=args.seed,
        max_steps=args.max_steps,
        physics=args.physics,
        recovery=args.recovery,
    )
    baseline = episode.copy() if args.compare else None
    recorder = GifRecorder() if args.gif else None
    log = _core.EpisodeLog(args.log, args.agents) if args.log else None
    if log is not None:
        log.record(episode)

    def on_step(ep, cells, candidates, chosen) -> None:
        if recorder is not None:
            recorder.add(ep, cells, candidates, chosen)
        if log is not None:
            log.record(ep, candidates=candidates, chosen=list(chosen), cells_before=list(cells))

    t = time.perf_counter()
    metrics = run_diffusion_episode(policy, method, episode, seed=args.seed, on_step=on_step)
    result: dict[str, Any] = {args.method: metrics, "wall_s": time.perf_counter() - t}
    if baseline is not None:
        result[args.compare] = baseline.run_planner(args.compare)
    if recorder is not None:
        result["gif"] = str(recorder.save(args.gif))
    if log is not None:
        log.finish(episode)
        result["log"] = args.log
    return result


@quiet_broken_pipe
def main(argv: Sequence[str] | None = None) -> int:
    """``pcdp-explore``: one episode with a method beside a classical planner; prints both metrics as JSON."""
    return print_json_result("pcdp-explore", run, parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
