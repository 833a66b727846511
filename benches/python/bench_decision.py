"""Time per decision of a diffusion policy in closed loop: 4 agents x 8 candidates on a real episode.

    .venv/bin/python benches/python/bench_decision.py [--model models/pcdp-cpu.safetensors]
        [--threads 1] [--decisions 60] [--samplers ddim:10 ddpm:100] [--compile] [--runtime]

The shipped PCDP model drives a 4-agent episode on generated 140 m map 0 (one candidate per
planner id, exhaustive selection with the frontier-gain score); a decision is the observation,
its tensors and the sampling of all 32 candidates (the selection, ~1 ms in Rust, is not
included). Each sampler runs the same decisions in the same process, in rounds taken in turn:
with the frame cache (:class:`pcdp.policy.FrameCache`, the previous frames' node states from the
last decision) and without it, which is the baseline of the ratios; with ``--compile`` also with the compiled
denoising step (``Policy(compile=True)``; compiled once before timing; ``--compiled-only``
times that variant alone, for A/B runs of two checkouts taken in turn); with ``--runtime`` also
the Rust runtime (``pcdp.Policy``, frame cache on, on as many threads) in the same rounds, and
its speed against compiled torch's. Reports the mean, median and p95 per decision in ms and the
mean node count per frame.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import numpy as np
import torch

from pcdp import _core
from pcdp.checkpoint import load_checkpoint
from pcdp.constants import DEFAULT_SIZE_M
from pcdp.methods import model_path
from pcdp.policy import FrameCache, Policy
from pcdp.runtime import Policy as RuntimePolicy
from pcdp.training.data import Batch


def run(
    policy: Policy, decisions: int, size_m: float, map_seed: int, cache: bool
) -> tuple[list[float], list[int]]:
    """Decision times (s) and node counts over the first ``decisions`` decisions of the episode."""
    episode = _core.Episode(_core.Map.generate(size_m, map_seed), agents=4, seed=0)
    generator = torch.Generator().manual_seed(0)
    policy.frames = FrameCache()
    times, nodes = [], []
    while not episode.finished and len(times) < decisions:
        if not cache:
            policy.frames = FrameCache()
        t0 = time.perf_counter()
        obs = Batch.from_numpy(episode.observe()).observation()
        candidates = policy.planner_candidates(obs, generator=generator).numpy().astype(np.int64)
        times.append(time.perf_counter() - t0)
        nodes.append(int(obs.node_mask.sum(-1).float().mean()))
        episode.step_candidates(candidates, selector="exhaustive", score="frontier_gain")
    return times, nodes


def run_runtime(
    policy: RuntimePolicy, decisions: int, size_m: float, map_seed: int
) -> tuple[list[float], list[int]]:
    """:func:`run` for the Rust runtime (``pcdp.Policy``, its frame cache on): the observation and
    the sampling of all 32 candidates, timed alike."""
    episode = _core.Episode(_core.Map.generate(size_m, map_seed), agents=4, seed=0)
    policy.reset()
    times, nodes = [], []
    while not episode.finished and len(times) < decisions:
        t0 = time.perf_counter()
        obs = episode.observe()
        candidates = policy.planner_candidates(obs, seed=len(times))
        times.append(time.perf_counter() - t0)
        nodes.append(int(obs["node_mask"].sum(-1).mean()))
        episode.step_candidates(candidates, selector="exhaustive", score="frontier_gain")
    return times, nodes


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--model", default=str(model_path("pcdp")))
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--decisions", type=int, default=60)
    p.add_argument("--ddpm-decisions", type=int, default=12, help="decisions for DDPM samplers (slow)")
    p.add_argument("--size-m", type=float, default=DEFAULT_SIZE_M)
    p.add_argument("--map-seed", type=int, default=0)
    p.add_argument("--samplers", nargs="+", default=["ddim:10", "ddpm:100"])
    p.add_argument("--compile", action="store_true", help="also time the compiled denoising step")
    p.add_argument("--compiled-only", action="store_true", help="with --compile: skip the eager variants")
    p.add_argument("--rounds", type=int, default=3, help="rounds of every variant, taken in turn")
    p.add_argument(
        "--runtime", action="store_true", help="also time the Rust runtime (pcdp.Policy) in the same rounds"
    )
    args = p.parse_args()
    torch.set_num_threads(args.threads)
    os.environ["RAYON_NUM_THREADS"] = str(args.threads)  # the runtime's pool, made on first use
    network, _ = load_checkpoint(args.model)
    print(f"{args.model}; threads {args.threads}; 4 agents x 8 candidates; generated {args.size_m:g} m map")
    print("| sampler | frame cache | decisions | nodes per frame | mean (ms) | median (ms) | p95 (ms) |")
    print("|---|---|---|---|---|---|---|")
    for spec in args.samplers:
        method, steps = spec.split(":")
        n = args.ddpm_decisions if method == "ddpm" else args.decisions
        variants = (
            [] if args.compile and args.compiled_only else [("eager", False, False), ("eager", True, False)]
        )
        if args.compile:
            variants.append(("compiled", True, True))
        policies: dict[tuple[str, bool], Policy | RuntimePolicy] = {}
        if args.runtime:
            policies["runtime", True] = RuntimePolicy.load(args.model, spec)
        for label, cache, compiled in variants:
            policies[label, cache] = policy = Policy(
                network, method=method, steps=int(steps), compile=compiled
            )
            if compiled:  # compile (or load from torch's cache) before timing
                t0 = time.perf_counter()
                run(policy, 1, args.size_m, args.map_seed, cache)
                print(f"compilation (or cache load): {time.perf_counter() - t0:.1f} s")
        # Rounds in turn, so that a change in the machine's load touches every variant alike.
        times = {key: [] for key in policies}
        for _ in range(args.rounds):
            for (label, cache), policy in policies.items():
                if isinstance(policy, RuntimePolicy):
                    t, nodes = run_runtime(policy, n, args.size_m, args.map_seed)
                else:
                    t, nodes = run(policy, n, args.size_m, args.map_seed, cache)
                times[label, cache] += t
        means = {}
        for (label, cache), t in times.items():
            ms = [x * 1e3 for x in t]
            means[label, cache] = statistics.fmean(ms)
            p95 = float(np.percentile(ms, 95))
            print(
                f"| {spec} {label} | {'on' if cache else 'off'} | {len(ms)} | {statistics.fmean(nodes):.0f} "
                f"| {means[label, cache]:.1f} | {statistics.median(ms):.1f} | {p95:.1f} |"
            )
        if ("runtime", True) in means and ("compiled", True) in means:
            ratio = means["compiled", True] / means["runtime", True]
            print(f"{spec}: the Rust runtime {ratio:.2f}x faster than compiled torch (means)")
        if ("eager", False) not in means:
            continue
        base = means["eager", False]
        print(
            f"{spec}: against eager without the frame cache: "
            + ", ".join(
                f"{label} cache {'on' if c else 'off'} {base / m:.2f}x" for (label, c), m in means.items()
            )
        )


if __name__ == "__main__":
    main()
