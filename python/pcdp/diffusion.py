"""DDPM training objective and samplers (REFERENCE.md B "Diffusion").

Schedulers are diffusers' ``DDPMScheduler`` / ``DDIMScheduler`` built by their constructors (never
from a hub): 100 training steps, squared-cosine betas, samples clipped to [-1, 1]. Inference uses
DDPM with 100 steps (the paper's evaluation) or DDIM with fewer steps.

The network predicts the noise (``"epsilon"``, DARE's and the paper's choice) or the clean actions
(``"sample"``, the ``cpu`` preset's): the loss is the MSE to that target either way. At high noise
levels an epsilon model must get the noise right to a small fraction of the action's weight
before its implied clean actions mean anything, which a small model trained for an hour does not
(see :class:`pcdp.config.ModelConfig`); a sample model predicts the actions themselves.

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

from .config import PREDICTIONS

NUM_TRAIN_TIMESTEPS = 100
_COMMON = dict(
    num_train_timesteps=NUM_TRAIN_TIMESTEPS,
    beta_schedule="squaredcos_cap_v2",
    clip_sample=True,
    clip_sample_range=1.0,
)


def make_scheduler(
    method: str = "ddpm", steps: int = NUM_TRAIN_TIMESTEPS, prediction: str = "epsilon"
) -> DDPMScheduler | DDIMScheduler:
    """A scheduler with ``steps`` inference steps set; ``method`` is ``"ddpm"`` or ``"ddim"``,
    ``prediction`` what the network predicts (``"epsilon"`` or ``"sample"``)."""
    if not 1 <= steps <= NUM_TRAIN_TIMESTEPS:
        raise ValueError(f"inference steps must be in 1..={NUM_TRAIN_TIMESTEPS}, got {steps!r}")
    if prediction not in PREDICTIONS:
        raise ValueError(f"prediction must be one of {list(PREDICTIONS)}, got {prediction!r}")
    common = dict(_COMMON, prediction_type=prediction)
    if method == "ddpm":
        scheduler = DDPMScheduler(**common, variance_type="fixed_small")
    elif method == "ddim":
        scheduler = DDIMScheduler(**common, set_alpha_to_one=True, steps_offset=0)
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
    """MSE of the prediction for clean actions ``[B, T, A]`` (noise, random timesteps, predict) to the
    noise or to the actions, as the scheduler's ``prediction_type`` says."""
    b = actions.shape[0]
    noise = torch.randn(actions.shape, generator=generator, device=actions.device)
    timesteps = torch.randint(
        0, scheduler.config.num_train_timesteps, (b,), generator=generator, device=actions.device
    )
    noisy = scheduler.add_noise(actions, noise, timesteps)
    target = noise if scheduler.config.prediction_type == "epsilon" else actions
    return F.mse_loss(predict_noise(noisy, timesteps), target)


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
        out = predict_noise(x, t.to(device))
        if isinstance(scheduler, DDIMScheduler):
            x = scheduler.step(out, t, x, eta=0.0, generator=generator).prev_sample
        else:
            x = scheduler.step(out, t, x, generator=generator).prev_sample
    return x
