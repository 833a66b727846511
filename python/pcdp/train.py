"""Training of the policy: ``pcdp-train`` and the library functions behind it.

``pcdp-train --demos DIR --preset cpu|paper --planners all|ground_truth --out CKPT`` trains on the
demonstrations in DIR (read by ``pcdp._core``), holds out whole episodes for validation, keeps EMA
weights, and writes

- ``CKPT``: the EMA weights with config and planner vocabulary (:mod:`pcdp.checkpoint`), and
- ``CKPT.state``: everything needed to resume (raw weights, EMA, optimiser, LR schedule, step, RNG
  states, configs), written with ``torch.save`` of tensors and plain containers only.

Run again with the same ``--out`` to resume from the last checkpoint (``--fresh`` starts over).
``--planners ground_truth`` trains the DARE baseline: ground-truth windows only and no planner
conditioning. The training loop itself (:func:`train`) takes any :class:`BatchSource`, so it runs on
synthetic data without the native module.
"""

from __future__ import annotations

import argparse
import copy
import json
import math
import os
import sys
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import torch
from torch.nn import functional as F
from tqdm import tqdm

from . import distributed, out_lock
from .actions import CURRENT_STEP, MAX_OFFSET, decode_actions, encode_actions
from .checkpoint import save_checkpoint
from .config import ModelConfig, TrainConfig
from .data import BATCH_KEYS, Batch
from .diffusion import diffusion_loss, make_scheduler
from .distributed import Ranks
from .model import PolicyNetwork, count_parameters, planner_dropout
from .pipes import quiet_broken_pipe
from .policy import RECOMMENDED_DDIM_STEPS, Policy
from .stream import DEFAULT_HOLDOUT_EVERY, StreamingSource


class BatchSource(Protocol):
    def __len__(self) -> int: ...

    def sample(self, batch_size: int, generator: torch.Generator) -> Batch:
        """``batch_size`` windows drawn with ``generator`` as one padded batch."""

    def batch(self, index: np.ndarray) -> Batch:
        """The windows at ``index`` as one padded batch."""


class ArraySource:
    """Windows held as numpy arrays (the layout of :class:`pcdp.data.Batch`, padded to a common N)."""

    def __init__(self, arrays: Mapping[str, np.ndarray], index: np.ndarray | None = None) -> None:
        self.arrays = compact_windows(arrays)
        self.index = np.arange(len(self.arrays["features"])) if index is None else np.asarray(index)

    def __len__(self) -> int:
        return len(self.index)

    def batch(self, index: np.ndarray) -> Batch:
        """The windows at ``index`` as one padded batch."""
        rows = self.index[np.asarray(index)]
        return Batch.from_numpy({k: self.arrays[k][rows] for k in BATCH_KEYS if k in self.arrays}).trimmed()

    def sample(self, batch_size: int, generator: torch.Generator) -> Batch:
        """``batch_size`` windows drawn uniformly with ``generator``."""
        pick = torch.randint(0, len(self), (batch_size,), generator=generator).numpy()
        return self.batch(pick)


def compact_windows(arrays: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Neighbour indices as int16 where they fit (4x less memory; widened per batch)."""
    arrays = dict(arrays)
    nbr = arrays["neighbours"]
    if nbr.dtype != np.int16 and nbr.shape[2] < np.iinfo(np.int16).max:
        arrays["neighbours"] = nbr.astype(np.int16)
    return arrays


class BatchListSource:
    """A fixed list of batches (tests, benchmarks): ``sample`` cycles through them."""

    def __init__(self, batches: Sequence[Batch]) -> None:
        self.batches = list(batches)
        self._next = 0

    def __len__(self) -> int:
        return sum(len(b) for b in self.batches)

    def batch(self, index: np.ndarray) -> Batch:
        """The windows at ``index`` as one padded batch."""
        return self.batches[int(index[0]) % len(self.batches)]

    def sample(self, batch_size: int, generator: torch.Generator) -> Batch:
        """``batch_size`` windows drawn uniformly with ``generator``."""
        b = self.batches[self._next % len(self.batches)]
        self._next += 1
        return b


class DatasetSource:
    """Windows of a ``pcdp._core.Dataset``, padded per batch by the native reader."""

    def __init__(self, dataset, index: np.ndarray | None = None) -> None:
        self.dataset = dataset
        self.index = np.arange(len(dataset), dtype=np.int64) if index is None else np.asarray(index, np.int64)

    def __len__(self) -> int:
        return len(self.index)

    def batch(self, index: np.ndarray) -> Batch:
        """The windows at ``index`` as one padded batch."""
        return Batch.from_numpy(self.dataset.batch(self.index[np.asarray(index)]))

    def sample(self, batch_size: int, generator: torch.Generator) -> Batch:
        """``batch_size`` windows drawn uniformly with ``generator``."""
        return self.batch(torch.randint(0, len(self), (batch_size,), generator=generator).numpy())


def load_demonstrations(
    demos: str | os.PathLike, planners: Sequence[str] | None, include_failed: bool = False
):
    """The ``pcdp._core.Dataset`` of the demonstrations in ``demos`` and the episode id of each window."""
    from . import _core  # the native reader; only needed for real data

    ds = _core.Dataset(
        str(demos), planners=None if planners is None else list(planners), include_failed=include_failed
    )
    return ds, np.asarray(ds.episode_index())


def split_by_episode(episodes: np.ndarray, val_fraction: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Window indices of training and validation; whole episodes go to one side."""
    if not 0.0 <= val_fraction < 1.0:
        raise ValueError(f"val fraction must be in [0, 1), got {val_fraction!r}")
    unique = np.unique(episodes)
    rng = np.random.default_rng(seed)
    n_val = int(round(len(unique) * val_fraction))
    if val_fraction > 0 and n_val == 0 and len(unique) > 1:
        n_val = 1
    val_eps = rng.permutation(unique)[:n_val]
    is_val = np.isin(episodes, val_eps)
    return np.nonzero(~is_val)[0], np.nonzero(is_val)[0]


class EMA:
    """Exponential moving average of weights with warm-up (decay ``1 - (1 + step) ** -power``)."""

    def __init__(self, network: PolicyNetwork, max_decay: float, power: float) -> None:
        self.network = copy.deepcopy(network).eval().requires_grad_(False)
        self.max_decay = max_decay
        self.power = power

    def decay(self, step: int) -> float:
        """The EMA decay after ``step`` optimiser steps (warm-up ``1 - (1 + step)^-power``, capped)."""
        return min(self.max_decay, max(0.0, 1.0 - (1.0 + step) ** -self.power))

    @torch.no_grad()
    def update(self, network: PolicyNetwork, step: int) -> None:
        """Moves the averaged weights towards ``network``'s (buffers are copied)."""
        d = self.decay(step)
        for e, p in zip(self.network.parameters(), network.parameters(), strict=True):
            e.lerp_(p.detach(), 1.0 - d)
        for e, b in zip(self.network.buffers(), network.buffers(), strict=True):
            e.copy_(b)


def cosine_with_warmup(
    optimizer: torch.optim.Optimizer, warmup: int, total: int
) -> torch.optim.lr_scheduler.LambdaLR:
    """A LambdaLR: linear warm-up over ``warmup`` steps, then cosine decay to 0 at ``total``."""

    def factor(step: int) -> float:
        if step < warmup:
            return (step + 1) / max(1, warmup)
        progress = (step - warmup) / max(1, total - warmup)
        return 0.5 * (1.0 + math.cos(math.pi * min(1.0, progress)))

    return torch.optim.lr_scheduler.LambdaLR(optimizer, factor)


def training_loss(
    network: PolicyNetwork,
    batch: Batch,
    scheduler,
    generator: torch.Generator,
    dropout_rate: float,
    action_head_weight: float = 1.0,
) -> torch.Tensor:
    """The diffusion loss, plus ``action_head_weight`` times the action head's cross-entropy when
    the network has one."""
    planner = None
    if network.config.condition_on_planner:
        planner = planner_dropout(batch.planner, dropout_rate, network.config.null_planner_id, generator)
    z = network.encode(batch, planner)
    memory = network.memory(z, planner)
    actions = encode_actions(batch.actions)
    loss = diffusion_loss(lambda x, t: network.predict_noise(x, t, memory), actions, scheduler, generator)
    if network.action_head is not None and action_head_weight > 0:
        logits = network.action_logits(z, planner)
        target = batch.actions + MAX_OFFSET  # [B, T_p, 2] class of each component
        loss = loss + action_head_weight * F.cross_entropy(logits.flatten(0, 2), target.flatten())
    return loss


@torch.no_grad()
def validate(
    network: PolicyNetwork,
    source: BatchSource,
    batches: int,
    batch_size: int,
    seed: int,
    action_head_weight: float = 1.0,
    device: torch.device | str = "cpu",
) -> dict[str, float]:
    """Loss (fixed noise and timesteps) and the accuracy of the sampled current action (DDIM, first
    batch), over ``batches`` batches of windows spread evenly over ``source``."""
    network.eval()
    gen = torch.Generator(torch.device(device)).manual_seed(seed)
    scheduler = make_scheduler("ddpm", prediction=network.config.prediction)
    n = len(source)
    losses, correct, total = [], 0, 0
    policy = Policy(network, "ddim", RECOMMENDED_DDIM_STEPS)
    # Windows spread evenly over the source (consecutive windows come from one episode).
    spread = np.linspace(0, n - 1, batches * batch_size).round().astype(np.int64)
    for i in range(batches):
        idx = spread[i * batch_size : (i + 1) * batch_size]
        batch = source.batch(idx).to(device)
        losses.append(float(training_loss(network, batch, scheduler, gen, 0.0, action_head_weight)))
        if i == 0:
            ids = batch.planner if network.config.condition_on_planner else torch.zeros_like(batch.planner)
            sampled = decode_actions(policy.sample_actions(batch.observation(), ids[:, None], gen))[:, 0]
            correct += int((sampled[:, CURRENT_STEP] == batch.actions[:, CURRENT_STEP]).all(-1).sum())
            total += len(batch)
    return {"val_loss": float(np.mean(losses)), "val_current_action_acc": correct / max(1, total)}


def state_path(out: Path) -> Path:
    """The training-state file beside the checkpoint ``out`` (``CKPT.state``)."""
    return out.with_name(out.name + ".state")


def read_state(out: str | os.PathLike) -> dict[str, Any] | None:
    """The training state saved beside checkpoint ``out`` (None when there is none)."""
    path = state_path(Path(out))
    if not path.exists():
        return None
    try:
        return torch.load(path, weights_only=True)
    except Exception as e:
        raise ValueError(f"{path}: not a readable training state ({e}); use --fresh to start over") from e


def check_run(state: dict[str, Any], run: dict[str, Any], path: Path) -> None:
    """Errors unless the saved run configuration equals ``run`` (what shapes the data stream)."""
    saved = json.loads(state.get("run", "{}"))
    keys = sorted({*saved, *run})
    diffs = {k: (saved.get(k), run.get(k)) for k in keys if saved.get(k) != run.get(k)}
    if diffs:
        text = ", ".join(f"{k}: {a!r} vs {b!r}" for k, (a, b) in diffs.items())
        raise ValueError(f"{path}: cannot resume, the run differs ({text}); use --fresh")


class Objective(torch.nn.Module):
    """:func:`training_loss` of ``network`` as a module's forward, so that
    ``DistributedDataParallel`` can wrap it and average the gradients of every rank."""

    def __init__(self, network: PolicyNetwork, scheduler, dropout_rate: float, action_head_weight: float):
        super().__init__()
        self.network = network
        self.scheduler = scheduler
        self.dropout_rate = dropout_rate
        self.action_head_weight = action_head_weight

    def forward(self, batch: Batch, generator: torch.Generator) -> torch.Tensor:
        """The loss of ``batch`` with noise, timesteps and planner dropout from ``generator``."""
        return training_loss(
            self.network, batch, self.scheduler, generator, self.dropout_rate, self.action_head_weight
        )


def _rank_state(source, generator: torch.Generator, noise: torch.Generator) -> dict[str, Any]:
    """What one rank must save to resume exactly: its data position and random streams."""
    state = {
        "stream_position": list(getattr(source, "position", (0, 0, 0))),
        "generator": generator.get_state(),
        "torch_rng": torch.get_rng_state(),
    }
    if noise is not generator:
        state["noise_generator"] = noise.get_state()
    return state


def train(
    model_cfg: ModelConfig,
    train_cfg: TrainConfig,
    train_source: BatchSource,
    out: str | os.PathLike,
    val_source: BatchSource | None = None,
    fresh: bool = False,
    progress: bool = True,
    log=None,
    compile: bool = False,
    run: dict[str, Any] | None = None,
    device: torch.device | str = "cpu",
    ranks: Ranks | None = None,
    amp: str | None = None,
) -> dict[str, Any]:
    """Train (or resume) and write ``out`` (EMA checkpoint) and ``out.state``; returns final metrics.

    ``run`` (JSON-able settings of the data stream, e.g. the demonstration folder) is saved with
    the state and must be equal to resume. A source with a ``position`` attribute (a
    :class:`pcdp.stream.StreamingSource`) has it saved as ``stream_position``.

    ``device`` is where the network trains (batches are moved to it); ``amp="bf16"`` runs the
    forward pass under bfloat16 autocast. With ``ranks`` of a ``torchrun`` world (see
    :mod:`pcdp.distributed`, process group joined), ``train_source`` is this rank's share, each
    step draws ``batch_size / world`` windows per rank and DistributedDataParallel averages the
    gradients; rank 0 alone validates and writes."""
    out = Path(out)
    run = dict(run or {})
    ranks = ranks or Ranks()
    device = torch.device(device)
    if train_cfg.batch_size % ranks.world:
        raise ValueError(f"batch size {train_cfg.batch_size} is not divisible by the {ranks.world} ranks")
    if amp not in (None, "bf16"):
        raise ValueError(f"amp must be None or 'bf16', got {amp!r}")
    local_batch = train_cfg.batch_size // ranks.world
    torch.manual_seed(train_cfg.seed)
    network = PolicyNetwork(model_cfg).to(device)
    ema = EMA(network, train_cfg.ema_decay, train_cfg.ema_warmup_power)
    optimizer = torch.optim.AdamW(
        network.parameters(), lr=train_cfg.lr, betas=train_cfg.betas, weight_decay=train_cfg.weight_decay
    )
    lr_schedule = cosine_with_warmup(optimizer, train_cfg.warmup_steps, train_cfg.steps)
    # One CPU stream for data and noise (rank r: seed + r); on a GPU the noise has its own there.
    generator = torch.Generator().manual_seed(train_cfg.seed + ranks.rank)
    noise = generator
    if device.type != "cpu":
        noise = torch.Generator(device).manual_seed(train_cfg.seed + ranks.rank)
    scheduler = make_scheduler("ddpm", prediction=model_cfg.prediction)
    step = 0
    if state_path(out).exists() and not fresh:
        state = read_state(out)
        saved = ModelConfig.from_dict(json.loads(state["model_config"]))
        if saved != model_cfg:
            diffs = ", ".join(f"{k}: {a!r} vs {b!r}" for k, (a, b) in saved.differences(model_cfg).items())
            raise ValueError(f"{state_path(out)}: cannot resume, model config differs ({diffs}); use --fresh")
        check_run(state, run, state_path(out))
        network.load_state_dict(state["model"])
        ema.network.load_state_dict(state["ema"])
        optimizer.load_state_dict(state["optimizer"])
        lr_schedule.load_state_dict(state["lr_schedule"])
        mine = state["ranks"][ranks.rank] if "ranks" in state else state
        generator.set_state(mine["generator"])
        if noise is not generator and "noise_generator" in mine:
            noise.set_state(mine["noise_generator"])
        torch.set_rng_state(mine["torch_rng"])
        step = int(state["step"])
    if compile:
        network.compile_neighbour_attention()
    objective: torch.nn.Module = Objective(
        network, scheduler, train_cfg.planner_dropout, train_cfg.action_head_weight
    )
    if ranks.world > 1:
        from torch.nn.parallel import DistributedDataParallel

        objective = DistributedDataParallel(
            objective, device_ids=[device.index] if device.type == "cuda" else None
        )
    autocast = torch.autocast(device.type, dtype=torch.bfloat16, enabled=amp == "bf16")
    metrics: dict[str, Any] = {"step": step}

    def save() -> None:
        per_rank = distributed.gather(_rank_state(train_source, generator, noise), ranks)
        if not ranks.main:
            return
        extra = {"step": step, "train_config": train_cfg.to_dict(), "metrics": metrics, "run": run}
        save_checkpoint(out, ema.network, extra=extra)
        state = {
            "model": network.state_dict(),
            "ema": ema.network.state_dict(),
            "optimizer": optimizer.state_dict(),
            "lr_schedule": lr_schedule.state_dict(),
            **per_rank[0],
            "step": step,
            "model_config": json.dumps(model_cfg.to_dict()),
            "train_config": json.dumps(train_cfg.to_dict()),
            "run": json.dumps(run),
        }
        if ranks.world > 1:
            state["ranks"] = per_rank
        tmp = state_path(out).with_name(state_path(out).name + ".tmp")
        torch.save(state, tmp)
        os.replace(tmp, state_path(out))

    bar = tqdm(total=train_cfg.steps, initial=step, disable=not (progress and ranks.main), dynamic_ncols=True)
    t_last, n_last = time.perf_counter(), 0
    while step < train_cfg.steps:
        network.train()
        batch = train_source.sample(local_batch, generator).to(device)
        with autocast:
            loss = objective(batch, noise)
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(network.parameters(), train_cfg.grad_clip)
        optimizer.step()
        lr_schedule.step()
        ema.update(network, step)
        step += 1
        n_last += len(batch) * ranks.world
        metrics.update(step=step, loss=distributed.mean(loss.item(), ranks, device))
        now = time.perf_counter()
        bar.update(1)
        if now - t_last > 2.0 or step == train_cfg.steps:
            metrics["samples_per_s"] = n_last / (now - t_last)
            t_last, n_last = now, 0
        bar.set_postfix(loss=f"{metrics['loss']:.4f}", sps=f"{metrics.get('samples_per_s', 0.0):.0f}")
        last = step == train_cfg.steps
        validating = val_source is not None and len(val_source) and (step % train_cfg.val_every == 0 or last)
        if validating and ranks.main:
            metrics.update(
                validate(
                    ema.network,
                    val_source,
                    train_cfg.val_batches,
                    train_cfg.batch_size,
                    train_cfg.seed + 1,
                    train_cfg.action_head_weight,
                    device,
                )
            )
            bar.write(json.dumps({k: round(v, 5) if isinstance(v, float) else v for k, v in metrics.items()}))
        if step % train_cfg.checkpoint_every == 0 or last:
            save()
        if log is not None:
            log(dict(metrics))
    bar.close()
    return metrics


def parse_args(argv: Sequence[str] | None = None) -> argparse.Namespace:
    """The command line of ``pcdp-train`` (``--help`` lists every option with its default)."""
    p = argparse.ArgumentParser(
        prog="pcdp-train",
        description=__doc__.split("\n\n")[0],
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    p.add_argument("--demos", required=True, help="folder of demonstration files")
    p.add_argument(
        "--preset",
        choices=["cpu", "paper"],
        default="cpu",
        help="model size (cpu: 0.3 M parameters; paper: DARE's 12.5 M)",
    )
    p.add_argument(
        "--planners",
        choices=["all", "ground_truth"],
        default="all",
        help="all: PCDP (planner-conditioned); ground_truth: the DARE baseline (unconditioned)",
    )
    p.add_argument("--out", required=True, help="checkpoint file to write (.safetensors)")
    p.add_argument("--steps", type=int, default=None, help="training steps (default: the preset's)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument(
        "--episodes",
        type=int,
        default=None,
        help="use only episodes of global index below this (a prefix of the run; default: all)",
    )
    p.add_argument(
        "--holdout-every",
        type=int,
        default=DEFAULT_HOLDOUT_EVERY,
        help="hold out one episode in N for validation (by a hash of its index)",
    )
    p.add_argument(
        "--val-files", type=int, default=2, help="files whose held-out episodes form the validation set"
    )
    p.add_argument(
        "--chunk-files", type=int, default=8, help="demonstration files in memory at a time (streaming)"
    )
    p.add_argument("--chunk-batches", type=int, default=400, help="batches drawn from each chunk")
    p.add_argument("--batch-size", type=int, default=None, help="default: the preset's")
    p.add_argument("--threads", type=int, default=None, help="torch CPU threads (default: torch's)")
    p.add_argument(
        "--compile", action="store_true", help="torch.compile the neighbour attention (~3x faster)"
    )
    p.add_argument("--fresh", action="store_true", help="ignore CKPT.state and start over")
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


@quiet_broken_pipe
def main(argv: Sequence[str] | None = None) -> int:
    """``pcdp-train``: trains (or resumes) a policy and writes the checkpoint; returns the exit status."""
    try:
        args = parse_args(argv)
        with out_lock.for_checkpoint(args.out):  # one writer per checkpoint
            return run(args)
    except BrokenPipeError:  # stdout closed: quiet_broken_pipe ends the script
        raise
    except (OSError, ValueError) as e:
        print(f"pcdp-train: {e}", file=sys.stderr)
        return 2


def run(args: argparse.Namespace) -> int:
    """``pcdp-train`` with parsed arguments (under ``torchrun``, one rank of a data-parallel run)."""
    from . import _core

    ranks = distributed.from_env()
    device = distributed.resolve_device(args.device, ranks)
    if args.threads:
        torch.set_num_threads(args.threads)
    overrides: dict[str, Any] = {"seed": args.seed}
    if args.steps is not None:
        overrides["steps"] = args.steps
    if args.batch_size is not None:
        overrides["batch_size"] = args.batch_size
    train_cfg = TrainConfig.preset(args.preset, **overrides)
    model_cfg = ModelConfig.preset(args.preset, condition_on_planner=args.planners == "all")
    planners = None if args.planners == "all" else ["ground_truth"]
    if train_cfg.batch_size % ranks.world:
        raise ValueError(f"--batch-size {train_cfg.batch_size} is not divisible by {ranks.world} ranks")
    out = Path(args.out)
    if out.is_dir():
        raise ValueError(f"--out {out}: is a directory (give the checkpoint file to write)")
    if not out.parent.is_dir():
        raise ValueError(f"--out {out}: folder {out.parent} does not exist")
    state = None if args.fresh else read_state(out)
    if out.exists() and state is None and not args.force:
        raise ValueError(f"--out {out}: exists and would be replaced by a new run; use --force")
    files = [str(f) for f in _core.demo_files(args.demos)]
    if not files:
        print(f"pcdp-train: {args.demos}: no demonstration files", file=sys.stderr)
        return 2
    if len(files) < ranks.world:
        raise ValueError(f"{args.demos}: {len(files)} demonstration files for {ranks.world} ranks")
    run = {
        "demos": str(Path(args.demos).resolve()),
        "files": len(files),
        "planners": args.planners,
        "episodes": args.episodes,
        "holdout_every": args.holdout_every,
        "val_files": args.val_files,
        "chunk_files": args.chunk_files,
        "chunk_batches": args.chunk_batches,
        "seed": args.seed,
        "batch_size": train_cfg.batch_size,
    }
    if ranks.world > 1:  # a one-process run keeps the keys it always had, so old states resume
        run["world_size"] = ranks.world
    if state is not None:
        check_run(state, run, state_path(out))
    mine = (state.get("ranks") or [state])[ranks.rank] if state is not None else {}
    position = tuple(mine.get("stream_position", (0, 0, 0)))

    def load(chunk: Sequence[str], held_out: bool = False):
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

    distributed.init(ranks, device)
    try:
        # Rank r streams every world-th file; the seed of its index stream differs by rank.
        source = StreamingSource(
            ranks.share(files), load, args.chunk_files, args.chunk_batches, args.seed + ranks.rank, position
        )
        val = load(files[: args.val_files], held_out=True) if ranks.main else None
        if ranks.main:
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
        )
    finally:
        distributed.shutdown(ranks)
    if ranks.main:
        print(json.dumps(metrics))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
