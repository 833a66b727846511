"""Noise-prediction network: DARE's causal transformer decoder over the 8 action tokens.

After Diffusion Policy's ``TransformerForDiffusion`` (which DARE uses): the noisy actions are
embedded with learned positions and decoded by a pre-LN ``nn.TransformerDecoder`` with a causal
self-attention mask. Its memory is a short sequence of condition tokens,
``[diffusion-time embedding, z_{t-1}, z_t]`` plus, for PCDP, ``[planner embedding]``, each with a
learned position, passed through a token-wise MLP. Every action token sees every memory token (the
planner token must reach the current action at index 1; Diffusion Policy's memory mask would hide a
fourth token from the first two actions).

The memory is token-wise, so everything but the time token is computed once per observation
(:meth:`Denoiser.static_memory`) and reused at every denoising step. Sampling goes further
(:meth:`Denoiser.cache` and :meth:`Denoiser.forward_cached`): the cross-attention keys and values
of those static rows are projected once per decision, and the time token, the same for every
row of a denoising step, once per step; the layers' arithmetic is written out with plain
products, which on CPU for 8 action tokens costs a fraction of ``nn.TransformerDecoder``'s
dispatch. Both paths compute the same function (tests/python/test_policy.py compares them).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from torch import nn
from torch.nn import functional as F


class SinusoidalTimeEmbedding(nn.Module):
    freqs: torch.Tensor  # a buffer (register_buffer), not saved

    def __init__(self, dim: int) -> None:
        super().__init__()
        half = dim // 2
        # In float64, rounded (as the sines below): the same bits in every implementation.
        step = -math.log(10000.0) / max(half - 1, 1)
        freqs = torch.exp(torch.arange(half, dtype=torch.float64) * step).float()
        self.register_buffer("freqs", freqs, persistent=False)

    def forward(self, timesteps: torch.Tensor) -> torch.Tensor:
        """Sinusoidal features [B, dim] of timesteps [B] (the sines in float64, rounded: the same
        bits in every implementation)."""
        args = timesteps.float()[:, None] * self.freqs[None]
        wide = args.double()
        return torch.cat([wide.sin(), wide.cos()], dim=-1).to(args.dtype)


@dataclass
class MemoryCache:
    """Per decoder layer, the cross-attention keys and values of the static memory rows,
    ``[B, H, S-1, hd]`` each (see :meth:`Denoiser.cache`)."""

    keys: list[torch.Tensor]
    values: list[torch.Tensor]


def _split_heads(x: torch.Tensor, heads: int) -> torch.Tensor:
    """[B, L, D] -> [B, H, L, D / H]."""
    b, length, d = x.shape
    return x.view(b, length, heads, d // heads).transpose(1, 2)


def _merge_heads(x: torch.Tensor) -> torch.Tensor:
    """[B, H, L, hd] -> [B, L, H * hd]."""
    b, h, length, hd = x.shape
    return x.transpose(1, 2).reshape(b, length, h * hd)


def _softmax_keys(scores: torch.Tensor) -> torch.Tensor:
    """Softmax over the last dimension (a handful of keys), computed with that dimension leading:
    CPU softmax over a short innermost dimension costs several times more per element."""
    moved = scores.movedim(-1, 0).contiguous()
    return moved.softmax(0).movedim(0, -1)


class Denoiser(nn.Module):
    """``(noisy actions [B, T, A], timesteps [B], static memory [B, S-1, D]) -> noise [B, T, A]``."""

    causal_mask: torch.Tensor  # a buffer (register_buffer), not saved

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
        """The prediction [B, T, A] for noisy actions [B, T, A] at ``timesteps`` [B] (or one shared) with
        the static memory [B, S-1, D]."""
        b = sample.shape[0]
        if timesteps.ndim == 0:
            timesteps = timesteps.expand(b)
        t_tok = self.cond_encoder(self.drop(self.time_emb(timesteps)[:, None] + self.cond_pos_emb[:, :1]))
        memory = torch.cat([t_tok.to(memory.dtype), memory], dim=1)
        x = self.drop(self.input_emb(sample) + self.pos_emb[:, : sample.shape[1]])
        t = sample.shape[1]
        x = self.decoder(x, memory, tgt_mask=self.causal_mask[:t, :t], tgt_is_causal=True)
        return self.head(self.ln_f(x))

    def cache(self, memory: torch.Tensor) -> MemoryCache:
        """Static memory rows [B, S-1, D] -> their cross-attention keys and values per layer."""
        keys, values = [], []
        for layer in self.decoder.layers:
            attn = layer.multihead_attn
            d = attn.embed_dim
            w, b = attn.in_proj_weight, attn.in_proj_bias
            keys.append(_split_heads(F.linear(memory, w[d : 2 * d], b[d : 2 * d]), attn.num_heads))
            values.append(_split_heads(F.linear(memory, w[2 * d :], b[2 * d :]), attn.num_heads))
        return MemoryCache(keys, values)

    def forward_cached(
        self, sample: torch.Tensor, timestep: torch.Tensor, cache: MemoryCache
    ) -> torch.Tensor:
        """:meth:`forward` at inference (no dropout) for one timestep shared by every row, with the
        static memory given as its :meth:`cache`."""
        t = sample.shape[1]
        t_tok = self.cond_encoder(self.time_emb(timestep.reshape(1)) + self.cond_pos_emb[0, :1])  # [1, D]
        x = self.input_emb(sample) + self.pos_emb[:, :t]
        mask = self.causal_mask[:t, :t]
        for layer, k_static, v_static in zip(self.decoder.layers, cache.keys, cache.values, strict=True):
            sa, ca = layer.self_attn, layer.multihead_attn
            heads, d = sa.num_heads, sa.embed_dim
            scale = (d // heads) ** -0.5
            # causal self-attention
            q, k, v = F.linear(layer.norm1(x), sa.in_proj_weight, sa.in_proj_bias).chunk(3, dim=-1)
            q, k, v = (_split_heads(y, heads) for y in (q, k, v))
            att = torch.baddbmm(mask, (q * scale).flatten(0, 1), k.flatten(0, 1).transpose(1, 2))
            y = torch.bmm(_softmax_keys(att), v.flatten(0, 1)).view_as(q)
            x = x + sa.out_proj(_merge_heads(y))
            # cross-attention over [time token, static rows]
            w, b = ca.in_proj_weight, ca.in_proj_bias
            q = _split_heads(F.linear(layer.norm2(x), w[:d], b[:d]), heads) * scale  # [B, H, T, hd]
            k_time = F.linear(t_tok, w[d : 2 * d], b[d : 2 * d]).view(1, heads, 1, d // heads)
            v_time = F.linear(t_tok, w[2 * d :], b[2 * d :]).view(1, heads, 1, d // heads)
            scores = torch.cat([(q * k_time).sum(-1, keepdim=True), q @ k_static.transpose(-1, -2)], -1)
            att = _softmax_keys(scores)
            y = att[..., :1] * v_time + att[..., 1:] @ v_static
            x = x + ca.out_proj(_merge_heads(y))
            # feed-forward
            x = x + layer.linear2(F.gelu(layer.linear1(layer.norm3(x))))
        return self.head(self.ln_f(x))
