"""A classical planner through the PettingZoo environment: nothing is trained.

    .venv/bin/python examples/classical_env.py [--planner nearest] [--agents 4] [--seed 0]

Each step every agent takes the action the planner would take (``planner_actions``); the
episode's metrics come back in ``info`` at the end, next to the summed rewards.
"""

from __future__ import annotations

import argparse
import json

from pcdp.constants import DEFAULT_SIZE_M
from pcdp.env import ExplorationParallelEnv


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--planner", default="nearest")
    p.add_argument("--agents", type=int, default=4)
    p.add_argument("--size-m", type=float, default=DEFAULT_SIZE_M)
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    env = ExplorationParallelEnv(agents=args.agents, size_m=args.size_m)
    env.reset(seed=args.seed)
    returns = dict.fromkeys(env.agents, 0.0)
    while env.agents:
        _, rewards, _, _, infos = env.step(env.planner_actions(args.planner))
        for agent, r in rewards.items():
            returns[agent] += r
    metrics = infos["agent_0"]["metrics"]
    keys = ("success", "steps", "d_max", "d_sum", "explored_rate", "overlap_ratio")
    print(json.dumps({"returns": returns, **{k: metrics[k] for k in keys}}, indent=2))


if __name__ == "__main__":
    main()
