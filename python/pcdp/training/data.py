"""Training batches: the tensor layout of ``pcdp._core`` windows, and a synthetic generator.

A :class:`Batch` holds ``B`` windows of ``T_o = 2`` observation frames:

- ``features`` float32 [B, 2, N, 5]: dx/192 m, dy/192 m, utility/39, guidepost, occupancy; zero-padded
- ``node_mask`` bool [B, 2, N]: true for real nodes
- ``neighbours`` int64 [B, 2, N, 25]: graph neighbours of each node, self included, -1 padded
- ``current`` int64 [B, 2]: index of the agent's node per frame
- ``actions`` int64 [B, 8, 2]: lattice offsets in -2..=2; index 1 is the current action
- ``planner`` int64 [B]: planner class id (0..7, see :data:`pcdp.config.PLANNERS`)

``N`` is sized per batch (the largest graph in it), never a constant. ``actions`` and ``planner`` are
absent (None) in an observation given to the policy.

Example::

    >>> b = synthetic_batch(4, num_nodes=40, seed=0)
    >>> b.features.shape[:2], b.actions.shape
    (torch.Size([4, 2]), torch.Size([4, 8, 2]))
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np
import torch

from ..actions import FEATURE_SCALE_M, LATTICE_M, MAX_OFFSET, NUM_OFFSETS, all_offsets
from ..config import PLANNERS
from ..constants import UTILITY_SCALE

BATCH_KEYS = ("features", "node_mask", "neighbours", "current", "actions", "planner")
_DTYPES = {
    "features": torch.float32,
    "node_mask": torch.bool,
    "neighbours": torch.int64,
    "current": torch.int64,
    "actions": torch.int64,
    "planner": torch.int64,
}


@dataclass
class Batch:
    features: torch.Tensor
    node_mask: torch.Tensor
    neighbours: torch.Tensor
    current: torch.Tensor
    actions: torch.Tensor | None = None
    planner: torch.Tensor | None = None

    def __post_init__(self) -> None:
        b, t, n, f = self.features.shape
        expect = {
            "node_mask": (b, t, n),
            "neighbours": (b, t, n, NUM_OFFSETS),
            "current": (b, t),
        }
        for name, shape in expect.items():
            got = tuple(getattr(self, name).shape)
            if got != shape:
                raise ValueError(
                    f"Batch.{name} has shape {got}, expected {shape} (from features {(b, t, n, f)})"
                )
        if self.actions is not None and (
            self.actions.ndim != 3 or self.actions.shape[0] != b or self.actions.shape[2] != 2
        ):
            raise ValueError(f"Batch.actions has shape {tuple(self.actions.shape)}, expected ({b}, T_p, 2)")
        if self.planner is not None and tuple(self.planner.shape) != (b,):
            raise ValueError(f"Batch.planner has shape {tuple(self.planner.shape)}, expected ({b},)")

    def __len__(self) -> int:
        return self.features.shape[0]

    @property
    def num_nodes(self) -> int:
        """Padded node count N of the frames."""
        return self.features.shape[2]

    def to(self, device: torch.device | str) -> Batch:
        """The batch with every tensor on ``device``."""
        moved: dict[str, Any] = {
            f.name: None if (v := getattr(self, f.name)) is None else v.to(device) for f in fields(self)
        }
        return Batch(**moved)

    def select(self, index: torch.Tensor | slice) -> Batch:
        """Rows ``index`` of the batch, with padding trimmed to the largest graph among them."""
        rows: dict[str, Any] = {
            f.name: None if (v := getattr(self, f.name)) is None else v[index] for f in fields(self)
        }
        return Batch(**rows).trimmed()

    def trimmed(self) -> Batch:
        """Drop trailing padding nodes that no row of the batch uses."""
        real = self.node_mask.any(dim=(0, 1))
        n = int(real.nonzero().max()) + 1 if bool(real.any()) else 1
        if n == self.num_nodes:
            return self
        return replace(
            self,
            features=self.features[:, :, :n],
            node_mask=self.node_mask[:, :, :n],
            neighbours=self.neighbours[:, :, :n],
        )

    def observation(self) -> Batch:
        """The batch without ``actions`` and ``planner`` (what a policy sees)."""
        return replace(self, actions=None, planner=None)

    @classmethod
    def from_numpy(cls, arrays: Mapping[str, np.ndarray]) -> Batch:
        """Tensors of the documented dtypes from a dict of numpy arrays (keys as :data:`BATCH_KEYS`)."""
        missing = [k for k in BATCH_KEYS[:4] if k not in arrays]
        if missing:
            raise KeyError(f"batch arrays lack {missing}; got keys {sorted(arrays)}")
        return cls(
            **{
                k: torch.as_tensor(np.asarray(arrays[k])).to(_DTYPES[k])
                for k in BATCH_KEYS
                if arrays.get(k) is not None
            }
        )


def synthetic_batch(
    batch_size: int,
    num_nodes: int = 300,
    *,
    seed: int = 0,
    pred_horizon: int = 8,
    grid: int | None = None,
    free_fraction: float = 0.75,
    planners: int = len(PLANNERS),
) -> Batch:
    """Random lattice graphs with DARE-like structure, for tests and benchmarks.

    Each row is a ``grid x grid`` lattice (4 m spacing) with a random subset of free points as nodes
    (about ``num_nodes`` of them, so ``N`` varies per row and the batch is padded). Neighbours are the
    nodes among the 25 lattice offsets (self included, ascending node index, then -1). Frame ``t`` has its
    agent one step from frame ``t-1``. The demonstrated actions are learnable: planner ``p`` heads in
    direction ``p`` of the 8 compass directions (one or two lattice steps), and the past action is
    the move that led from ``t-1`` to ``t``.
    """
    rng = np.random.default_rng(seed)
    if grid is None:
        grid = max(3, int(np.ceil(np.sqrt(num_nodes / free_fraction))))
    dirs = np.array([[1, 0], [1, 1], [0, 1], [-1, 1], [-1, 0], [-1, -1], [0, -1], [1, -1]])
    offs = all_offsets().numpy()  # [25, 2]
    frames = []  # per row: list of 2 (features, neighbours, current)
    actions = np.zeros((batch_size, pred_horizon, 2), dtype=np.int64)
    planner = rng.integers(0, planners, size=batch_size)
    for r in range(batch_size):
        free = rng.random((grid, grid)) < free_fraction
        c = grid // 2
        prev = np.array([c, c])
        step0 = dirs[rng.integers(0, 8)]
        cur = prev + step0
        free[tuple(prev)] = free[tuple(cur)] = True
        row = []
        for pos in (prev, cur):
            coords = np.argwhere(free)  # [n, 2] as (a0, a1) lattice coordinates
            index = -np.ones((grid, grid), dtype=np.int64)
            index[coords[:, 0], coords[:, 1]] = np.arange(len(coords))
            cand = coords[:, None, :] + offs[None]  # [n, 25, 2]
            inside = ((cand >= 0) & (cand < grid)).all(-1)
            cc = np.clip(cand, 0, grid - 1)
            nbr = np.where(inside, index[cc[..., 0], cc[..., 1]], -1)
            # As pcdp._core emits them: real neighbours first in ascending order, then -1.
            nbr = np.sort(np.where(nbr < 0, np.iinfo(np.int64).max, nbr), axis=1)
            nbr[nbr == np.iinfo(np.int64).max] = -1
            rel = (coords - pos) * LATTICE_M / FEATURE_SCALE_M
            feat = np.zeros((len(coords), 5), dtype=np.float32)
            feat[:, :2] = rel
            feat[:, 2] = rng.integers(0, 40, len(coords)) * (rng.random(len(coords)) < 0.2) / UTILITY_SCALE
            cur_idx = int(index[pos[0], pos[1]])
            feat[rng.integers(0, len(coords), 6), 3] = 1.0
            feat[cur_idx, 4] = -1.0
            row.append((feat, nbr, cur_idx))
        frames.append(row)
        direction = dirs[planner[r] % 8]
        length = rng.integers(1, MAX_OFFSET + 1, size=pred_horizon - 1)[:, None]
        actions[r, 0] = step0
        actions[r, 1:] = np.clip(direction[None] * length, -MAX_OFFSET, MAX_OFFSET)
    n = max(len(f[0]) for row in frames for f in row)
    features = np.zeros((batch_size, 2, n, 5), dtype=np.float32)
    mask = np.zeros((batch_size, 2, n), dtype=bool)
    neighbours = -np.ones((batch_size, 2, n, NUM_OFFSETS), dtype=np.int64)
    current = np.zeros((batch_size, 2), dtype=np.int64)
    for r, row in enumerate(frames):
        for t, (feat, nbr, cur_idx) in enumerate(row):
            k = len(feat)
            features[r, t, :k] = feat
            mask[r, t, :k] = True
            neighbours[r, t, :k] = nbr
            current[r, t] = cur_idx
    return Batch.from_numpy(
        dict(
            features=features,
            node_mask=mask,
            neighbours=neighbours,
            current=current,
            actions=actions,
            planner=planner,
        )
    )
