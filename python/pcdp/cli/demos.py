"""``pcdp-demos``: ``pcdp demos`` from Python, on this machine or as shards on a Ray cluster.

Takes the arguments of ``pcdp demos`` (the Rust generator does the work through
``pcdp._core.generate_demos``) plus ``--shards N``, and with ``--ray ADDRESS`` runs the shards
as Ray tasks (:mod:`pcdp.cluster`) writing into one shared ``--out``. Episode ``i`` belongs to
shard ``i mod N + 1`` and its content depends only on the run seed and ``i``, so any number of
shards, local or remote, gives the same episodes as one local run.

    pcdp-demos --generate 200 --episodes-per-planner 100 --out demos/            # local
    pcdp-demos --maps ../shared/maps/dare-train --map-count 3900 --out demos/ \\
        --ray auto --shards 64                                                     # a cluster
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from tqdm import tqdm

from ..config import PLANNERS
from ..constants import DEFAULT_ROTATE_MB, DEMO_MAX_STEPS, DEMO_SIZE_M
from ..pipes import quiet_broken_pipe
from . import (
    AGENTS,
    MAX_EPISODES_PER_PLANNER,
    MAX_MAPS,
    MAX_ROTATE_MB,
    NON_NEGATIVE,
    SEED,
    STEPS,
    THREADS,
    add_maps_or_generate,
    check_seed_range,
    command_parser,
    int_range,
)

#: Largest shard count (one task per shard; more shards than episodes only adds empty tasks).
MAX_SHARDS = 100_000


def parse_args(argv: Sequence[str] | None = None) -> argparse.Namespace:
    """The command line of ``pcdp-demos`` (``--help`` lists every option with its default)."""
    p = command_parser("pcdp-demos", __doc__, readable_defaults=True)
    add_maps_or_generate(p, "folder of PNG training maps", "generate N maps (map k from seed SEED + k)")
    p.add_argument(
        "--map-count",
        type=int_range(1, MAX_MAPS),
        default=None,
        help="--maps: only the first N files in numeric order of names",
    )
    p.add_argument("--size-m", type=float, default=DEMO_SIZE_M, help="side in metres of generated maps")
    p.add_argument(
        "--planners",
        default="all",
        help=f"all (the {len(PLANNERS)} demonstrator classes) or comma-separated names of: "
        + ", ".join(PLANNERS)
        + "; and planners of one's own as py:MODULE:ATTR or py:FILE.py:ATTR (pcdp.user; class ids "
        f"from {len(PLANNERS)} on, named in the files' metadata)",
    )
    p.add_argument(
        "--episodes-per-planner",
        type=int_range(1, MAX_EPISODES_PER_PLANNER),
        default=1000,
        help="episodes per demonstrator class",
    )
    p.add_argument("--seed", type=SEED, default=0, help="run seed")
    p.add_argument("--out", type=Path, required=True, help="output folder")
    p.add_argument("--resume", action="store_true", help="continue an interrupted run in --out")
    p.add_argument("--agents", type=AGENTS, default=1, help="agents per episode")
    p.add_argument("--max-steps", type=STEPS, default=DEMO_MAX_STEPS, help="decision limit per episode")
    p.add_argument(
        "--rotate-mb",
        type=int_range(1, MAX_ROTATE_MB),
        default=DEFAULT_ROTATE_MB,
        help="rotate files at this many MB",
    )
    p.add_argument("--shards", type=int_range(1, MAX_SHARDS), default=1, help="split the run into N shards")
    p.add_argument(
        "--threads",
        type=THREADS,
        default=None,
        help="threads per shard (default: all cores locally, 1 per Ray task)",
    )
    p.add_argument(
        "--ray",
        metavar="ADDRESS",
        default=None,
        help="run the shards as tasks on this Ray cluster (auto, HOST:PORT, or local)",
    )
    p.add_argument(
        "--retries", type=NON_NEGATIVE, default=3, help="--ray: retries of a task whose worker died"
    )
    args = p.parse_args(argv)
    check_seed_range(p, args.seed, args.generate or 0, "generated maps")
    return args


def settings(args: argparse.Namespace) -> dict[str, Any]:
    """The keyword arguments of ``pcdp._core.generate_demos`` shared by every shard."""
    from ..user import split_planners

    planners, user_planners = split_planners(args.planners)
    return {
        "out": str(args.out),
        "maps_dir": None if args.maps is None else str(args.maps),
        "map_count": args.map_count,
        "generate": args.generate or 0,
        "size_m": args.size_m,
        "planners": planners,
        "user_planners": user_planners,
        "episodes_per_planner": args.episodes_per_planner,
        "seed": args.seed,
        "agents": args.agents,
        "threads": args.threads if args.threads is not None else (1 if args.ray else None),
        "max_steps": args.max_steps,
        "rotate_mb": args.rotate_mb,
    }


@quiet_broken_pipe
def main(argv: Sequence[str] | None = None) -> int:
    """``pcdp-demos``: generates (or resumes) a demonstration set; returns the exit status."""
    from .. import _core
    from ..cluster import ClusterError

    args = parse_args(argv)
    try:
        existing = _core.demo_files(args.out) if args.out.is_dir() else []
    except (_core.DatasetError, OSError) as e:
        print(f"pcdp-demos: {e}", file=sys.stderr)
        return 2
    if existing and not args.resume:
        print(
            f"pcdp-demos: {args.out} already holds demonstrations; use --resume to continue",
            file=sys.stderr,
        )
        return 2
    try:
        kwargs = settings(args)
    except ValueError as e:  # a user planner that cannot be loaded (pcdp.user.UserError)
        print(f"pcdp-demos: {e}", file=sys.stderr)
        return 2
    started = time.perf_counter()
    bar = tqdm(total=args.shards, unit="shard", dynamic_ncols=True, disable=args.shards == 1)
    try:
        if args.ray is not None:
            from ..cluster import connect, run_demo_shards

            ray = connect(args.ray)
            cpus = kwargs["threads"] or 1
            reports = run_demo_shards(
                ray, kwargs, args.shards, args.retries, cpus, on_done=lambda _: bar.update(1)
            )
        else:
            from ..cluster import demo_shard

            reports = []
            for k in range(1, args.shards + 1):
                reports.append(demo_shard(kwargs, k, args.shards))
                bar.update(1)
    except (ClusterError, _core.DatasetError, _core.MapError, OSError, ValueError) as e:
        print(f"pcdp-demos: {e}", file=sys.stderr)
        return 2
    finally:
        bar.close()
    wall = time.perf_counter() - started
    generated = sum(r["generated"] for r in reports)
    done = sum(r["already_done"] for r in reports)
    print(
        f"pcdp-demos: {generated} episodes in {wall:.1f} s ({generated / max(wall, 1e-9):.2f} episodes/s) "
        f"over {args.shards} shard(s){' on Ray' if args.ray else ''}; {done} already done, "
        f"{sum(r['repaired'] for r in reports)} cut files repaired"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
