"""Where training windows come from: the :class:`BatchSource` protocol and its implementations.

A source hands out padded :class:`pcdp.training.data.Batch` es, drawn with a torch generator (``sample``)
or by index (``batch``). :class:`DatasetSource` reads a ``pcdp._core.Dataset`` (the native
demonstration reader); :class:`ArraySource` and :class:`BatchListSource` hold windows in memory
(tests, benchmarks, synthetic data). The streaming source over many files is
:class:`pcdp.training.stream.StreamingSource`.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Protocol

import numpy as np
import torch

from ..config import planner_list
from .data import BATCH_KEYS, Batch

if TYPE_CHECKING:
    from .._core import Dataset


class BatchSource(Protocol):
    """Anything :func:`pcdp.training.loop.train` can draw batches from."""

    def __len__(self) -> int: ...

    def sample(self, batch_size: int, generator: torch.Generator) -> Batch:
        """``batch_size`` windows drawn with ``generator`` as one padded batch."""

    def batch(self, index: np.ndarray) -> Batch:
        """The windows at ``index`` as one padded batch."""


class ArraySource:
    """Windows held as numpy arrays (the layout of :class:`pcdp.training.data.Batch`, padded to a
    common N)."""

    def __init__(self, arrays: Mapping[str, np.ndarray], index: np.ndarray | None = None) -> None:
        self.arrays = compact_windows(arrays)
        self.index = np.arange(len(self.arrays["features"])) if index is None else np.asarray(index)

    def __len__(self) -> int:
        return len(self.index)

    def batch(self, index: np.ndarray) -> Batch:
        """The windows at ``index`` as one padded batch."""
        rows = self.index[np.asarray(index)]
        return Batch.from_numpy({k: self.arrays[k][rows] for k in BATCH_KEYS if k in self.arrays}).trimmed()

    def sample(self, batch_size: int, generator: torch.Generator) -> Batch:
        """``batch_size`` windows drawn uniformly with ``generator``."""
        pick = torch.randint(0, len(self), (batch_size,), generator=generator).numpy()
        return self.batch(pick)


def compact_windows(arrays: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Neighbour indices as int16 where they fit (4x less memory; widened per batch)."""
    arrays = dict(arrays)
    nbr = arrays["neighbours"]
    if nbr.dtype != np.int16 and nbr.shape[2] < np.iinfo(np.int16).max:
        arrays["neighbours"] = nbr.astype(np.int16)
    return arrays


class BatchListSource:
    """A fixed list of batches (tests, benchmarks): ``sample`` cycles through them."""

    def __init__(self, batches: Sequence[Batch]) -> None:
        self.batches = list(batches)
        self._next = 0

    def __len__(self) -> int:
        return sum(len(b) for b in self.batches)

    def batch(self, index: np.ndarray) -> Batch:
        """The windows at ``index`` as one padded batch."""
        return self.batches[int(index[0]) % len(self.batches)]

    def sample(self, batch_size: int, generator: torch.Generator) -> Batch:
        """``batch_size`` windows drawn uniformly with ``generator``."""
        b = self.batches[self._next % len(self.batches)]
        self._next += 1
        return b


class DatasetSource:
    """Windows of a ``pcdp._core.Dataset``, padded per batch by the native reader."""

    def __init__(self, dataset: Dataset, index: np.ndarray | None = None) -> None:
        self.dataset = dataset
        self.index = np.arange(len(dataset), dtype=np.int64) if index is None else np.asarray(index, np.int64)

    def __len__(self) -> int:
        return len(self.index)

    def batch(self, index: np.ndarray) -> Batch:
        """The windows at ``index`` as one padded batch."""
        return Batch.from_numpy(self.dataset.batch(self.index[np.asarray(index)]))

    def sample(self, batch_size: int, generator: torch.Generator) -> Batch:
        """``batch_size`` windows drawn uniformly with ``generator``."""
        return self.batch(torch.randint(0, len(self), (batch_size,), generator=generator).numpy())


def load_demonstrations(
    demos: str | os.PathLike, planners: Sequence[str] | None, include_failed: bool = False
) -> tuple[Dataset, np.ndarray]:
    """The ``pcdp._core.Dataset`` of the demonstrations in ``demos`` and the episode id of each window."""
    from .. import _core  # the native reader; only needed for real data

    ds = _core.Dataset(
        str(demos),
        planners=None if planners is None else list(planner_list(planners)),
        include_failed=include_failed,
    )
    return ds, np.asarray(ds.episode_index())


def split_by_episode(episodes: np.ndarray, val_fraction: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Window indices of training and validation; whole episodes go to one side.

    >>> train, val = split_by_episode(np.array([0, 0, 1, 1, 2, 2]), 1 / 3, seed=0)
    >>> len(train), len(val), len(set(train) & set(val))
    (4, 2, 0)
    """
    if not 0.0 <= val_fraction < 1.0:
        raise ValueError(f"val fraction must be in [0, 1), got {val_fraction!r}")
    unique = np.unique(episodes)
    rng = np.random.default_rng(seed)
    n_val = int(round(len(unique) * val_fraction))
    if val_fraction > 0 and n_val == 0 and len(unique) > 1:
        n_val = 1
    val_eps = rng.permutation(unique)[:n_val]
    is_val = np.isin(episodes, val_eps)
    return np.nonzero(~is_val)[0], np.nonzero(is_val)[0]
