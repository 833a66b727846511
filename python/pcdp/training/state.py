"""The training state beside a checkpoint (``CKPT.state``): everything a run needs to resume.

Raw weights, EMA weights, optimiser, LR schedule, step, the configs, the run configuration (the
settings that shape the data stream: demonstration folder, episode prefix, validation hold-out,
seed, batch size) and, per rank, the data-stream position and random-generator states. It is
written with ``torch.save`` of tensors and plain containers only (loaded with
``weights_only=True``), to a temporary name then renamed, so a kill never leaves a partial file;
a run writes it and its checkpoint together (:func:`save_checkpoint_and_state`).

The layout on disk: ``model``, ``ema``, ``optimizer``, ``lr_schedule``, ``step``,
``model_config`` / ``train_config`` / ``run`` (JSON strings), rank 0's ``stream_position``,
``generator``, ``torch_rng`` (and ``noise_generator`` when the noise has its own generator) at the
top level, and ``ranks`` (every rank's) when more than one rank trained.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, BinaryIO

import torch

from ..atomic import replacing
from ..config import ModelConfig

#: The per-rank entries of a state.
RANK_KEYS = ("stream_position", "generator", "torch_rng", "noise_generator")

#: Run keys that states written before them lack; such a state resumes without their check.
LATER_RUN_KEYS = ("files_fingerprint",)


def files_fingerprint(files: Sequence[str | os.PathLike]) -> str:
    """A hex SHA-256 over the demonstration files' names and byte sizes, in order.

    A rebuilt folder whose files are cut or compressed differently changes it, so a resume
    (whose stream position counts files and windows) cannot silently read other data."""
    digest = hashlib.sha256()
    for f in files:
        path = Path(f)
        digest.update(f"{path.name}\0{path.stat().st_size}\n".encode())
    return digest.hexdigest()


def state_path(out: str | os.PathLike) -> Path:
    """The training-state file beside the checkpoint ``out`` (``CKPT.state``)."""
    out = Path(out)
    return out.with_name(out.name + ".state")


@dataclass
class TrainState:
    """One saved training state (see the module docstring for what each field holds)."""

    model: dict[str, torch.Tensor]
    ema: dict[str, torch.Tensor]
    optimizer: dict[str, Any]
    lr_schedule: dict[str, Any]
    step: int
    model_config: ModelConfig
    train_config: dict[str, Any]
    run: dict[str, Any]
    #: Per rank: ``stream_position``, ``generator``, ``torch_rng`` (``noise_generator``).
    ranks: list[dict[str, Any]] = field(default_factory=list)

    def rank(self, r: int) -> dict[str, Any]:
        """Rank ``r``'s data position and random streams."""
        return self.ranks[r] if len(self.ranks) > 1 else self.ranks[0]

    def save(self, path: str | os.PathLike) -> None:
        """Writes the state to ``path`` atomically (temporary file, then rename)."""
        with replacing(path) as (f,):
            self.write(f)

    def write(self, f: BinaryIO) -> None:
        """Writes the state into the open binary file ``f``."""
        state = {
            "model": self.model,
            "ema": self.ema,
            "optimizer": self.optimizer,
            "lr_schedule": self.lr_schedule,
            **self.ranks[0],
            "step": self.step,
            "model_config": json.dumps(self.model_config.to_dict()),
            "train_config": json.dumps(self.train_config),
            "run": json.dumps(self.run),
        }
        if len(self.ranks) > 1:
            state["ranks"] = self.ranks
        torch.save(state, f)

    @classmethod
    def load(cls, path: str | os.PathLike) -> TrainState:
        """Reads a state written by :meth:`save`; an unreadable file is a ``ValueError`` naming it."""
        path = Path(path)
        try:
            raw = torch.load(path, weights_only=True)
            ranks = raw.get("ranks") or [{k: raw[k] for k in RANK_KEYS if k in raw}]
            return cls(
                model=raw["model"],
                ema=raw["ema"],
                optimizer=raw["optimizer"],
                lr_schedule=raw["lr_schedule"],
                step=int(raw["step"]),
                model_config=ModelConfig.from_dict(json.loads(raw["model_config"])),
                train_config=json.loads(raw.get("train_config", "{}")),
                run=json.loads(raw.get("run", "{}")),
                ranks=list(ranks),
            )
        except FileNotFoundError:
            raise
        except Exception as e:
            raise ValueError(f"{path}: not a readable training state ({e}); use --fresh to start over") from e

    def check_resumable(
        self, model_config: ModelConfig, run: dict[str, Any], path: str | os.PathLike
    ) -> None:
        """Errors (naming ``path`` and ``--fresh``) unless this state's model config and run
        configuration equal the ones given (keys of :data:`LATER_RUN_KEYS` only where the state
        has them)."""
        if self.model_config != model_config:
            diffs = ", ".join(
                f"{k}: {a!r} vs {b!r}" for k, (a, b) in self.model_config.differences(model_config).items()
            )
            raise ValueError(f"{path}: cannot resume, model config differs ({diffs}); use --fresh")
        keys = sorted({*self.run, *run} - {k for k in LATER_RUN_KEYS if k not in self.run})
        run_diffs = {k: (self.run.get(k), run.get(k)) for k in keys if self.run.get(k) != run.get(k)}
        if run_diffs:
            text = ", ".join(
                f"{k}: the demonstration files' names or sizes changed since this state"
                if k == "files_fingerprint"
                else f"{k}: {a!r} vs {b!r}"
                for k, (a, b) in run_diffs.items()
            )
            raise ValueError(f"{path}: cannot resume, the run differs ({text}); use --fresh")


def save_checkpoint_and_state(out: str | os.PathLike, checkpoint: bytes, state: TrainState) -> None:
    """Writes checkpoint ``out`` (its file's bytes) and its state ``CKPT.state`` together: both
    to temporary files, then renamed, the state first (a state without its checkpoint resumes; a
    checkpoint without its state would be a finished model). A failed write (disk full) leaves
    the previous pair as it was and no temporary file."""
    with replacing(state_path(out), out) as (state_file, checkpoint_file):
        state.write(state_file)
        checkpoint_file.write(checkpoint)


def check_names(out: str | os.PathLike) -> None:
    """A ``ValueError`` unless the folder of checkpoint ``out`` takes the names of the files a
    run writes (``CKPT``, ``CKPT.state``), so that a too long name fails before training."""
    out = Path(out)
    try:
        limit = os.pathconf(out.parent if str(out.parent) else ".", "PC_NAME_MAX")
    except (OSError, ValueError):
        limit = 255
    name = state_path(out).name
    if len(os.fsencode(name)) > limit:
        raise ValueError(
            f"{out}: the training state's file name {name!r} is longer than the {limit} bytes "
            "its folder allows; use a shorter checkpoint name"
        )


def read_state(out: str | os.PathLike) -> TrainState | None:
    """The training state saved beside checkpoint ``out`` (None when there is none)."""
    path = state_path(out)
    return TrainState.load(path) if path.exists() else None
