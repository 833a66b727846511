"""Data-parallel training under ``torchrun``: ranks, devices and the process group.

``torchrun --nproc-per-node N -m pcdp.cli.train ...`` starts N processes with ``RANK``,
``WORLD_SIZE`` and ``LOCAL_RANK`` set; :func:`from_env` reads them (a plain ``pcdp-train`` is rank
0 of 1). Each rank trains on its own share of the demonstration files (``files[rank::world]``)
with ``batch_size / world`` windows per step; gradients are averaged by
``torch.nn.parallel.DistributedDataParallel`` (gloo on the CPU, nccl on CUDA), so a step sees the
global batch. Rank 0 alone validates and writes the checkpoint and the training state, which holds
every rank's data position and random streams, so a resumed run with the same world size continues
exactly.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any

import torch
import torch.distributed as dist


@dataclass(frozen=True)
class Ranks:
    """This process's place in a data-parallel run."""

    #: Global rank (0 is the main process: it validates and writes).
    rank: int = 0
    #: Number of processes.
    world: int = 1
    #: Rank on this machine (the CUDA device index).
    local_rank: int = 0

    @property
    def main(self) -> bool:
        """Whether this is rank 0."""
        return self.rank == 0

    def share(self, items: list) -> list:
        """This rank's share of ``items`` (every ``world``-th, from ``rank``)."""
        return list(items)[self.rank :: self.world]


def from_env() -> Ranks:
    """The ranks ``torchrun`` set in the environment (rank 0 of 1 without it)."""
    try:
        ranks = Ranks(
            rank=int(os.environ.get("RANK", 0)),
            world=int(os.environ.get("WORLD_SIZE", 1)),
            local_rank=int(os.environ.get("LOCAL_RANK", 0)),
        )
    except ValueError as e:
        raise ValueError(f"RANK, WORLD_SIZE and LOCAL_RANK must be integers: {e}") from e
    if ranks.world < 1 or not 0 <= ranks.rank < ranks.world:
        raise ValueError(f"bad torchrun ranks: RANK={ranks.rank}, WORLD_SIZE={ranks.world}")
    return ranks


def resolve_device(name: str, ranks: Ranks) -> torch.device:
    """``cpu``, ``cuda`` (this rank's GPU; an error without one) or ``auto`` (CUDA when present)."""
    if name == "auto":
        name = "cuda" if torch.cuda.is_available() else "cpu"
    if name == "cpu":
        return torch.device("cpu")
    if name == "cuda":
        if not torch.cuda.is_available():
            raise ValueError("--device cuda: no CUDA device is available (torch.cuda.is_available())")
        if ranks.local_rank >= torch.cuda.device_count():
            raise ValueError(
                f"--device cuda: LOCAL_RANK {ranks.local_rank} but only {torch.cuda.device_count()} GPUs"
            )
        torch.cuda.set_device(ranks.local_rank)
        return torch.device("cuda", ranks.local_rank)
    raise ValueError(f"--device must be cpu, cuda or auto, got {name!r}")


def init(ranks: Ranks, device: torch.device) -> None:
    """Joins the process group of a multi-process run (nothing for one process)."""
    if ranks.world > 1 and not dist.is_initialized():
        dist.init_process_group("nccl" if device.type == "cuda" else "gloo")


def shutdown(ranks: Ranks) -> None:
    """Leaves the process group."""
    if ranks.world > 1 and dist.is_initialized():
        dist.destroy_process_group()


def gather(obj: Any, ranks: Ranks) -> list[Any]:
    """Every rank's ``obj`` in rank order (collective: every rank must call it)."""
    if ranks.world == 1:
        return [obj]
    out: list[Any] = [None] * ranks.world
    dist.all_gather_object(out, obj)
    return out


def mean(value: float, ranks: Ranks, device: torch.device) -> float:
    """The mean of ``value`` over the ranks (collective)."""
    if ranks.world == 1:
        return value
    t = torch.tensor([value], dtype=torch.float64, device=device)
    dist.all_reduce(t)
    return float(t.item()) / ranks.world
