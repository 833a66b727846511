"""DDPM training objective and samplers (REFERENCE.md B "Diffusion").

Schedulers are diffusers' ``DDPMScheduler`` / ``DDIMScheduler`` built by their constructors (never
from a hub): 100 training steps, squared-cosine betas, epsilon prediction, samples clipped to
[-1, 1]. Inference uses DDPM with 100 steps (the paper's evaluation) or DDIM with fewer steps.

Example::

    >>> s = make_scheduler("ddim", steps=10)
    >>> len(s.timesteps)
    10
"""

from __future__ import annotations

from collections.abc import Callable

import torch
from diffusers import DDIMScheduler, DDPMScheduler
from torch.nn import functional as F

NUM_TRAIN_TIMESTEPS = 100
_COMMON = dict(
    num_train_timesteps=NUM_TRAIN_TIMESTEPS,
    beta_schedule="squaredcos_cap_v2",
    prediction_type="epsilon",
    clip_sample=True,
    clip_sample_range=1.0,
)


def make_scheduler(method: str = "ddpm", steps: int = NUM_TRAIN_TIMESTEPS) -> DDPMScheduler | DDIMScheduler:
    """A scheduler with ``steps`` inference steps set; ``method`` is ``"ddpm"`` or ``"ddim"``."""
    if not 1 <= steps <= NUM_TRAIN_TIMESTEPS:
        raise ValueError(f"inference steps must be in 1..={NUM_TRAIN_TIMESTEPS}, got {steps!r}")
    if method == "ddpm":
        scheduler = DDPMScheduler(**_COMMON, variance_type="fixed_small")
    elif method == "ddim":
        scheduler = DDIMScheduler(**_COMMON, set_alpha_to_one=True, steps_offset=0)
    else:
        raise ValueError(f"unknown sampler {method!r}; expected 'ddpm' or 'ddim'")
    scheduler.set_timesteps(steps)
    return scheduler


def diffusion_loss(
    predict_noise: Callable[[torch.Tensor, torch.Tensor], torch.Tensor],
    actions: torch.Tensor,
    scheduler: DDPMScheduler,
    generator: torch.Generator | None = None,
) -> torch.Tensor:
    """Epsilon-prediction MSE for clean actions ``[B, T, A]``: noise, random timesteps, predict."""
    b = actions.shape[0]
    noise = torch.randn(actions.shape, generator=generator, device=actions.device)
    timesteps = torch.randint(
        0, scheduler.config.num_train_timesteps, (b,), generator=generator, device=actions.device
    )
    noisy = scheduler.add_noise(actions, noise, timesteps)
    return F.mse_loss(predict_noise(noisy, timesteps), noise)


@torch.no_grad()
def sample(
    predict_noise: Callable[[torch.Tensor, torch.Tensor], torch.Tensor],
    shape: tuple[int, ...],
    scheduler: DDPMScheduler | DDIMScheduler,
    generator: torch.Generator | None = None,
    device: torch.device | str = "cpu",
) -> torch.Tensor:
    """Run the reverse process from Gaussian noise of ``shape``; returns samples in [-1, 1]."""
    x = torch.randn(shape, generator=generator, device=device)
    for t in scheduler.timesteps:
        eps = predict_noise(x, t.to(device))
        if isinstance(scheduler, DDIMScheduler):
            x = scheduler.step(eps, t, x, eta=0.0, generator=generator).prev_sample
        else:
            x = scheduler.step(eps, t, x, generator=generator).prev_sample
    return x
