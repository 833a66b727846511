"""Throughput of demonstrations and evaluation on a local Ray cluster with 1 and 2 worker nodes,
against the local run measured in the same process (``python benches/python/bench_ray.py``).

Each worker node has one CPU; the head has none, so every task runs on a worker node. The
demonstration run is split into ``--shards`` shards; the evaluation runs the classical rows and
one diffusion row (the shipped dare model, DDIM-10) on generated maps.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def run(argv: list[str]) -> float:
    """Runs ``python -m`` argv; returns its wall time in seconds."""
    t = time.perf_counter()
    env = dict(os.environ, OMP_NUM_THREADS="1")
    p = subprocess.run([sys.executable, "-m", *argv], capture_output=True, text=True, env=env)
    if p.returncode != 0:
        raise SystemExit(f"{' '.join(argv)} failed:\n{p.stdout[-2000:]}\n{p.stderr[-2000:]}")
    return time.perf_counter() - t


def main() -> None:
    from ray.cluster_utils import Cluster

    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--maps", type=int, default=4, help="generated 100 m maps of the demonstration run")
    p.add_argument("--episodes-per-planner", type=int, default=4)
    p.add_argument("--shards", type=int, default=8)
    p.add_argument("--eval-maps", type=int, default=2, help="generated 140 m maps of the evaluation")
    p.add_argument("--json", action="store_true")
    args = p.parse_args()
    demos = ["pcdp.cli.demos", "--generate", str(args.maps), "--size-m", "100"]
    demos += ["--episodes-per-planner", str(args.episodes_per_planner)]
    episodes = 8 * args.maps * args.episodes_per_planner
    ev = ["pcdp.cli.eval", "--generate", str(args.eval_maps), "--size-m", "140", "--quiet"]
    ev += ["--methods", "nearest,nbvp,tare,dare-independent"]
    eval_episodes = 4 * args.eval_maps
    out: dict[str, float] = {}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        local_demos = run([*demos, "--threads", "1", "--out", str(tmp / "l1")])
        out["demos_local_1_thread_eps"] = episodes / local_demos
        local_eval = run([*ev, "--workers", "1", "--out", str(tmp / "e1")])
        out["eval_local_1_worker_eps"] = eval_episodes / local_eval
        for workers in (1, 2):
            cluster = Cluster(initialize_head=True, head_node_args={"num_cpus": 0})
            for _ in range(workers):
                cluster.add_node(num_cpus=1)
            cluster.wait_for_nodes()
            try:
                d = tmp / f"ray{workers}"
                s = run([*demos, "--shards", str(args.shards), "--ray", cluster.address, "--out", str(d)])
                out[f"demos_ray_{workers}_workers_eps"] = episodes / s
                e = tmp / f"rayeval{workers}"
                s = run([*ev, "--ray", cluster.address, "--out", str(e)])
                out[f"eval_ray_{workers}_workers_eps"] = eval_episodes / s
            finally:
                cluster.shutdown()
    out["demos_speedup_2_vs_1_workers"] = out["demos_ray_2_workers_eps"] / out["demos_ray_1_workers_eps"]
    out["eval_speedup_2_vs_1_workers"] = out["eval_ray_2_workers_eps"] / out["eval_ray_1_workers_eps"]
    out["demos_ray_1_worker_vs_local"] = out["demos_ray_1_workers_eps"] / out["demos_local_1_thread_eps"]
    out["eval_ray_1_worker_vs_local"] = out["eval_ray_1_workers_eps"] / out["eval_local_1_worker_eps"]
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        for k, v in out.items():
            print(f"{k:36s} {v:8.3f}")


if __name__ == "__main__":
    main()
