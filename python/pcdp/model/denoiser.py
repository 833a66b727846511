"""Noise-prediction network: DARE's causal transformer decoder over the 8 action tokens.

After Diffusion Policy's ``TransformerForDiffusion`` (which DARE uses): the noisy actions are
embedded with learned positions and decoded by a pre-LN ``nn.TransformerDecoder`` with a causal
self-attention mask. Its memory is a short sequence of condition tokens,
``[diffusion-time embedding, z_{t-1}, z_t]`` plus, for PCDP, ``[planner embedding]``, each with a
learned position, passed through a token-wise MLP. Every action token sees every memory token (the
planner token must reach the current action at index 1; Diffusion Policy's memory mask would hide a
fourth token from the first two actions).

The memory is token-wise, so everything but the time token is computed once per observation
(:meth:`Denoiser.static_memory`) and reused at every denoising step.
"""

from __future__ import annotations

import math

import torch
from torch import nn


class SinusoidalTimeEmbedding(nn.Module):
    def __init__(self, dim: int) -> None:
        super().__init__()
        half = dim // 2
        freqs = torch.exp(torch.arange(half, dtype=torch.float32) * (-math.log(10000.0) / max(half - 1, 1)))
        self.register_buffer("freqs", freqs, persistent=False)

    def forward(self, timesteps: torch.Tensor) -> torch.Tensor:
        args = timesteps.float()[:, None] * self.freqs[None]
        return torch.cat([args.sin(), args.cos()], dim=-1)


class Denoiser(nn.Module):
    """``(noisy actions [B, T, A], timesteps [B], static memory [B, S-1, D]) -> noise [B, T, A]``."""

    def __init__(
        self,
        action_dim: int,
        horizon: int,
        dim: int,
        layers: int,
        heads: int,
        ff: int,
        dropout: float,
        cond_tokens: int,
    ) -> None:
        super().__init__()
        self.horizon = horizon
        self.cond_tokens = cond_tokens  # including the time token
        self.input_emb = nn.Linear(action_dim, dim)
        self.pos_emb = nn.Parameter(torch.zeros(1, horizon, dim))
        self.time_emb = SinusoidalTimeEmbedding(dim)
        self.cond_pos_emb = nn.Parameter(torch.zeros(1, cond_tokens, dim))
        self.cond_encoder = nn.Sequential(nn.Linear(dim, 4 * dim), nn.Mish(), nn.Linear(4 * dim, dim))
        self.drop = nn.Dropout(dropout)
        layer = nn.TransformerDecoderLayer(
            dim, heads, ff, dropout, activation="gelu", batch_first=True, norm_first=True
        )
        self.decoder = nn.TransformerDecoder(layer, layers)
        causal = torch.triu(torch.full((horizon, horizon), float("-inf")), diagonal=1)
        self.register_buffer("causal_mask", causal, persistent=False)
        self.ln_f = nn.LayerNorm(dim)
        self.head = nn.Linear(dim, action_dim)
        nn.init.normal_(self.pos_emb, std=0.02)
        nn.init.normal_(self.cond_pos_emb, std=0.02)

    def static_memory(self, cond: torch.Tensor) -> torch.Tensor:
        """Condition tokens [B, S-1, D] (frame latents, planner) -> their memory rows."""
        if cond.shape[1] != self.cond_tokens - 1:
            raise ValueError(f"expected {self.cond_tokens - 1} condition tokens, got {cond.shape[1]}")
        return self.cond_encoder(self.drop(cond + self.cond_pos_emb[:, 1:]))

    def forward(self, sample: torch.Tensor, timesteps: torch.Tensor, memory: torch.Tensor) -> torch.Tensor:
        b = sample.shape[0]
        if timesteps.ndim == 0:
            timesteps = timesteps.expand(b)
        t_tok = self.cond_encoder(self.drop(self.time_emb(timesteps)[:, None] + self.cond_pos_emb[:, :1]))
        memory = torch.cat([t_tok.to(memory.dtype), memory], dim=1)
        x = self.drop(self.input_emb(sample) + self.pos_emb[:, : sample.shape[1]])
        t = sample.shape[1]
        x = self.decoder(x, memory, tgt_mask=self.causal_mask[:t, :t], tgt_is_causal=True)
        return self.head(self.ln_f(x))
