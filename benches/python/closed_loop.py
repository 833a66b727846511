"""Closed-loop exploration with a trained policy beside the classical planners, on held-out maps.

Each map is explored once per method by the same team (``--agents``, episode seed ``--seed``, so
the same start nodes): the policy as PCDP (one candidate per planner id per agent, joint selection
in coordination groups) and, for reference, classical planners run by ``pcdp._core``. Prints the
mean of the paper's metrics per method (success, explored rate, D_max, D_sum, sensing overlap,
steps) and the wall time per team step (for PCDP: sampling every candidate plus joint selection).

    python benches/python/closed_loop.py --checkpoint CKPT [--maps DIR --first 3901 --count 20]
"""

from __future__ import annotations

import time

import numpy as np
import torch

import held_out
from pcdp import _core
from pcdp.checkpoint import load_checkpoint
from pcdp.explore import run_episode
from pcdp.policy import RECOMMENDED_DDIM_STEPS, Policy

COLUMNS = ("success", "explored_rate", "d_max", "d_sum", "overlap_ratio", "steps")


def main() -> None:
    p = held_out.parser(__doc__.split("\n\n")[0])
    p.add_argument("--agents", type=int, default=4)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--selector", default="exhaustive")
    p.add_argument("--steps", type=int, default=RECOMMENDED_DDIM_STEPS, help="DDIM steps")
    p.add_argument("--classical", default="nearest,nbvp,tare")
    args = p.parse_args()
    torch.set_num_threads(1)
    network, _ = load_checkpoint(args.checkpoint)
    policy = Policy(network, method="ddim", steps=args.steps)
    methods = ["pcdp"] + args.classical.split(",")
    rows: dict[str, list[dict]] = {m: [] for m in methods}
    for k in range(args.count):
        m = _core.Map.load(args.maps / f"{args.first + k}.png")
        for method in methods:
            episode = _core.Episode(m, agents=args.agents, seed=args.seed)
            t0 = time.perf_counter()
            if method == "pcdp":
                metrics = run_episode(policy, episode, "pcdp", args.selector, seed=args.seed)
            else:
                metrics = episode.run_planner(method)
            metrics["wall_ms_per_step"] = 1e3 * (time.perf_counter() - t0) / max(1, metrics["steps"])
            rows[method].append(metrics)
    print(
        f"{args.count} maps ({args.first}..{args.first + args.count - 1}), {args.agents} agents, "
        f"seed {args.seed}; pcdp: DDIM-{args.steps}, {args.selector} selection"
    )
    print("| method | " + " | ".join(COLUMNS) + " | wall ms/step |")
    print("|---" * (len(COLUMNS) + 2) + "|")
    for method, metrics in rows.items():
        means = [np.mean([float(r[c]) for r in metrics]) for c in COLUMNS]
        plan = np.mean([r["wall_ms_per_step"] for r in metrics])
        cells = [
            f"{v:.3f}" if c in ("success", "explored_rate", "overlap_ratio") else f"{v:.1f}"
            for c, v in zip(COLUMNS, means, strict=True)
        ]
        print(f"| {method} | " + " | ".join(cells) + f" | {plan:.1f} |")


if __name__ == "__main__":
    main()
