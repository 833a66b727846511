"""Optimisation helpers of training: EMA weights and the learning-rate schedule."""

from __future__ import annotations

import copy
import math

import torch

from ..model import PolicyNetwork


class EMA:
    """Exponential moving average of weights with warm-up (decay ``1 - (1 + step) ** -power``).

    >>> from pcdp.config import ModelConfig
    >>> ema = EMA(PolicyNetwork(ModelConfig.preset("cpu")), max_decay=0.999, power=0.75)
    >>> ema.decay(0), round(ema.decay(100), 3), ema.decay(10**9)
    (0.0, 0.969, 0.999)
    """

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
        for eb, b in zip(self.network.buffers(), network.buffers(), strict=True):
            eb.copy_(b)


def cosine_with_warmup(
    optimizer: torch.optim.Optimizer, warmup: int, total: int
) -> torch.optim.lr_scheduler.LambdaLR:
    """A LambdaLR: linear warm-up over ``warmup`` steps, then cosine decay to 0 at ``total``.

    >>> opt = torch.optim.SGD([torch.nn.Parameter(torch.zeros(1))], lr=1.0)
    >>> schedule = cosine_with_warmup(opt, warmup=2, total=4)
    >>> rates = []
    >>> for _ in range(4):
    ...     rates.append(round(opt.param_groups[0]["lr"], 3))
    ...     opt.step()
    ...     schedule.step()
    >>> rates
    [0.5, 1.0, 1.0, 0.5]
    """

    def factor(step: int) -> float:
        if step < warmup:
            return (step + 1) / max(1, warmup)
        progress = (step - warmup) / max(1, total - warmup)
        return 0.5 * (1.0 + math.cos(math.pi * min(1.0, progress)))

    return torch.optim.lr_scheduler.LambdaLR(optimizer, factor)
