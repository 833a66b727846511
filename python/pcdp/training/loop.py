"""The training loop of the policy (the library behind ``pcdp-train``, :mod:`pcdp.cli.train`).

:func:`train` trains (or resumes) a network on any :class:`pcdp.training.sources.BatchSource`, keeps EMA
weights (:mod:`pcdp.training.optim`), validates on held-out windows and writes

- ``CKPT``: the EMA weights with config and planner vocabulary (:mod:`pcdp.checkpoint`), and
- ``CKPT.state``: everything needed to resume (:class:`pcdp.training.state.TrainState`).

Run again with the same ``out`` to resume from the last checkpoint (``fresh=True`` starts over).
A network without planner conditioning is the DARE baseline. The loop runs on synthetic data
without the native module.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import torch
from torch.nn import functional as F
from tqdm import tqdm

from ..actions import CURRENT_STEP, MAX_OFFSET, decode_actions, encode_actions
from ..checkpoint import checkpoint_bytes, load_checkpoint
from ..config import ModelConfig, TrainConfig
from ..diffusion import diffusion_loss, make_scheduler
from ..model import PolicyNetwork, planner_dropout
from ..policy import RECOMMENDED_DDIM_STEPS, Policy
from . import distributed
from .data import Batch
from .distributed import Ranks
from .optim import EMA, cosine_with_warmup
from .sources import BatchSource
from .state import TrainState, check_names, read_state, save_checkpoint_and_state, state_path

if TYPE_CHECKING:
    from diffusers.schedulers.scheduling_ddim import DDIMScheduler
    from diffusers.schedulers.scheduling_ddpm import DDPMScheduler

__all__ = ["Objective", "train", "training_loss", "validate"]


def training_loss(
    network: PolicyNetwork,
    batch: Batch,
    scheduler: DDPMScheduler | DDIMScheduler,
    generator: torch.Generator,
    dropout_rate: float,
    action_head_weight: float = 1.0,
) -> torch.Tensor:
    """The diffusion loss, plus ``action_head_weight`` times the action head's cross-entropy when
    the network has one."""
    offsets, ids = _labels(batch)
    planner = None
    if network.config.condition_on_planner:
        planner = planner_dropout(ids, dropout_rate, network.config.null_planner_id, generator)
    z = network.encode(batch, planner)
    memory = network.memory(z, planner)
    actions = encode_actions(offsets)
    loss = diffusion_loss(lambda x, t: network.predict_noise(x, t, memory), actions, scheduler, generator)
    if network.action_head is not None and action_head_weight > 0:
        logits = network.action_logits(z, planner)
        target = offsets + MAX_OFFSET  # [B, T_p, 2] class of each component
        loss = loss + action_head_weight * F.cross_entropy(logits.flatten(0, 2), target.flatten())
    return loss


def _labels(batch: Batch) -> tuple[torch.Tensor, torch.Tensor]:
    """A training batch's actions and planner ids (a ValueError for an observation batch)."""
    if batch.actions is None or batch.planner is None:
        raise ValueError("a training batch needs actions and planner ids; this one has none")
    return batch.actions, batch.planner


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
            offsets, planner = _labels(batch)
            ids = planner if network.config.condition_on_planner else torch.zeros_like(planner)
            sampled = decode_actions(policy.sample_actions(batch.observation(), ids[:, None], gen))[:, 0]
            correct += int((sampled[:, CURRENT_STEP] == offsets[:, CURRENT_STEP]).all(-1).sum())
            total += len(batch)
    return {"val_loss": float(np.mean(losses)), "val_current_action_acc": correct / max(1, total)}


class Objective(torch.nn.Module):
    """:func:`training_loss` of ``network`` as a module's forward, so that
    ``DistributedDataParallel`` can wrap it and average the gradients of every rank."""

    def __init__(
        self,
        network: PolicyNetwork,
        scheduler: DDPMScheduler | DDIMScheduler,
        dropout_rate: float,
        action_head_weight: float,
    ) -> None:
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


def _rank_state(source: BatchSource, generator: torch.Generator, noise: torch.Generator) -> dict[str, Any]:
    """What one rank must save to resume exactly: its data position and random streams."""
    state = {
        "stream_position": list(getattr(source, "position", (0, 0, 0))),
        "generator": generator.get_state(),
        "torch_rng": torch.get_rng_state(),
    }
    if noise is not generator:
        state["noise_generator"] = noise.get_state()
    return state


def _generators(seed: int, device: torch.device) -> tuple[torch.Generator, torch.Generator]:
    """One CPU stream for data and noise (rank r: seed + r); on a GPU the noise has its own there."""
    generator = torch.Generator().manual_seed(seed)
    noise = generator
    if device.type != "cpu":
        noise = torch.Generator(device).manual_seed(seed)
    return generator, noise


@dataclass
class _Parts:
    """What a run trains (the network, its EMA copy, the optimiser and LR schedule) and the
    random streams it draws batches and noise from."""

    network: PolicyNetwork
    ema: EMA
    optimizer: torch.optim.Optimizer
    lr_schedule: Any
    generator: torch.Generator
    noise: torch.Generator


def _resume(state: TrainState, rank: int, parts: _Parts) -> int:
    """Loads the saved state into the network, the EMA network, the optimiser, the LR schedule
    and this rank's generators; returns the step to go on from."""
    parts.network.load_state_dict(state.model)
    parts.ema.network.load_state_dict(state.ema)
    parts.optimizer.load_state_dict(state.optimizer)
    parts.lr_schedule.load_state_dict(state.lr_schedule)
    mine = state.rank(rank)
    parts.generator.set_state(mine["generator"])
    if parts.noise is not parts.generator and "noise_generator" in mine:
        parts.noise.set_state(mine["noise_generator"])
    torch.set_rng_state(mine["torch_rng"])
    return state.step


def _build(
    model_cfg: ModelConfig,
    train_cfg: TrainConfig,
    device: torch.device,
    ranks: Ranks,
    state: TrainState | None,
    init: str | os.PathLike | None,
) -> tuple[_Parts, int]:
    """The run's parts, new (from ``init``'s weights if given) or resumed from ``state``, and the
    step they are at."""
    torch.manual_seed(train_cfg.seed)
    network = PolicyNetwork(model_cfg).to(device)
    ema = EMA(network, train_cfg.ema_decay, train_cfg.ema_warmup_power)
    optimizer = torch.optim.AdamW(
        network.parameters(), lr=train_cfg.lr, betas=train_cfg.betas, weight_decay=train_cfg.weight_decay
    )
    lr_schedule = cosine_with_warmup(optimizer, train_cfg.warmup_steps, train_cfg.steps)
    generator, noise = _generators(train_cfg.seed + ranks.rank, device)
    parts = _Parts(network, ema, optimizer, lr_schedule, generator, noise)
    if state is not None:
        return parts, _resume(state, ranks.rank, parts)
    if init is not None:
        network.load_state_dict(load_checkpoint(init, expected=model_cfg)[0].state_dict())
        ema.network.load_state_dict(network.state_dict())
    return parts, 0


def _save(
    out: Path,
    parts: _Parts,
    step: int,
    configs: tuple[ModelConfig, TrainConfig],
    run: dict[str, Any],
    metrics: dict[str, Any],
    train_source: BatchSource,
    ranks: Ranks,
) -> None:
    """Writes the checkpoint and the training state (rank 0; every rank hands in its streams)."""
    model_cfg, train_cfg = configs
    per_rank = distributed.gather(_rank_state(train_source, parts.generator, parts.noise), ranks)
    if not ranks.main:
        return
    extra = {"step": step, "train_config": train_cfg.to_dict(), "metrics": metrics, "run": run}
    state = TrainState(
        model=parts.network.state_dict(),
        ema=parts.ema.network.state_dict(),
        optimizer=parts.optimizer.state_dict(),
        lr_schedule=parts.lr_schedule.state_dict(),
        step=step,
        model_config=model_cfg,
        train_config=train_cfg.to_dict(),
        run=run,
        ranks=per_rank,
    )
    save_checkpoint_and_state(out, checkpoint_bytes(parts.ema.network, extra=extra), state)


def _objective(
    network: PolicyNetwork, train_cfg: TrainConfig, prediction: str, ranks: Ranks, device: torch.device
) -> torch.nn.Module:
    """The training loss as a module, wrapped in DistributedDataParallel on several ranks."""
    scheduler = make_scheduler("ddpm", prediction=prediction)
    objective: torch.nn.Module = Objective(
        network, scheduler, train_cfg.planner_dropout, train_cfg.action_head_weight
    )
    if ranks.world > 1:
        from torch.nn.parallel import DistributedDataParallel

        objective = DistributedDataParallel(
            objective, device_ids=[device.index] if device.type == "cuda" else None
        )
    return objective


def _validate(
    network: PolicyNetwork, val_source: BatchSource, train_cfg: TrainConfig, device: torch.device
) -> dict[str, float]:
    """:func:`validate` with the training config's batches, batch size, seed and weights."""
    return validate(
        network,
        val_source,
        train_cfg.val_batches,
        train_cfg.batch_size,
        train_cfg.seed + 1,
        train_cfg.action_head_weight,
        device,
    )


def _update(
    loss: torch.Tensor, network: torch.nn.Module, optimizer: torch.optim.Optimizer, grad_clip: float
) -> None:
    """One optimiser step on ``loss``, its gradients clipped to norm ``grad_clip``."""
    optimizer.zero_grad(set_to_none=True)
    loss.backward()
    torch.nn.utils.clip_grad_norm_(network.parameters(), grad_clip)
    optimizer.step()


def train(
    model_cfg: ModelConfig,
    train_cfg: TrainConfig,
    train_source: BatchSource,
    out: str | os.PathLike,
    val_source: BatchSource | None = None,
    fresh: bool = False,
    progress: bool = True,
    log: Callable[[dict[str, Any]], object] | None = None,
    compile: bool = False,
    run: dict[str, Any] | None = None,
    device: torch.device | str = "cpu",
    ranks: Ranks | None = None,
    amp: str | None = None,
    init: str | os.PathLike | None = None,
) -> dict[str, Any]:
    """Train (or resume) and write ``out`` (EMA checkpoint) and ``out.state``; returns final metrics.

    ``init``: a checkpoint whose weights a new run starts from (fine-tuning; its config must be
    ``model_cfg``); a resumed run ignores it (its state holds the weights).

    ``run`` (JSON-able settings of the data stream, e.g. the demonstration folder) is saved with
    the state and must be equal to resume. A source with a ``position`` attribute (a
    :class:`pcdp.training.stream.StreamingSource`) has it saved as ``stream_position``.

    ``device`` is where the network trains (batches are moved to it); ``amp="bf16"`` runs the
    forward pass under bfloat16 autocast. With ``ranks`` of a ``torchrun`` world (see
    :mod:`pcdp.training.distributed`, process group joined), ``train_source`` is this rank's share, each
    step draws ``batch_size / world`` windows per rank and DistributedDataParallel averages the
    gradients; rank 0 alone validates and writes."""
    out = Path(out)
    check_names(out)
    run = dict(run or {})
    ranks = ranks or Ranks()
    device = torch.device(device)
    if train_cfg.batch_size % ranks.world:
        raise ValueError(f"batch size {train_cfg.batch_size} is not divisible by the {ranks.world} ranks")
    if amp not in (None, "bf16"):
        raise ValueError(f"amp must be None or 'bf16', got {amp!r}")
    local_batch = train_cfg.batch_size // ranks.world
    state = None if fresh else read_state(out)  # None without a saved state
    if state is not None:
        state.check_resumable(model_cfg, run, state_path(out))
    parts, step = _build(model_cfg, train_cfg, device, ranks, state, init)
    network = parts.network
    if compile:
        network.compile_neighbour_attention()
    objective = _objective(network, train_cfg, model_cfg.prediction, ranks, device)
    autocast = torch.autocast(device.type, dtype=torch.bfloat16, enabled=amp == "bf16")
    metrics: dict[str, Any] = {"step": step}

    bar = tqdm(total=train_cfg.steps, initial=step, disable=not (progress and ranks.main), dynamic_ncols=True)
    t_last, n_last = time.perf_counter(), 0
    while step < train_cfg.steps:
        network.train()
        batch = train_source.sample(local_batch, parts.generator).to(device)
        with autocast:
            loss = objective(batch, parts.noise)
        _update(loss, network, parts.optimizer, train_cfg.grad_clip)
        parts.lr_schedule.step()
        parts.ema.update(network, step)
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
        validating = step % train_cfg.val_every == 0 or last
        if val_source is not None and len(val_source) and validating and ranks.main:
            metrics.update(_validate(parts.ema.network, val_source, train_cfg, device))
            bar.write(json.dumps({k: round(v, 5) if isinstance(v, float) else v for k, v in metrics.items()}))
        if step % train_cfg.checkpoint_every == 0 or last:
            _save(out, parts, step, (model_cfg, train_cfg), run, metrics, train_source, ranks)
        if log is not None:
            log(dict(metrics))
    bar.close()
    return metrics
