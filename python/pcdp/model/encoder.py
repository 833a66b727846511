"""Graph encoder: neighbour attention over the lattice graph, then one latent per frame.

Each node attends only to its graph neighbours (at most 25, self included). Keys and values are
*gathered* per node from the ``neighbours`` index tensor, so the cost is ``N x 25`` per layer and
graph rather than the ``N x N`` of dense masked attention. A final cross-attention from the current
node's embedding over all real nodes gives the frame latent ``z`` (DARE's encoder, REFERENCE.md B).

Padding nodes never influence real nodes: they are never anyone's neighbour (``-1``), neighbour
slots that point at a padding node are masked as well, and the cross-attention masks them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from torch import nn
from torch.nn import functional as F

from ..actions import FEATURE_SCALE_M


class NeighbourAttention(nn.Module):
    """Multi-head attention of each node over its gathered neighbours."""

    def __init__(self, dim: int, heads: int) -> None:
        super().__init__()
        self.heads = heads
        self.head_dim = dim // heads
        self.query = nn.Linear(dim, dim)
        self.key = nn.Linear(dim, dim)
        self.value = nn.Linear(dim, dim)
        self.out = nn.Linear(dim, dim)

    def forward(self, x: torch.Tensor, index: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
        """``x`` [R, D] packed nodes; ``index`` [R, K] rows of x (>= 0); ``valid`` [R, K]."""
        r, d = x.shape
        k_nb = index.shape[-1]
        h, hd = self.heads, self.head_dim
        flat = index.reshape(-1)
        # Contiguous row gathers of the neighbours' keys and values, [R, K, H, hd]; elementwise
        # products beat R tiny batched matmuls (and their layout copies) on CPU.
        k = self.key(x).index_select(0, flat).view(r, k_nb, h, hd)
        v = self.value(x).index_select(0, flat).view(r, k_nb, h, hd)
        q = self.query(x).view(r, 1, h, hd) * hd**-0.5
        scores = (q * k).sum(-1).masked_fill(~valid[..., None], float("-inf"))  # [R, K, H]
        y = (scores.softmax(dim=1)[..., None] * v).sum(1)  # [R, H, hd]
        return self.out(y.reshape(r, d))


class NeighbourMean(nn.Module):
    """Message passing: a node's own projection plus the mean of its neighbours' projections.

    The mean is one product with a constant sparse matrix (rows: nodes, one entry ``1 / degree``
    per graph neighbour), whose backward is cheap on CPU; learned per-edge weights (attention)
    through ``torch.sparse`` are not.
    """

    def __init__(self, dim: int) -> None:
        super().__init__()
        self.own = nn.Linear(dim, dim)
        self.neighbour = nn.Linear(dim, dim, bias=False)

    def forward(self, x: torch.Tensor, mean: torch.Tensor) -> torch.Tensor:
        """``x`` [R, D] packed nodes; ``mean`` sparse [R, R] neighbour-mean matrix (built in float32;
        cast to ``x``'s precision, so a float64 copy of the network runs too)."""
        return self.own(x) + torch.sparse.mm(mean.to(x.dtype), self.neighbour(x))


class EncoderLayer(nn.Module):
    """Pre-LayerNorm block: neighbour mixing (attention or mean), then a feed-forward network."""

    def __init__(self, dim: int, heads: int, ff: int, dropout: float, mixing: str = "attention") -> None:
        super().__init__()
        self.norm1 = nn.LayerNorm(dim)
        self.attn = NeighbourAttention(dim, heads) if mixing == "attention" else NeighbourMean(dim)
        self.norm2 = nn.LayerNorm(dim)
        self.ff = nn.Sequential(nn.Linear(dim, ff), nn.GELU(), nn.Dropout(dropout), nn.Linear(ff, dim))
        self.drop = nn.Dropout(dropout)

    def forward(self, x: torch.Tensor, graph: tuple[torch.Tensor, ...]) -> torch.Tensor:
        """One block over packed nodes [R, D] and the graph (attention index and mask, or the mean matrix)."""
        x = x + self.drop(self.attn(self.norm1(x), *graph))
        return x + self.drop(self.ff(self.norm2(x)))


@dataclass
class EncodedNodes:
    """Node states of a batch of frames, before pooling: what :meth:`GraphEncoder.pool` reads."""

    nodes: torch.Tensor  # [B, T, N, D]
    padding: torch.Tensor  # [B, T, N], true for padding nodes
    current: torch.Tensor  # [B, T, D], the state of each frame's current node

    def repeat_interleave(self, k: int) -> EncodedNodes:
        """Each row repeated ``k`` times (to pool it under ``k`` planner ids)."""
        rows = (self.nodes, self.padding, self.current)
        return EncodedNodes(*(v.repeat_interleave(k, dim=0) for v in rows))


def fourier_positions(xy: torch.Tensor, octaves: int) -> torch.Tensor:
    """Sines and cosines of node positions [R, 2] (feature units, ``dx / 192 m``) at wavelengths of
    ``16 m * 2**k``, k < ``octaves`` -> [R, 4 * octaves]. The shortest wavelength separates the 25
    offsets of the 5 x 5 neighbourhood (4 m apart), which the raw ``dx / 192 m`` (0.02 per lattice
    step) leaves to the first layer's weights to resolve. The sines are taken in float64 and
    rounded, so every implementation (CPU kernels differ in their last bit) gets the same bits."""
    wavelength = 16.0 * 2.0 ** torch.arange(octaves, dtype=xy.dtype, device=xy.device)
    angles = (xy * FEATURE_SCALE_M)[..., None] * (2 * math.pi / wavelength)  # [R, 2, O]
    wide = angles.double()
    return torch.cat([wide.sin(), wide.cos()], dim=-1).to(angles.dtype).flatten(-2)


class GraphEncoder(nn.Module):
    """Observation frames [B, T, N, F] -> latents [B, T, out_dim].

    Real nodes of all frames are packed into one [R, D] tensor (padding is never computed, which
    matters when early-episode graphs share a batch with full ones); neighbour indices are mapped
    to packed rows. With ``position_octaves`` the node positions are also given as Fourier
    features (:func:`fourier_positions`). :meth:`encode_nodes` runs the layers, :meth:`pool` the
    cross-attention from the current node, whose query may carry a bias (the planner's, with
    ``planner_pooling``).
    """

    def __init__(
        self,
        node_features: int,
        dim: int,
        layers: int,
        heads: int,
        ff: int,
        out_dim: int,
        dropout: float = 0.0,
        mixing: str = "attention",
        position_octaves: int = 0,
    ) -> None:
        super().__init__()
        self.mixing = mixing
        self.position_octaves = position_octaves
        self.embed = nn.Linear(node_features + 4 * position_octaves, dim)
        self.layers = nn.ModuleList(EncoderLayer(dim, heads, ff, dropout, mixing) for _ in range(layers))
        self.norm = nn.LayerNorm(dim)
        self.pool_attn = nn.MultiheadAttention(dim, heads, batch_first=True)
        self.proj = nn.Linear(dim, out_dim)

    def encode_nodes(
        self, features: torch.Tensor, node_mask: torch.Tensor, neighbours: torch.Tensor, current: torch.Tensor
    ) -> EncodedNodes:
        """Frames (features [B, T, N, F], node mask, neighbour indices, current index [B, T]) -> node
        states before pooling."""
        b, t, n, f = features.shape
        g = b * t
        mask = node_mask.reshape(g * n)
        real = mask.nonzero()[:, 0]  # [R] flat ids of real nodes
        packed = torch.cumsum(mask, 0) - 1  # flat id -> packed row (valid where mask)
        nbr = neighbours.reshape(g * n, -1)[real]  # [R, K], indices within the node's own frame
        frame = (real // n)[:, None]
        flat_nbr = frame * n + nbr.clamp(min=0, max=n - 1)
        valid = (nbr >= 0) & (nbr < n) & mask[flat_nbr]
        valid[:, 0] |= ~valid.any(-1)  # keep softmax finite for a node without edges
        index = torch.where(valid, packed[flat_nbr], real.new_zeros(()) + packed[real][:, None])
        x = features.reshape(g * n, f)[real]
        if self.position_octaves:
            x = torch.cat([x, fourier_positions(x[:, :2], self.position_octaves)], dim=-1)
        x = self.embed(x)
        graph = (index, valid) if self.mixing == "attention" else (neighbour_mean(index, valid),)
        for layer in self.layers:
            x = layer(x, graph)
        x = self.norm(x)
        dense = x.new_zeros(g * n, x.shape[-1]).index_copy(0, real, x).view(g, n, -1)
        cur = dense[torch.arange(g, device=x.device), current.reshape(g)]  # [G, D]
        return EncodedNodes(dense.view(b, t, n, -1), ~node_mask, cur.view(b, t, -1))

    def pool(self, encoded: EncodedNodes, query_bias: torch.Tensor | None = None) -> torch.Tensor:
        """Cross-attention from the current node (plus ``query_bias`` [B, D]) -> latents [B, T, out]."""
        b, t, n, d = encoded.nodes.shape
        query = encoded.current if query_bias is None else encoded.current + query_bias[:, None]
        nodes = encoded.nodes.reshape(b * t, n, d)
        z, _ = self.pool_attn(
            query.reshape(b * t, 1, d),
            nodes,
            nodes,
            key_padding_mask=encoded.padding.reshape(b * t, n),
            need_weights=False,
        )
        return self.proj(z[:, 0]).view(b, t, -1)

    def pool_candidates(self, encoded: EncodedNodes, query_bias: torch.Tensor) -> torch.Tensor:
        """:meth:`pool` of each of B frames under K query biases [B, K, D] -> latents [B * K, T, out].

        The nodes' keys and values are projected once per frame, not once per bias (what
        ``pool(encoded.repeat_interleave(K), query_bias.flatten(0, 1))`` computes). The scores
        and the weighted values are taken in float64 and rounded: so they are the correctly
        rounded sums but in the rarest cases (a float32 rounding boundary within float64's
        error), whatever order the batch's shapes and padding make MKL sum in, and the Rust
        runtime can equal them."""
        b, t, n, d = encoded.nodes.shape
        k = query_bias.shape[1]
        attn = self.pool_attn
        heads = attn.num_heads
        w, bias = attn.in_proj_weight, attn.in_proj_bias
        keys = F.linear(encoded.nodes, w[d : 2 * d], bias[d : 2 * d]).view(b, t, n, heads, -1)
        values = F.linear(encoded.nodes, w[2 * d :], bias[2 * d :]).view(b, t, n, heads, -1)
        query = encoded.current[:, None] + query_bias[:, :, None]  # [B, K, T, D]
        q = F.linear(query, w[:d], bias[:d]).view(b, k, t, heads, -1) * (d // heads) ** -0.5
        wide = torch.float64
        scores = torch.einsum("bkthe,btnhe->bkthn", q.to(wide), keys.to(wide)).to(q.dtype)
        scores = scores.masked_fill(encoded.padding[:, None, :, None], float("-inf"))
        p = scores.softmax(-1).to(wide)
        y = torch.einsum("bkthn,btnhe->bkthe", p, values.to(wide)).to(q.dtype).reshape(b * k, t, d)
        return self.proj(attn.out_proj(y))

    def forward(
        self, features: torch.Tensor, node_mask: torch.Tensor, neighbours: torch.Tensor, current: torch.Tensor
    ) -> torch.Tensor:
        """Frames -> latents [B, T, out_dim] (:meth:`encode_nodes`, then :meth:`pool` without a bias)."""
        return self.pool(self.encode_nodes(features, node_mask, neighbours, current))


def neighbour_mean(index: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
    """The sparse [R, R] matrix averaging each packed node's valid neighbours (``index`` [R, K])."""
    r = index.shape[0]
    rows = torch.arange(r, device=index.device)[:, None].expand_as(index)[valid]
    cols = index[valid]
    degree = valid.sum(-1).to(torch.float32)
    values = 1.0 / degree[rows]
    key = rows * r + cols
    if bool((key[1:] > key[:-1]).all()):  # already sorted and unique (as pcdp._core emits them)
        return torch.sparse_coo_tensor(
            torch.stack([rows, cols]), values, (r, r), is_coalesced=True, check_invariants=False
        )
    return torch.sparse_coo_tensor(
        torch.stack([rows, cols]), values, (r, r), check_invariants=False
    ).coalesce()
