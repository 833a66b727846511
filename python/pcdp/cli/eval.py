"""``pcdp-eval``: the paper's experiment as one command and one table.

Every method on the same maps, agents' start nodes and seeds, in the one Rust evaluation
(``pcdp eval``, here through ``pcdp._core.Evaluation``): classical planners and the learned
methods (presets such as ``pcdp-rerank`` and ``dare-rerank``, or specs
``MODEL/PROPOSER/SELECTION/SCORE``; ``pcdp methods`` lists them) run as Rust episodes on every
core, no torch involved. Each finished episode is appended to ``results.csv`` (an interrupted run
resumes where it stopped); ``table.md`` has the paper's columns, per-agent travel, stand-still and
return rates, decision time, episode-level wins and best/worst counts; ``summary.json`` the same
as JSON. It prints a short table (success, D_max, D_sum, imbalance, decision time) and one line
that reads it; ``--json`` prints ``summary.json`` instead. With ``--ray`` every episode is a Ray
task (a Rust episode on a cluster node).

    pcdp-eval --generate 100 --size-m 140 --agents 4 --seed 0 --out runs/table1
    pcdp-eval --maps ../shared/maps/dare-train --first 3900 --count 100 --out runs/val
    pcdp-eval --generate 100 --ray auto --out runs/table1     # every episode a Ray task
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Sequence
from pathlib import Path

from ..constants import DEFAULT_SIZE_M
from ..pipes import quiet_broken_pipe
from . import MAX_SEED, add_maps_or_generate, check_seed_range, command_parser, int_range

#: The paper's Table 1 rows, then ours (every name a planner or a preset of ``pcdp methods``).
DEFAULT_METHODS = (
    "nearest",
    "nbvp",
    "tare",
    "ground_truth",
    "dare-independent",
    "dare-rerank",
    "dare8k-rerank",
    "pcdp-independent",
    "pcdp-rerank",
    "pcdp-null-rerank",
    "pcdp-gain",
    "dare-gain",
)


def parse_args(argv: Sequence[str] | None = None) -> argparse.Namespace:
    """The command line of ``pcdp-eval`` (``--help`` lists every option with its default)."""
    p = command_parser("pcdp-eval", __doc__, readable_defaults=True)
    add_maps_or_generate(
        p,
        "folder of DARE-format PNG maps (run in string order of names, as DARE)",
        "number of generated maps (seeds SEED, SEED+1, ...)",
    )
    p.add_argument(
        "--first",
        type=int_range(0),
        default=0,
        help="--maps: skip this many files in numeric order of their names (--first 3900 --count 100 "
        "on dare-train: the validation maps 3901-4000)",
    )
    p.add_argument("--count", type=int_range(1), default=None, help="--maps: use at most this many files")
    p.add_argument("--size-m", type=float, default=DEFAULT_SIZE_M, help="side of generated maps in metres")
    p.add_argument("--agents", type=int_range(1, 64), default=4, help="agents per episode")
    p.add_argument("--seed", type=int_range(0, MAX_SEED), default=0, help="the evaluation seed")
    p.add_argument(
        "--max-steps", type=int_range(1), default=None, help="decision limit (default: 128/256 by map size)"
    )
    p.add_argument(
        "--methods",
        default=",".join(DEFAULT_METHODS),
        help="comma-separated table rows: planners, learned presets or specs (`pcdp methods`)",
    )
    p.add_argument(
        "--sampler", default="ddim:10", help="reverse process of the learned methods: ddim:N or ddpm:N"
    )
    p.add_argument(
        "--sampling-seed",
        type=int_range(0, MAX_SEED),
        default=0,
        help="added to each episode's seed for the diffusion noise only: the same maps, starts and "
        "classical rows, other candidates (repeats a learned row to measure its sampling noise)",
    )
    p.add_argument(
        "--models",
        default=None,
        metavar="DIR",
        help="folder of the models index that model names refer to (default: the first with an index.json of "
        "$PCDP_MODELS, the installed package's models, the repository's models/, ./models)",
    )
    p.add_argument(
        "--until-map",
        type=int_range(1),
        default=None,
        help="run only maps of index below this now (the table covers what is finished; rerun to go on)",
    )
    p.add_argument(
        "--physics",
        action="store_true",
        help="execute every hop with mecanum robots under rapier (adds makespan, driven distance, "
        "collisions, near misses, blocked hops)",
    )
    p.add_argument(
        "--recovery",
        type=int_range(1),
        default=None,
        metavar="W",
        help="stall recovery of the learned methods: after W decisions in which no node with utility "
        "was used up every agent follows its guidepost for W decisions (off: the paper's "
        "configuration; adds recovery_steps to the CSV)",
    )
    p.add_argument(
        "--threads", type=int_range(1, 256), default=None, help="episodes in parallel (default: one per core)"
    )
    p.add_argument(
        "--method-timeout",
        type=float,
        default=600.0,
        metavar="S",
        help="py: methods: seconds one episode may take before its worker is stopped and the episode "
        "reported (the other rows go on)",
    )
    p.add_argument(
        "--ray",
        metavar="ADDRESS",
        default=None,
        help="run every episode as a task on this Ray cluster (auto, HOST:PORT, or local); see pcdp.cluster",
    )
    p.add_argument(
        "--retries", type=int_range(0, 100), default=3, help="--ray: retries of a task whose worker died"
    )
    p.add_argument(
        "--rerun",
        default="",
        help="comma-separated methods (of --methods) to run again after their model or method changed: "
        "their rows in --out are dropped first (the old CSV is kept as results.rerun-N.csv); "
        "resume an interrupted re-run without it",
    )
    p.add_argument("--out", required=True, help="output folder (resumable)")
    p.add_argument("--quiet", action="store_true", help="no progress output")
    p.add_argument(
        "--json",
        action="store_true",
        help="print summary.json (every statistic, for programs) in place of the short table",
    )
    args = p.parse_args(argv)
    if args.generate is not None:
        check_seed_range(p, args.seed, args.generate, "generated maps")
    return args


@quiet_broken_pipe
def main(argv: Sequence[str] | None = None) -> int:
    """``pcdp-eval``: runs the pending episodes of the table and prints it; returns the exit status."""
    from .. import _core
    from ..runtime import models_dir
    from ..user import is_user_ref, make
    from ..user import run_rows as run_user_rows

    args = parse_args(argv)
    models = args.models or str(models_dir())
    methods = [m.strip() for m in args.methods.split(",") if m.strip()]
    rerun = [m.strip() for m in args.rerun.split(",") if m.strip()]
    if not_run := [m for m in rerun if m not in methods]:
        print(f"pcdp-eval: --rerun {not_run}: not in --methods", file=sys.stderr)
        return 2
    user_methods = [m for m in methods if is_user_ref(m)]
    try:
        for m in user_methods:
            make(m)
        ev = _core.Evaluation(
            args.out,
            methods,
            external=user_methods,
            maps_dir=args.maps,
            generate=args.generate,
            size_m=args.size_m,
            first=args.first,
            count=args.count,
            agents=args.agents,
            seed=args.seed,
            max_steps=args.max_steps,
            physics=args.physics,
            rerun=rerun,
            recovery=args.recovery,
            sampler=args.sampler,
            sampling_seed=args.sampling_seed,
            models=models,
        )
    except (_core.EvalError, _core.ModelError, OSError, ValueError) as e:
        print(f"pcdp-eval: {e}", file=sys.stderr)
        return 2
    pending = [(m, k) for m, k in ev.pending() if args.until_map is None or m < args.until_map]
    own = [(m, k) for m, k in pending if not is_user_ref(k)]
    if args.ray is None:
        try:
            ran = ev.run_pending(threads=args.threads, until_map=args.until_map, progress=not args.quiet)
        except (_core.EvalError, _core.ModelError, OSError) as e:
            print(f"pcdp-eval: {e} (finished episodes are kept; rerun to resume)", file=sys.stderr)
            return 1
        if not args.quiet:
            print(f"pcdp-eval: ran {ran} episodes", file=sys.stderr)
    else:
        from ..cluster import ClusterError, connect, run_episodes

        tasks = [(m, k, ev.spec(m)) for m, k in own]
        try:
            ray = connect(args.ray)
            settings = {
                "sampler": args.sampler,
                "sampling_seed": args.sampling_seed,
                "models": models,
                "model_sha256": {name: digest for name, (_, digest) in ev.learned.items()},
            }
            for map_index, method, metrics in run_episodes(ray, tasks, settings, args.retries):
                ev.record(map_index, method, metrics)
        except ClusterError as e:
            print(f"pcdp-eval: {e} (finished episodes are kept; rerun to resume)", file=sys.stderr)
            return 1
    try:
        failures = run_user_rows(
            ev,
            [(m, k) for m, k in pending if is_user_ref(k)],
            args.threads or os.cpu_count() or 1,
            args.method_timeout,
            not args.quiet,
        )
    except _core.EvalError as e:  # e.g. a method whose source changed since its first rows
        print(f"pcdp-eval: {e} (finished episodes are kept)", file=sys.stderr)
        return 1
    ev.finish()
    summary = (Path(args.out) / "summary.json").read_text()
    print(summary.rstrip("\n") if args.json else brief(json.loads(summary), args.out))
    if failures:
        print(
            f"pcdp-eval: {len(failures)} episodes of py: methods failed (above); their rows are missing from "
            "the table; fix the method and rerun to run them",
            file=sys.stderr,
        )
        return 1
    return 0


def brief(summary: dict, out: str | None = None) -> str:
    """A short table of an evaluation's ``summary.json`` and one line that reads it (which row
    has the lowest mean D_max, the makespan, the paper's primary metric, and which the highest),
    then where output folder ``out`` keeps the rest."""
    rows = summary["methods"]
    width = max([26, *(len(r["method"]) + 1 for r in rows)])
    lines = [
        f"{summary['maps']} maps, {summary['config']['agents']} agents (mean over maps; D_max is the "
        "makespan in metres, lower is better)",
        "",
        f"{'method':<{width}} {'success':>8} {'D_max':>8} {'D_sum':>8} {'imbalance':>10} {'ms/decision':>12}",
    ]
    for r in rows:
        d_max, d_sum, imbalance = (r[k]["mean"] for k in ("d_max", "d_sum", "d_imbalance"))
        lines.append(
            f"{r['method']:<{width}} {100 * r['success_rate']:>7.0f}% {d_max:>8.1f} {d_sum:>8.1f} "
            f"{imbalance:>10.1f} {r['plan_ms_per_step']['mean']:>12.1f}"
        )
    # A row that finishes fewer episodes has travelled less: rank the rows that finish the most.
    done = max((r["success_rate"] for r in rows if r["d_max"]["n"]), default=0.0)
    ranked = sorted(
        (r for r in rows if r["d_max"]["n"] and r["success_rate"] == done), key=lambda r: r["d_max"]["mean"]
    )
    if ranked:
        best, worst = ranked[0], ranked[-1]
        lines += [
            "",
            f"{best['method']} finishes fastest here ({best['d_max']['mean']:.1f} m), {worst['method']} "
            f"slowest ({worst['d_max']['mean']:.1f} m); a few maps say little, the paper's table has 100 "
            "(pcdp-eval --generate 100).",
        ]
    if out is not None:
        lines.append(f"Every column: {Path(out) / 'table.md'}; per episode: results.csv; as JSON: --json.")
    return "\n".join(lines)


if __name__ == "__main__":
    raise SystemExit(main())
