"""DDPM training objective and samplers (REFERENCE.md B "Diffusion").

Schedulers are diffusers' ``DDPMScheduler`` / ``DDIMScheduler`` built by their constructors (never
from a hub): 100 training steps, squared-cosine betas, samples clipped to [-1, 1]. Inference uses
DDPM with 100 steps (the paper's evaluation) or DDIM with fewer steps, through
:class:`ReverseProcess` (the schedulers' step arithmetic with its coefficients computed once).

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

import math
from collections.abc import Callable

import torch

# From their modules: mypy reads diffusers' package root as its torch-less placeholders.
from diffusers.schedulers.scheduling_ddim import DDIMScheduler
from diffusers.schedulers.scheduling_ddpm import DDPMScheduler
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
    scheduler: DDPMScheduler | DDIMScheduler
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
    scheduler: DDPMScheduler | DDIMScheduler,
    generator: torch.Generator | None = None,
) -> torch.Tensor:
    """MSE of the prediction for clean actions ``[B, T, A]`` (noise, random timesteps, predict) to the
    noise or to the actions, as the scheduler's ``prediction_type`` says."""
    b = actions.shape[0]
    noise = torch.randn(actions.shape, generator=generator, device=actions.device)
    timesteps = torch.randint(
        0, scheduler.config["num_train_timesteps"], (b,), generator=generator, device=actions.device
    )
    # diffusers annotates the timesteps as the legacy torch.IntTensor; an int64 tensor is what it indexes.
    noisy = scheduler.add_noise(actions, noise, timesteps)  # type: ignore[arg-type]
    target = noise if scheduler.config["prediction_type"] == "epsilon" else actions
    return F.mse_loss(predict_noise(noisy, timesteps), target)


def _sqrt(x: torch.Tensor) -> torch.Tensor:
    """The correctly rounded square root of a float32 tensor (through float64; rounding a float64
    square root to float32 is exact rounding)."""
    return x.double().sqrt().to(x.dtype)


class ReverseProcess:
    """A scheduler's reverse process with each step's coefficients computed once.

    A step is diffusers' own arithmetic (``DDPMScheduler.step``, ``DDIMScheduler.step`` with
    ``eta = 0``): the same tensor operations in the same order on the same 0-dim coefficients,
    but for the square roots, which are correctly rounded here (:func:`_sqrt`; torch's CPU
    ``** 0.5`` is MKL's, within an ulp, and not CUDA's), so the coefficients are the same bits on
    every device and in the Rust runtime. What it saves is the per-call bookkeeping (timestep
    lookup, coefficient arithmetic, output objects): about 0.4 ms a step on this project's CPU
    machine, 40 ms of a DDPM-100 decision.
    """

    def __init__(self, scheduler: DDPMScheduler | DDIMScheduler) -> None:
        cfg = scheduler.config
        if cfg["thresholding"] or not cfg["clip_sample"] or cfg["prediction_type"] not in PREDICTIONS:
            raise ValueError("ReverseProcess supports clipped samples with epsilon or sample prediction")
        self.ddim = isinstance(scheduler, DDIMScheduler)
        if not self.ddim and cfg["variance_type"] != "fixed_small":
            raise ValueError(
                f"ReverseProcess supports DDPM's fixed_small variance, not {cfg['variance_type']}"
            )
        self.epsilon = cfg["prediction_type"] == "epsilon"
        self.clip = cfg["clip_sample_range"]
        self.steps = [self._coefficients(scheduler, t) for t in scheduler.timesteps]

    def _coefficients(self, s: DDPMScheduler | DDIMScheduler, t: torch.Tensor) -> tuple:
        """``(t, sqrt(alpha_t), sqrt(beta_t), c_orig, c_other, sigma)`` as diffusers computes them."""
        ac = s.alphas_cumprod
        alpha_t = ac[t]
        beta_t = 1 - alpha_t
        if isinstance(s, DDIMScheduler):  # self.ddim
            prev = t - s.config["num_train_timesteps"] // s.num_inference_steps
            alpha_prev = ac[prev] if prev >= 0 else s.final_alpha_cumprod
            # eta = 0: std_dev_t is 0, so the direction's coefficient is sqrt(1 - alpha_prev - 0)
            return t, _sqrt(alpha_t), _sqrt(beta_t), _sqrt(alpha_prev), _sqrt(1 - alpha_prev), None
        # diffusers annotates an int; its own DDPMScheduler.step passes the tensor timestep, as here.
        prev = s.previous_timestep(t)  # type: ignore[arg-type]
        alpha_prev = ac[prev] if prev >= 0 else s.one
        beta_prev = 1 - alpha_prev
        current_alpha = alpha_t / alpha_prev
        current_beta = 1 - current_alpha
        c_orig = (_sqrt(alpha_prev) * current_beta) / beta_t
        c_sample = _sqrt(current_alpha) * beta_prev / beta_t
        # fixed_small variance, clamped as diffusers does before its square root
        sigma = _sqrt(torch.clamp(beta_prev / beta_t * current_beta, min=1e-20)) if t > 0 else None
        return t, _sqrt(alpha_t), _sqrt(beta_t), c_orig, c_sample, sigma

    @torch.no_grad()
    def sample(
        self,
        predict: Callable[[torch.Tensor, torch.Tensor], torch.Tensor],
        shape: tuple[int, ...],
        generator: torch.Generator | None = None,
        device: torch.device | str = "cpu",
        noise: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """Run the reverse process from Gaussian noise of ``shape``; returns samples in [-1, 1].

        ``noise``: the Gaussian draws given instead (a flat float32 tensor, consumed in order:
        the initial sample, then one per DDPM step with ``t > 0``), as the Rust runtime's
        ``pcdp._core.Policy.sample_actions(noise=...)`` takes them; the parity tests give both
        the same."""
        given = iter(noise.split(math.prod(shape))) if noise is not None else None

        def randn() -> torch.Tensor:
            if given is None:
                return torch.randn(shape, generator=generator, device=device)
            draw = next(given, None)
            if draw is None or draw.numel() != math.prod(shape):
                raise ValueError(f"the given noise is too short for the draws of shape {shape}")
            return draw.reshape(shape).to(device)

        x = randn()
        for t, sqrt_alpha, sqrt_beta, c_orig, c_other, sigma in self.steps:
            out = predict(x, t.to(device))
            orig = (x - sqrt_beta * out) / sqrt_alpha if self.epsilon else out
            if self.ddim:
                eps = out if self.epsilon else (x - sqrt_alpha * orig) / sqrt_beta
                x = c_orig * orig.clamp(-self.clip, self.clip) + c_other * eps
            else:
                x = c_orig * orig.clamp(-self.clip, self.clip) + c_other * x
                if sigma is not None:
                    x = x + sigma * randn().to(out.dtype)
        return x


def sample(
    predict_noise: Callable[[torch.Tensor, torch.Tensor], torch.Tensor],
    shape: tuple[int, ...],
    scheduler: DDPMScheduler | DDIMScheduler,
    generator: torch.Generator | None = None,
    device: torch.device | str = "cpu",
) -> torch.Tensor:
    """Run ``scheduler``'s reverse process from Gaussian noise of ``shape``; returns samples in [-1, 1].
    Repeated sampling should hold a :class:`ReverseProcess` instead (its coefficients once)."""
    return ReverseProcess(scheduler).sample(predict_noise, shape, generator, device)
