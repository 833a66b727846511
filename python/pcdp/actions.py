"""Action encoding of DARE (REFERENCE.md B, "Action").

A step is a lattice offset ``(a0, a1)`` with each component in ``-2..=2`` (a displacement of
``{-8, -4, 0, 4, 8}`` m). Component 0 pairs with the node feature ``dx`` (x, image columns) and
component 1 with ``dy`` (y, image rows). Each component is a 5-way one-hot mapped to +-1, so a
step is a 10-dim vector ``[onehot(a0 + 2) | onehot(a1 + 2)] * 2 - 1`` and a trajectory of
``T_p = 8`` steps is ``[..., 8, 10]``. Decoding takes the argmax of each 5-group.

The 25 lattice offsets of a node's neighbourhood are numbered ``k = (a1 + 2) * 5 + (a0 + 2)``, the
edge-bit order of ``pcdp-graph`` (``bit_of_offset(di, dj)``; ``k = 12`` is the node itself); a
``[B, 25]`` boolean mask in this order says which offsets are edges of the current node (see
:func:`valid_offsets`).

Example::

    >>> import torch
    >>> offsets = torch.tensor([[[1, -2], [0, 0]]])
    >>> encoded = encode_actions(offsets)
    >>> encoded.shape
    torch.Size([1, 2, 10])
    >>> bool((decode_actions(encoded) == offsets).all())
    True
"""

from __future__ import annotations

import torch

from .constants import (  # noqa: F401  (re-exported: the action encoding's constants)
    ACTION_DIM,
    CURRENT_STEP,
    FEATURE_SCALE_M,
    LATTICE_M,
    MAX_OFFSET,
    NUM_BINS,
    NUM_OFFSETS,
    SELF_OFFSET,
)


def encode_actions(offsets: torch.Tensor) -> torch.Tensor:
    """Offsets ``[..., 2]`` (int, -2..=2) -> encoded actions ``[..., 10]`` in {-1, +1}."""
    if offsets.shape[-1] != 2:
        raise ValueError(f"offsets must end in a dimension of 2, got shape {tuple(offsets.shape)}")
    if offsets.numel() and (offsets.min() < -MAX_OFFSET or offsets.max() > MAX_OFFSET):
        raise ValueError(
            f"offsets must lie in -{MAX_OFFSET}..={MAX_OFFSET}, got range "
            f"{int(offsets.min())}..={int(offsets.max())}"
        )
    one_hot = torch.nn.functional.one_hot(offsets.long() + MAX_OFFSET, NUM_BINS)
    return one_hot.flatten(-2).float() * 2.0 - 1.0


def decode_actions(actions: torch.Tensor) -> torch.Tensor:
    """Encoded (or sampled, continuous) actions ``[..., 10]`` -> offsets ``[..., 2]`` (int64)."""
    if actions.shape[-1] != ACTION_DIM:
        raise ValueError(f"actions must end in a dimension of {ACTION_DIM}, got {tuple(actions.shape)}")
    groups = actions.unflatten(-1, (2, NUM_BINS))
    return groups.argmax(-1) - MAX_OFFSET


def offset_index(offsets: torch.Tensor) -> torch.Tensor:
    """Offsets ``[..., 2]`` -> neighbourhood index ``[...]`` in 0..25 (``(a1 + 2) * 5 + (a0 + 2)``)."""
    return (offsets[..., 1] + MAX_OFFSET) * NUM_BINS + (offsets[..., 0] + MAX_OFFSET)


def all_offsets(device: torch.device | str | None = None) -> torch.Tensor:
    """The 25 lattice offsets ``[25, 2]`` in neighbourhood-index order."""
    k = torch.arange(NUM_OFFSETS, device=device)
    return torch.stack([k % NUM_BINS, k // NUM_BINS], -1) - MAX_OFFSET


def valid_offsets(features: torch.Tensor, neighbours: torch.Tensor, current: torch.Tensor) -> torch.Tensor:
    """Mask ``[B, 25]`` of the lattice offsets that are edges of the current node of one frame.

    ``features`` [B, N, 5], ``neighbours`` [B, N, 25] (-1 padded), ``current`` [B]. The offset of a
    neighbour is read from its ``dx``, ``dy`` features, which are relative to the current node.
    """
    b = torch.arange(features.shape[0], device=features.device)
    nbrs = neighbours[b, current]  # [B, 25]
    ok = nbrs >= 0
    rel = features[b[:, None], nbrs.clamp(min=0), :2] * (FEATURE_SCALE_M / LATTICE_M)
    off = torch.round(rel).long()
    ok &= (off.abs() <= MAX_OFFSET).all(-1)
    idx = offset_index(off.clamp(-MAX_OFFSET, MAX_OFFSET))
    mask = torch.zeros(features.shape[0], NUM_OFFSETS, dtype=torch.bool, device=features.device)
    mask.scatter_(1, torch.where(ok, idx, SELF_OFFSET), ok)
    mask[:, SELF_OFFSET] = True
    return mask
