"""Planner conditioning: a learned embedding per planner class plus a null (planner-agnostic) id.

The one-hot planner label projected by a linear map is exactly a row lookup, so the condition is an
``nn.Embedding`` with ``num_planners + 1`` rows; the last row is the null condition. Planner dropout
(as in classifier-free guidance, REFERENCE.md A) replaces a label by the null id with probability
``rate`` during training, drawn from an explicit, seeded generator.

Example::

    >>> import torch
    >>> labels = torch.zeros(10_000, dtype=torch.long)
    >>> g = torch.Generator().manual_seed(0)
    >>> dropped = planner_dropout(labels, rate=0.25, null_id=8, generator=g)
    >>> 0.23 < (dropped == 8).float().mean().item() < 0.27
    True
"""

from __future__ import annotations

import torch
from torch import nn


def planner_dropout(
    planner: torch.Tensor, rate: float, null_id: int, generator: torch.Generator | None = None
) -> torch.Tensor:
    """``planner`` with each label replaced by ``null_id`` with probability ``rate``."""
    if not 0.0 <= rate <= 1.0:
        raise ValueError(f"planner dropout rate must be in [0, 1], got {rate!r}")
    if rate == 0.0:
        return planner
    drop = torch.rand(planner.shape, generator=generator, device=planner.device) < rate
    return torch.where(drop, torch.full_like(planner, null_id), planner)


class PlannerEmbedding(nn.Module):
    """Planner id [B] (0..num_planners, the last being null) -> embedding [B, dim]."""

    def __init__(self, num_planners: int, dim: int) -> None:
        super().__init__()
        self.num_planners = num_planners
        self.embedding = nn.Embedding(num_planners + 1, dim)
        nn.init.normal_(self.embedding.weight, std=0.02)

    @property
    def null_id(self) -> int:
        """The id of the null (planner-agnostic) condition."""
        return self.num_planners

    def forward(self, planner: torch.Tensor) -> torch.Tensor:
        """Embeddings [B, dim] of ids [B] (0..=num_planners)."""
        if planner.numel() and (int(planner.min()) < 0 or int(planner.max()) > self.num_planners):
            raise ValueError(
                f"planner ids must be in 0..={self.num_planners} (null = {self.null_id}), got range "
                f"{int(planner.min())}..={int(planner.max())}"
            )
        return self.embedding(planner)
