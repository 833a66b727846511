"""Graph encoder: neighbour attention over the lattice graph, then one latent per frame.

Each node attends only to its graph neighbours (at most 25, self included). Keys and values are
*gathered* per node from the ``neighbours`` index tensor, so the cost is ``N x 25`` per layer and
graph rather than the ``N x N`` of dense masked attention. A final cross-attention from the current
node's embedding over all real nodes gives the frame latent ``z`` (DARE's encoder, REFERENCE.md B).

Padding nodes never influence real nodes: they are never anyone's neighbour (``-1``), neighbour
slots that point at a padding node are masked as well, and the cross-attention masks them.
"""

from __future__ import annotations

import torch
from torch import nn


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
        """``x`` [R, D] packed nodes; ``mean`` sparse [R, R] neighbour-mean matrix."""
        return self.own(x) + torch.sparse.mm(mean, self.neighbour(x))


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
        x = x + self.drop(self.attn(self.norm1(x), *graph))
        return x + self.drop(self.ff(self.norm2(x)))


class GraphEncoder(nn.Module):
    """Observation frames [B, T, N, F] -> latents [B, T, out_dim].

    Real nodes of all frames are packed into one [R, D] tensor (padding is never computed, which
    matters when early-episode graphs share a batch with full ones); neighbour indices are mapped
    to packed rows.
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
    ) -> None:
        super().__init__()
        self.mixing = mixing
        self.embed = nn.Linear(node_features, dim)
        self.layers = nn.ModuleList(EncoderLayer(dim, heads, ff, dropout, mixing) for _ in range(layers))
        self.norm = nn.LayerNorm(dim)
        self.pool = nn.MultiheadAttention(dim, heads, batch_first=True)
        self.proj = nn.Linear(dim, out_dim)

    def forward(
        self, features: torch.Tensor, node_mask: torch.Tensor, neighbours: torch.Tensor, current: torch.Tensor
    ) -> torch.Tensor:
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
        x = self.embed(features.reshape(g * n, f)[real])
        graph = (index, valid) if self.mixing == "attention" else (neighbour_mean(index, valid),)
        for layer in self.layers:
            x = layer(x, graph)
        x = self.norm(x)
        dense = x.new_zeros(g * n, x.shape[-1]).index_copy(0, real, x).view(g, n, -1)
        cur = current.reshape(g)
        query = dense[torch.arange(g, device=x.device), cur][:, None]  # [G, 1, D]
        z, _ = self.pool(query, dense, dense, key_padding_mask=~node_mask.reshape(g, n), need_weights=False)
        return self.proj(z[:, 0]).view(b, t, -1)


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
