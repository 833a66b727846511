"""Which candidate a diffusion method's selector takes, on the generated 140 m table's episodes.

    .venv/bin/python experiments/chosen_candidates.py METHOD MODELS_DIR MAPS [SAMPLING_SEED]
    # e.g. pcdp-rerank models 100      (models/next for the 20,000-step models)

Per agent and decision: the planner id whose candidate was chosen (PCDP's ``planner`` proposer;
``sample`` otherwise), whether it was the shortest of the agent's candidates (by the decoded
lattice offsets, before any repair), and whether the agent was alone (no other agent within the
25 m coordination radius, so a group of one that takes its lowest-score candidate). The episodes
are ``runs/gen140``'s (maps 0..MAPS-1, same starts and seeds; SAMPLING_SEED as ``pcdp-eval
--sampling-seed``), so each episode's D_max printed is its table row's. One torch thread, the
compiled denoising step, as ``pcdp-eval``'s workers.
"""

import sys
import tempfile
from collections import Counter

import numpy as np
import torch

from pcdp import _core
from pcdp.checkpoint import load_checkpoint
from pcdp.constants import COORDINATION_RADIUS_M as RADIUS_M
from pcdp.constants import DEFAULT_SIZE_M
from pcdp.evaluate import episode_from_spec, sampler_seed
from pcdp.methods import DIFFUSION_METHODS, MODELS, run_diffusion_episode
from pcdp.policy import Policy

#: The gen140 table's team size.
AGENTS = 4


def chosen_candidates(name: str, models: str, n_maps: int, sampling_seed: int = 0) -> None:
    """Runs METHOD with the models of MODELS_DIR on the table's first ``n_maps`` episodes and
    prints the shares above."""
    torch.set_num_threads(1)
    method = DIFFUSION_METHODS[name]
    net, _ = load_checkpoint(f"{models}/{MODELS[method.model]}")
    names = list(net.config.planners) if method.proposer == "planner" else ["sample"]
    policy = Policy(net, method="ddim", steps=10, compile=True)
    with tempfile.TemporaryDirectory() as folder:  # only the episodes' specs are wanted
        ev = _core.Evaluation(
            folder, [name], [name], generate=n_maps, size_m=DEFAULT_SIZE_M, agents=AGENTS, seed=0
        )
        specs = [{**ev.spec(m), "sampling_seed": sampling_seed} for m in range(n_maps)]
    chosen, chosen_alone = Counter(), Counter()
    decisions = shortest = alone = 0
    d_max = []

    def on_step(episode, cells, candidates, picks):
        nonlocal decisions, shortest, alone
        length = np.linalg.norm(candidates.astype(float), axis=-1).sum(-1)  # [A, K]
        xy = np.array(cells, dtype=float) * _core.CELL_SIZE_M
        gaps = np.linalg.norm(xy[:, None] - xy[None], axis=-1)
        for a, k in enumerate(picks):
            style = names[k % len(names)] if k < method.k else f"{method.extra} (extra)"
            decisions += 1
            chosen[style] += 1
            shortest += length[a, k] <= length[a].min()
            if (gaps[a] <= RADIUS_M).sum() == 1:
                alone += 1
                chosen_alone[style] += 1

    for m, spec in enumerate(specs):
        episode = episode_from_spec(spec)
        metrics = run_diffusion_episode(policy, method, episode, seed=sampler_seed(spec), on_step=on_step)
        d_max.append(metrics["d_max"])
        print(f"map {m}: D_max {metrics['d_max']:.2f} m", flush=True)
    print(
        f"{name}, {models}, sampling seed {sampling_seed}: {n_maps} maps, mean D_max {np.mean(d_max):.1f} m"
    )
    print(
        f"agent decisions {decisions}: shortest candidate chosen {shortest / decisions:.3f}, "
        f"alone {alone / decisions:.3f}"
    )
    styles = names + sorted(set(chosen) - set(names))
    print("chosen (all):   " + ", ".join(f"{s} {chosen[s] / decisions:.3f}" for s in styles))
    print("chosen (alone): " + ", ".join(f"{s} {chosen_alone[s] / max(alone, 1):.3f}" for s in styles))


def main() -> None:
    chosen_candidates(
        sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4]) if len(sys.argv) > 4 else 0
    )


if __name__ == "__main__":
    main()
