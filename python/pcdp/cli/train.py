"""``pcdp-train``: trains (or resumes) a policy on a folder of demonstrations.

``pcdp-train --demos DIR --preset cpu|wide|wide-encoder|paper --planners all|ground_truth --out CKPT``
streams the demonstrations in DIR (read by ``pcdp._core``), holds out whole episodes for validation and
writes ``CKPT`` and ``CKPT.state`` (:mod:`pcdp.training.loop`). Run again with the same arguments (a
larger ``--steps`` continues the schedule) to resume; ``--fresh`` starts over.
``--planners ground_truth`` trains the DARE baseline: ground-truth windows only, no planner
conditioning. Under ``torchrun`` each process is one rank of a data-parallel run.

    pcdp-train --demos demos/ --preset cpu --planners all --out pcdp.safetensors
    pcdp-train --demos demos/ --preset cpu --planners ground_truth --out dare.safetensors
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import sys
from collections.abc import Callable, Sequence
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import torch

from ..config import CPU_SCHEDULE_PRESETS, ModelConfig, TrainConfig
from ..model import PolicyNetwork, count_parameters
from ..pipes import quiet_broken_pipe
from ..training import distributed
from ..training.loop import train
from ..training.sources import DatasetSource
from ..training.state import TrainState, files_fingerprint, read_state, state_path
from ..training.stream import DEFAULT_HOLDOUT_EVERY, StreamingSource
from . import MAX_SEED, NON_NEGATIVE, POSITIVE, SEED, THREADS, command_parser

if TYPE_CHECKING:
    from .. import _core


def parse_args(argv: Sequence[str] | None = None) -> argparse.Namespace:
    """The command line of ``pcdp-train`` (``--help`` lists every option with its default)."""
    p = command_parser("pcdp-train", __doc__, readable_defaults=True)
    p.add_argument("--demos", required=True, help="folder of demonstration files")
    p.add_argument(
        "--preset",
        choices=[*CPU_SCHEDULE_PRESETS, "paper"],
        default="cpu",
        help=(
            "model size (cpu: 0.3 M parameters; wide: cpu with a 4x denoiser, 1.5 M; "
            "wide-encoder: cpu with a 64-wide 3-layer encoder, 0.4 M; paper: DARE's 12.5 M)"
        ),
    )
    p.add_argument(
        "--planners",
        choices=["all", "ground_truth"],
        default="all",
        help="all: PCDP (planner-conditioned); ground_truth: the DARE baseline (unconditioned)",
    )
    p.add_argument("--out", required=True, help="checkpoint file to write (.safetensors)")
    p.add_argument("--steps", type=POSITIVE, default=None, help="training steps (default: the preset's)")
    p.add_argument("--seed", type=SEED, default=0, help="run seed (rank r draws from seed + r)")
    p.add_argument(
        "--episodes",
        type=POSITIVE,
        default=None,
        help="use only episodes of global index below this (a prefix of the run; default: all)",
    )
    p.add_argument(
        "--holdout-every",
        type=POSITIVE,
        default=DEFAULT_HOLDOUT_EVERY,
        help="hold out one episode in N for validation (by a hash of its index)",
    )
    p.add_argument(
        "--val-files",
        type=NON_NEGATIVE,
        default=2,
        help="files whose held-out episodes form the validation set",
    )
    p.add_argument(
        "--chunk-files", type=POSITIVE, default=8, help="demonstration files in memory at a time (streaming)"
    )
    p.add_argument("--chunk-batches", type=POSITIVE, default=400, help="batches drawn from each chunk")
    p.add_argument("--batch-size", type=POSITIVE, default=None, help="default: the preset's")
    p.add_argument("--threads", type=THREADS, default=None, help="torch CPU threads (default: torch's)")
    p.add_argument(
        "--compile", action="store_true", help="torch.compile the neighbour attention (~3x faster)"
    )
    p.add_argument("--fresh", action="store_true", help="ignore CKPT.state and start over")
    p.add_argument(
        "--init",
        default=None,
        help="start a new run from this checkpoint's weights (fine-tuning; same preset and planners)",
    )
    p.add_argument("--lr", type=float, default=None, help="peak learning rate (default: the preset's)")
    p.add_argument(
        "--skip-damaged",
        action="store_true",
        help="read a damaged finished demonstration file up to the damage instead of refusing it",
    )
    p.add_argument("--force", action="store_true", help="replace an existing CKPT that is not being resumed")
    p.add_argument(
        "--device", default="cpu", help="cpu, cuda (this rank's GPU) or auto (cuda when available)"
    )
    p.add_argument("--amp", choices=["bf16"], default=None, help="bfloat16 autocast of the forward pass")
    return p.parse_args(argv)


def checkpoint_lock(out: str | os.PathLike[str]) -> contextlib.AbstractContextManager[object]:
    """The lock of a training run that writes checkpoint ``out``: ``.NAME.lock`` beside it (the
    output lock of the Rust writers, ``pcdp._core.OutputLock``), removed on release; another
    holder is an ``OutputLocked`` (a ``ValueError``) naming the folder and its pid. None on
    ``torchrun`` ranks other than 0 (they do not write), nor when the folder is missing
    (``pcdp-train`` reports that itself)."""
    out = Path(out)
    if os.environ.get("RANK", "0") != "0" or not out.parent.is_dir() or out.is_dir():
        return contextlib.nullcontext()
    from .. import _core

    return _core.OutputLock(out.parent, f".{out.name}.lock", remove=True)


@quiet_broken_pipe
def main(argv: Sequence[str] | None = None) -> int:
    """``pcdp-train``: trains (or resumes) a policy and writes the checkpoint; returns the exit status."""
    try:
        args = parse_args(argv)
        with checkpoint_lock(args.out):  # one writer per checkpoint
            return run(args)
    except BrokenPipeError:  # stdout closed: quiet_broken_pipe ends the script
        raise
    except (OSError, ValueError) as e:
        print(f"pcdp-train: {e}", file=sys.stderr)
        return 2


def configs(args: argparse.Namespace) -> tuple[TrainConfig, ModelConfig, list[str] | None]:
    """The training and model configs of the arguments, and the planners to read (None: all)."""
    overrides: dict[str, Any] = {"seed": args.seed}
    if args.steps is not None:
        overrides["steps"] = args.steps
    if args.batch_size is not None:
        overrides["batch_size"] = args.batch_size
    if args.lr is not None:
        overrides["lr"] = args.lr
    train_cfg = TrainConfig.preset(args.preset, **overrides)
    model_cfg = ModelConfig.preset(args.preset, condition_on_planner=args.planners == "all")
    planners = None if args.planners == "all" else ["ground_truth"]
    return train_cfg, model_cfg, planners


def checked_out(args: argparse.Namespace) -> tuple[Path, TrainState | None]:
    """``--out`` (a ValueError unless it can be written) and the state of a run to resume there."""
    out = Path(args.out)
    if out.is_dir():
        raise ValueError(f"--out {out}: is a directory (give the checkpoint file to write)")
    if not out.parent.is_dir():
        raise ValueError(f"--out {out}: folder {out.parent} does not exist")
    state = None if args.fresh else read_state(out)
    if out.exists() and state is None and not args.force:
        raise ValueError(f"--out {out}: exists and would be replaced by a new run; use --force")
    return out, state


def run_record(args: argparse.Namespace, files: list[str], train_cfg: TrainConfig) -> dict[str, Any]:
    """The run configuration kept in the training state (a resume must match it)."""
    return {
        "demos": str(Path(args.demos).resolve()),
        "files": len(files),
        "files_fingerprint": files_fingerprint(files),
        "planners": args.planners,
        "episodes": args.episodes,
        "holdout_every": args.holdout_every,
        "val_files": args.val_files,
        "chunk_files": args.chunk_files,
        "chunk_batches": args.chunk_batches,
        "seed": args.seed,
        "batch_size": train_cfg.batch_size,
    }


def check_init(args: argparse.Namespace, model_cfg: ModelConfig, run: dict[str, Any]) -> bool:
    """Whether ``--init`` is a checkpoint of the same model (else says why on stderr); records it
    in ``run``."""
    from ..checkpoint import CheckpointError, read_metadata
    from ..evaluate import sha256

    try:
        init_cfg, _ = read_metadata(args.init)
    except (CheckpointError, OSError) as e:
        print(f"pcdp-train: --init: {e}", file=sys.stderr)
        return False
    if init_cfg != model_cfg:
        diffs = ", ".join(init_cfg.differences(model_cfg))
        print(f"pcdp-train: --init {args.init}: another model ({diffs} differ)", file=sys.stderr)
        return False
    run["init"] = {"path": str(Path(args.init).resolve()), "sha256": sha256(args.init)}
    return True


def dataset_loader(args: argparse.Namespace, planners: list[str] | None) -> Callable[..., _core.Dataset]:
    """Reads a chunk of demonstration files (the held-out windows with ``held_out``)."""
    from .. import _core  # noqa: F811  (the extension, loaded on first use)

    def load(chunk: Sequence[str], held_out: bool = False) -> _core.Dataset:
        dataset = _core.Dataset(
            args.demos,
            planners=planners,
            files=list(chunk),
            below_index=args.episodes,
            holdout_every=args.holdout_every,
            holdout=held_out,
            skip_damaged=args.skip_damaged,
        )
        if dataset.skipped_bytes:
            print(
                f"pcdp-train: --skip-damaged: skipped {dataset.skipped_bytes} damaged bytes in {list(chunk)}",
                file=sys.stderr,
            )
        return dataset

    return load


def run(args: argparse.Namespace) -> int:
    """``pcdp-train`` with parsed arguments (under ``torchrun``, one rank of a data-parallel run)."""
    from .. import _core

    ranks = distributed.from_env()
    if args.seed + ranks.world - 1 > MAX_SEED:
        raise ValueError(f"--seed {args.seed} with {ranks.world} ranks: seeds past {MAX_SEED} (2^64 - 1)")
    device = distributed.resolve_device(args.device, ranks)
    if args.threads:
        torch.set_num_threads(args.threads)
    train_cfg, model_cfg, planners = configs(args)
    if train_cfg.batch_size % ranks.world:
        raise ValueError(f"--batch-size {train_cfg.batch_size} is not divisible by {ranks.world} ranks")
    out, state = checked_out(args)
    files = [str(f) for f in _core.demo_files(args.demos)]
    if not files:
        print(f"pcdp-train: {args.demos}: no demonstration files", file=sys.stderr)
        return 2
    if len(files) < ranks.world:
        raise ValueError(f"{args.demos}: {len(files)} demonstration files for {ranks.world} ranks")
    if model_cfg.condition_on_planner:
        # The planner vocabulary is the data's: the built-in classes, then any of the user's
        # (pcdp-demos --planners py:...), each its own planner id.
        model_cfg = replace(model_cfg, planners=tuple(_core.demo_planner_classes(files)))
    run = run_record(args, files, train_cfg)
    if args.init is not None and not check_init(args, model_cfg, run):
        return 2
    if args.lr is not None:
        run["lr"] = args.lr
    if ranks.world > 1:  # a one-process run keeps the keys it always had, so old states resume
        run["world_size"] = ranks.world
    if state is not None:
        state.check_resumable(model_cfg, run, state_path(out))
    mine = state.rank(ranks.rank) if state is not None else {}
    position = tuple(mine.get("stream_position", (0, 0, 0)))
    load = dataset_loader(args, planners)

    distributed.init(ranks, device)
    try:
        # Rank r streams every world-th file; the seed of its index stream differs by rank.
        source = StreamingSource(
            ranks.share(files), load, args.chunk_files, args.chunk_batches, args.seed + ranks.rank, position
        )
        val = load(files[: args.val_files], True) if ranks.main else None
        if val is not None:  # the main rank
            print(
                f"pcdp-train: {len(files)} files streamed {source.files_per_chunk} at a time "
                f"({len(source)} windows in the first chunk), {len(val)} validation windows; "
                f"{count_parameters(PolicyNetwork(model_cfg)):,} parameters; "
                f"{ranks.world} rank(s) on {device}",
                file=sys.stderr,
            )
        metrics = train(
            model_cfg,
            train_cfg,
            source,
            out,
            val_source=DatasetSource(val) if val is not None and len(val) else None,
            fresh=args.fresh,
            compile=args.compile,
            run=run,
            device=device,
            ranks=ranks,
            amp=args.amp,
            init=args.init,
        )
    finally:
        distributed.shutdown(ranks)
    if ranks.main:
        print(json.dumps(metrics))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
