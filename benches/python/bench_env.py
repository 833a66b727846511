"""Speed of the environment API against the simulator under it, measured in the same run.

    .venv/bin/python benches/python/bench_env.py [--agents 4] [--size-m 140] [--steps 1000]

Both loops take the same seeded random valid moves (from the action masks) on the same maps:
"simulator" is ``pcdp._core.Episode.step_actions`` plus ``observe`` (what any caller needs per
step), "env" is ``ExplorationParallelEnv.step`` (padding to fixed spaces, masks, rewards, dicts).
Episodes restart on the next map seed when they end. Reports ms per step and the ratio.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from pcdp import _core
from pcdp.constants import DEFAULT_SIZE_M
from pcdp.env import OFFSETS, ExplorationParallelEnv


def simulator_loop(agents: int, size_m: float, steps: int, seed: int) -> float:
    rng = np.random.default_rng(seed)
    episode_seed = 0
    ep = _core.Episode(_core.Map.generate(size_m, episode_seed), agents=agents, seed=episode_seed)
    ep.observe()
    busy = 0.0
    for _ in range(steps):
        masks = ep.action_masks()
        moves = np.stack([OFFSETS[rng.choice(np.flatnonzero(m))] for m in masks])
        t = time.perf_counter()
        ep.step_actions(moves)
        ep.observe()
        busy += time.perf_counter() - t
        if ep.finished:
            episode_seed += 1
            ep = _core.Episode(_core.Map.generate(size_m, episode_seed), agents=agents, seed=episode_seed)
            ep.observe()
    return busy / steps


def env_loop(agents: int, size_m: float, steps: int, seed: int) -> float:
    rng = np.random.default_rng(seed)
    env = ExplorationParallelEnv(agents=agents, size_m=size_m)
    episode_seed = 0
    obs, _ = env.reset(seed=episode_seed)
    busy = 0.0
    for _ in range(steps):
        actions = {a: int(rng.choice(np.flatnonzero(obs[a]["action_mask"]))) for a in env.agents}
        t = time.perf_counter()
        obs, *_ = env.step(actions)
        busy += time.perf_counter() - t
        if not env.agents:
            episode_seed += 1
            obs, _ = env.reset(seed=episode_seed)
    return busy / steps


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--agents", type=int, default=4)
    p.add_argument("--size-m", type=float, default=DEFAULT_SIZE_M)
    p.add_argument("--steps", type=int, default=1000)
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    sim = simulator_loop(args.agents, args.size_m, args.steps, args.seed)
    env = env_loop(args.agents, args.size_m, args.steps, args.seed)
    print(f"{args.agents} agents, {args.size_m:g} m maps, {args.steps} random masked steps")
    print("| loop | ms per step |\n|---|---|")
    print(f"| simulator (step_actions + observe) | {sim * 1e3:.3f} |")
    print(f"| ExplorationParallelEnv.step | {env * 1e3:.3f} |")
    print(f"env / simulator: {env / sim:.2f}x")


if __name__ == "__main__":
    main()
