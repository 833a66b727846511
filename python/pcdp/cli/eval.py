"""``pcdp-eval``: the paper's experiment as one command and one table.

Every method on the same maps, agents' start nodes and seeds; classical planners run in Rust, the
diffusion methods (:mod:`pcdp.methods`) in Python worker processes (each loads its models once);
one writer, the Rust evaluation behind ``pcdp._core.Evaluation``, appends each finished episode to
``results.csv`` (so an interrupted run resumes where it stopped) and writes ``table.md`` (the
paper's columns, per-agent travel, stand-still and return rates, decision time, episode-level wins,
best/worst counts) and ``summary.json``. ``pcdp eval`` is the fast classical-only path.

    pcdp-eval --generate 100 --size-m 140 --agents 4 --seed 0 --out runs/table1
    pcdp-eval --maps ../shared/maps/dare-train --first 3900 --count 100 --out runs/val
    pcdp-eval --generate 100 --ray auto --out runs/table1     # every episode a Ray task
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import sys
from collections.abc import Sequence
from pathlib import Path

from tqdm import tqdm

from ..evaluate import SETTINGS_JSON, init_worker, parse_sampler, run_task, settings_mismatch, sha256
from ..methods import CLASSICAL_METHODS, DEFAULT_METHODS, DIFFUSION_METHODS, MODELS, model_path
from ..pipes import quiet_broken_pipe
from . import add_maps_or_generate, command_parser


def parse_args(argv: Sequence[str] | None = None) -> argparse.Namespace:
    """The command line of ``pcdp-eval`` (``--help`` lists every option with its default)."""
    p = command_parser("pcdp-eval", __doc__)
    add_maps_or_generate(
        p,
        "folder of DARE-format PNG maps (run in string order of names, as DARE)",
        "number of generated maps (seeds SEED, SEED+1, ...)",
    )
    p.add_argument(
        "--first",
        type=int,
        default=0,
        help="--maps: skip this many files in numeric order of their names (as pcdp demos --map-count; "
        "--first 3900 --count 100 on dare-train: the validation maps 3901-4000)",
    )
    p.add_argument(
        "--count",
        type=int,
        default=None,
        help="--maps: use at most this many files (run in string order, as DARE)",
    )
    p.add_argument("--size-m", type=float, default=140.0, help="side of generated maps")
    p.add_argument("--agents", type=int, default=4, help="agents per episode")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument(
        "--max-steps", type=int, default=None, help="decision limit (default: 128/256 by map size)"
    )
    p.add_argument("--methods", default=",".join(DEFAULT_METHODS), help="comma-separated table rows")
    p.add_argument("--sampler", type=parse_sampler, default=("ddim", 10), help="ddim:N or ddpm:N")
    p.add_argument(
        "--sampling-seed",
        type=int,
        default=0,
        help="added to each episode's seed for the diffusion samples only: the same maps, starts and "
        "classical rows, other candidates (repeats a diffusion row to measure its sampling noise)",
    )
    for model in MODELS:
        p.add_argument(
            f"--{model}-model", default=str(model_path(model)), help=f"checkpoint of the {model} model"
        )
    p.add_argument(
        "--until-map",
        type=int,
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
        type=int,
        default=None,
        metavar="W",
        help="stall recovery of the diffusion methods: after W decisions in which no node with utility was "
        "used up (visited, or its frontiers seen) every agent follows its guidepost until one is "
        "(default: off, the paper's configuration; adds recovery_steps to the CSV)",
    )
    p.add_argument("--workers", type=int, default=2, help="processes for the diffusion episodes")
    p.add_argument("--threads", type=int, default=1, help="torch CPU threads per worker")
    p.add_argument(
        "--compile", action="store_true", help="torch.compile the denoising step (faster decisions)"
    )
    p.add_argument(
        "--ray",
        metavar="ADDRESS",
        default=None,
        help="run every episode as a task on this Ray cluster (auto, HOST:PORT, or local); see pcdp.cluster",
    )
    p.add_argument("--retries", type=int, default=3, help="--ray: retries of a task whose worker died")
    p.add_argument(
        "--rerun",
        default="",
        help="comma-separated methods (of --methods) to run again after their model or method changed: "
        "their rows in --out are dropped first (the old CSV is kept as results.rerun-N.csv); "
        "resume an interrupted re-run without it",
    )
    p.add_argument("--out", required=True, help="output folder (resumable)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    return p.parse_args(argv)


@quiet_broken_pipe
def main(argv: Sequence[str] | None = None) -> int:
    """``pcdp-eval``: runs the pending episodes of the table and prints it; returns the exit status."""
    from .. import _core
    from ..checkpoint import CheckpointError, read_metadata

    args = parse_args(argv)
    methods = [m.strip() for m in args.methods.split(",") if m.strip()]
    known = set(_core.PLANNER_NAMES) | set(DIFFUSION_METHODS)
    unknown = [m for m in methods if m not in known]
    if unknown:
        choices = ", ".join(list(CLASSICAL_METHODS) + list(DIFFUSION_METHODS))
        print(f"pcdp-eval: unknown methods {unknown}; known: {choices}", file=sys.stderr)
        return 2
    if len(set(methods)) != len(methods):
        print(f"pcdp-eval: a method is named twice in {methods}", file=sys.stderr)
        return 2
    external = [m for m in methods if m in DIFFUSION_METHODS]
    models = {model: getattr(args, f"{model}_model") for model in MODELS}
    for model in sorted({DIFFUSION_METHODS[m].model for m in external}):
        try:
            config, _ = read_metadata(models[model])
        except (CheckpointError, OSError) as e:
            print(f"pcdp-eval: --{model}-model: {e}", file=sys.stderr)
            return 2
        needs_ids = any(
            DIFFUSION_METHODS[m].model == model and DIFFUSION_METHODS[m].proposer == "planner"
            for m in external
        )
        if needs_ids and not config.condition_on_planner:
            print(
                f"pcdp-eval: {models[model]}: not planner-conditioned (needed by {model} rows)",
                file=sys.stderr,
            )
            return 2
    if args.recovery is not None and args.recovery < 1:
        print(f"pcdp-eval: --recovery must be at least 1, got {args.recovery}", file=sys.stderr)
        return 2
    rerun = [m.strip() for m in args.rerun.split(",") if m.strip()]
    if not_run := [m for m in rerun if m not in methods]:
        print(f"pcdp-eval: --rerun {not_run}: not in --methods", file=sys.stderr)
        return 2
    settings = {
        "sampler": list(args.sampler),
        "sampling_seed": args.sampling_seed,
        "models": {k: str(Path(v).resolve()) for k, v in models.items()},
        "model_sha256": {
            k: sha256(models[k]) for k in sorted({DIFFUSION_METHODS[m].model for m in external})
        },
        "methods": {m: DIFFUSION_METHODS[m].describe() for m in external},
    }
    # Checked before the evaluation opens, which drops the rows of --rerun.
    problem = settings_mismatch(Path(args.out) / SETTINGS_JSON, settings, rerun)
    if problem:
        print(f"pcdp-eval: {problem}", file=sys.stderr)
        return 2
    try:
        ev = _core.Evaluation(
            args.out,
            methods,
            external,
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
        )
    except (_core.EvalError, OSError, ValueError) as e:
        print(f"pcdp-eval: {e}", file=sys.stderr)
        return 2
    pending = [(m, k) for m, k in ev.pending() if args.until_map is None or m < args.until_map]
    (Path(args.out) / SETTINGS_JSON).write_text(json.dumps(settings, indent=2) + "\n")
    bar = tqdm(total=len(pending), disable=args.quiet, unit="episode", dynamic_ncols=True)
    classical = [(m, k, ev.spec(m)) for m, k in pending if k not in DIFFUSION_METHODS]
    tasks = [
        (m, k, {**ev.spec(m), "sampling_seed": args.sampling_seed})
        for m, k in pending
        if k in DIFFUSION_METHODS
    ]
    init = (models, args.sampler, args.threads, args.compile)
    if args.ray is not None:
        from ..cluster import ClusterError, connect, run_episodes

        try:
            ray = connect(args.ray)
        except ClusterError as e:
            print(f"pcdp-eval: {e}", file=sys.stderr)
            return 2
        try:
            for map_index, method, metrics in run_episodes(
                ray, classical, tasks, models, args.sampler, args.retries
            ):
                ev.record(map_index, method, metrics)
                bar.update(1)
        except ClusterError as e:
            print(f"pcdp-eval: {e} (finished episodes are kept; rerun to resume)", file=sys.stderr)
            return 1
    else:
        for map_index, method, _ in classical:
            ev.run_classical(map_index, method)
            bar.update(1)
        if args.workers <= 1 or len(tasks) <= 1:
            init_worker(*init)
            for map_index, method, metrics in map(run_task, tasks):
                ev.record(map_index, method, metrics)
                bar.update(1)
        else:
            with mp.get_context("spawn").Pool(args.workers, init_worker, init) as pool:
                for map_index, method, metrics in pool.imap_unordered(run_task, tasks):
                    ev.record(map_index, method, metrics)
                    bar.update(1)
    bar.close()
    print(ev.finish())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
