"""``pcdp-dagger``: demonstrations from the states a learned method reaches (DAgger, :mod:`pcdp.dagger`).

A learned method (``--method``, a preset of ``pcdp methods`` or a method spec, with
``--checkpoint`` in place of its model if given), sampled by the Rust runtime (no torch; its
threads: ``RAYON_NUM_THREADS``, default all cores), drives each episode; from
``--from-explored`` on, every ``--every`` decisions a demonstrator (``--experts``, cycled) takes
over a copy of the episode and its run to the end is recorded. The files read like those of
``pcdp demos``: train on a folder that holds them beside the original demonstrations (links are
fine).

    pcdp-dagger --generate 200 --size-m 140 --seed 20000 --agents 4 \\
        --method pcdpteam-gain-tare --experts all --out data/dagger-pcdp

A second run with the same arguments resumes; ``--shard K/N`` runs every N-th episode, so N
processes can share one folder.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path

from ..constants import DEFAULT_SIZE_M
from ..dagger import INDEX_BASE, LearnedEpisode, TakeOvers, pending, run_learned_episode, summary
from ..evaluate import parse_sampler
from ..pipes import quiet_broken_pipe
from ..runtime import models_dir
from . import (
    AGENTS,
    MAX_MAPS,
    MAX_SEED,
    NON_NEGATIVE,
    POSITIVE,
    SEED,
    STEPS,
    add_maps_or_generate,
    check_seed_range,
    command_parser,
    int_range,
    print_json_result,
)

#: The settings a resumed run must repeat (kept in ``dagger.json``).
SETTINGS_FILE = "dagger.json"


def parse_args(argv: Sequence[str] | None = None) -> argparse.Namespace:
    """The command line of ``pcdp-dagger``."""
    p = command_parser("pcdp-dagger", __doc__, readable_defaults=True)
    add_maps_or_generate(p, "folder of DARE-format PNG maps", "number of generated maps")
    p.add_argument(
        "--first", type=NON_NEGATIVE, default=0, help="with --maps: skip this many files (numeric order)"
    )
    p.add_argument(
        "--count", type=int_range(1, MAX_MAPS), default=None, help="with --maps: use this many files"
    )
    p.add_argument("--size-m", type=float, default=DEFAULT_SIZE_M, help="side of generated maps")
    p.add_argument("--seed", type=SEED, default=0, help="first generated map seed; episode seeds follow it")
    p.add_argument("--agents", type=AGENTS, default=4, help="agents per episode")
    p.add_argument("--max-steps", type=STEPS, default=None, help="decision limit (default: by map size)")
    p.add_argument("--method", required=True, help="the learned method: a preset (pcdp methods) or a spec")
    p.add_argument("--checkpoint", default=None, help="model file in place of the method's model")
    p.add_argument("--sampler", type=parse_sampler, default="ddim:10", help="ddim:N or ddpm:N")
    p.add_argument(
        "--experts", default="ground_truth", help="demonstrator classes, comma-separated, or 'all'"
    )
    p.add_argument(
        "--from-explored", type=float, default=0.8, help="explored fraction of the first take-over"
    )
    p.add_argument("--every", type=POSITIVE, default=4, help="decisions between take-overs")
    p.add_argument(
        "--max-take-overs",
        type=int_range(1, INDEX_BASE - 1),
        default=12,
        help="take-overs per episode at most",
    )
    p.add_argument("--shard", default="1/1", help="K/N: run episodes i with i mod N == K - 1")
    p.add_argument("--out", required=True, help="output folder")
    args = p.parse_args(argv)
    try:
        parse_shard(args.shard)
    except ValueError as e:
        p.error(str(e))
    # Generated maps use seeds SEED + i; episodes SEED + i for maps from a folder too.
    check_seed_range(p, args.seed, args.generate or args.count or 1, "episodes")
    return args


def learned_episodes(args: argparse.Namespace) -> list[LearnedEpisode]:
    """The episodes of ``args``, in order (before sharding)."""
    if args.generate is not None:
        return [
            LearnedEpisode(i, None, (args.seed + i, args.size_m), args.seed + i) for i in range(args.generate)
        ]
    from .. import _core

    folder = Path(args.maps)
    if not folder.is_dir():
        raise ValueError(f"{folder}: not a folder of maps")
    files = _core.map_files(folder, args.first, args.count)
    if not files:
        raise ValueError(f"{folder}: no .png maps in the range asked for")
    if args.seed + len(files) - 1 > MAX_SEED:
        raise ValueError(
            f"--seed {args.seed} with {len(files)} maps: episode seeds past {MAX_SEED} (2^64 - 1)"
        )
    return [LearnedEpisode(i, str(f), None, args.seed + i) for i, f in enumerate(files)]


def parse_shard(text: str) -> tuple[int, int]:
    """``K/N`` -> (K, N) with 1 <= K <= N."""
    k, _, n = text.partition("/")
    if not (k.isdigit() and n.isdigit() and 1 <= int(k) <= int(n)):
        raise ValueError(f"--shard must be K/N with 1 <= K <= N, got {text!r}")
    return int(k), int(n)


def check_settings(out: Path, settings: dict) -> None:
    """Writes ``dagger.json``, or refuses a folder written with other settings."""
    path = out / SETTINGS_FILE
    settings = json.loads(json.dumps(settings))  # tuples as JSON lists, as read back
    if path.exists():
        saved = json.loads(path.read_text())
        if saved != settings:
            diff = sorted(k for k in set(saved) | set(settings) if saved.get(k) != settings.get(k))
            raise ValueError(f"{path}: written with other settings ({', '.join(diff)}); use another --out")
        return
    path.write_text(json.dumps(settings, indent=1))


def run(args: argparse.Namespace) -> dict:
    """The run of ``args``; returns the folder's :func:`pcdp.dagger.summary`."""
    from .. import _core

    sampler = f"{args.sampler[0]}:{args.sampler[1]}"
    models = str(models_dir())
    # A bad method or model is refused before any file is written; the episodes run its spec.
    resolved = _core.Driver(args.method, args.agents, sampler, 0, models, args.checkpoint)
    method = resolved.spec
    experts = (
        list(_core.DEMONSTRATOR_CLASSES)
        if args.experts == "all"
        else [e.strip() for e in args.experts.split(",")]
    )
    unknown = [e for e in experts if e not in _core.DEMONSTRATOR_CLASSES]
    if unknown:
        raise ValueError(f"--experts: not demonstrator classes: {', '.join(unknown)}")
    take_overs = TakeOvers(tuple(experts), args.from_explored, args.every, args.max_take_overs)
    k, n = parse_shard(args.shard)
    specs = learned_episodes(args)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    settings = {
        "method": args.method,
        "spec": resolved.spec,
        "model_sha256": resolved.model_sha256,
        "sampler": list(args.sampler),
        "agents": args.agents,
        "max_steps": args.max_steps,
        "experts": experts,
        "from_explored": args.from_explored,
        "every": args.every,
        "max_take_overs": args.max_take_overs,
        "episodes": [[s.map_file, s.generated, s.seed] for s in specs],
    }
    check_settings(out, settings)
    metadata = {"dagger_method": args.method, "dagger_model_sha256": settings["model_sha256"]}
    todo = [s for s in pending(out, specs) if s.index % n == k - 1]
    from tqdm import tqdm

    for spec in tqdm(todo, desc=f"pcdp-dagger {k}/{n}", unit="episode"):
        run_learned_episode(
            method, sampler, spec, take_overs, out, args.agents, args.max_steps, metadata, models
        )
    return summary(out)


@quiet_broken_pipe
def main(argv: Sequence[str] | None = None) -> int:
    """``pcdp-dagger``: records demonstrator take-overs of a learned method's episodes; prints totals."""
    return print_json_result("pcdp-dagger", run, parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
