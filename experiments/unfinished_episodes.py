"""Traces unfinished diffusion episodes of the generated 140 m table (``runs/gen140``): per agent,
the distinct nodes it visits and its stand-stills in the last 64 steps, the explored fraction
at half time, 64 steps before the end and at the end, and at the end each agent's guidepost: how
many nodes its path to the nearest node with utility has and how far (straight line) that node is.

    .venv/bin/python experiments/unfinished_episodes.py METHOD MODEL MAP,MAP,...
    # e.g. dare-independent models/dare-cpu.safetensors 6,19,30,61,79

The episodes are the table's (same map, start nodes and seed), so the metrics printed are its rows.
"""

import sys
import tempfile

import numpy as np
import torch

from pcdp import _core
from pcdp.checkpoint import load_checkpoint
from pcdp.constants import DEFAULT_SIZE_M, FEATURE_SCALE_M
from pcdp.evaluate import episode_from_spec
from pcdp.methods import DIFFUSION_METHODS, run_diffusion_episode
from pcdp.policy import Policy

#: The gen140 table's team size.
AGENTS = 4


def trace_episode(policy: Policy, method, ev: _core.Evaluation, mi: int) -> None:
    """Runs map ``mi``'s episode of the table and prints its trace."""
    spec = ev.spec(mi)
    ep = episode_from_spec(spec)
    trace = []

    def hook(e, before, cand, chosen, trace=trace):
        trace.append((list(e.agent_cells), e.metrics()["explored_rate"]))

    m = run_diffusion_episode(policy, method, ep, seed=spec["seed"], on_step=hook)
    features = ep.observe()["features"][:, -1]  # [agents, nodes, 5], the current frame
    guide = features[..., 3] > 0.5
    far = np.hypot(features[..., 0], features[..., 1]) * FEATURE_SCALE_M
    hops = guide.sum(axis=1).tolist()
    to_useful = [round(float(far[a][guide[a]].max()), 1) if hops[a] else None for a in range(len(hops))]
    last = trace[-64:]
    nodes = [len({t[0][a] for t in last}) for a in range(AGENTS)]
    stay = [sum(1 for i in range(1, len(last)) if last[i][0][a] == last[i - 1][0][a]) for a in range(AGENTS)]
    expl = [round(trace[i][1], 4) for i in (len(trace) // 2, -65 if len(trace) > 65 else 0, -1)]
    print(
        f"map {mi}: success {m['success']} steps {m['steps']} d_max {m['d_max']:.0f} | last 64 steps: "
        f"distinct nodes per agent {nodes}, stays {stay}; explored at half/-64/end {expl}; "
        f"guidepost nodes {hops}, nearest useful node {to_useful} m away",
        flush=True,
    )


def main() -> None:
    method = DIFFUSION_METHODS[sys.argv[1]]
    model = sys.argv[2]
    maps = [int(x) for x in sys.argv[3].split(",")]
    torch.set_num_threads(1)
    net, _ = load_checkpoint(model)
    policy = Policy(net, method="ddim", steps=10)
    with tempfile.TemporaryDirectory() as out:
        ev = _core.Evaluation(
            out, ["nearest"], [sys.argv[1]], generate=100, size_m=DEFAULT_SIZE_M, agents=AGENTS, seed=0
        )
        for mi in maps:
            trace_episode(policy, method, ev, mi)
        del ev  # lets go of the folder's lock before the folder goes


if __name__ == "__main__":
    main()
