"""Training windows streamed from demonstration files: a few files in memory at a time.

Holding every observation of an 8000-episode set in memory takes about 16 GB, so
:class:`StreamingSource` reads the files in *chunks*: ``files_per_chunk`` files in a seeded
order, loaded by ``pcdp._core.Dataset`` in a background thread (the native reader releases the
GIL) while the current chunk is trained on for ``batches_per_chunk`` batches. Every file is used
once per pass; each pass reshuffles the order. The next batch is built in a background thread
while the current one trains (``Dataset.batch`` releases the GIL too).

Batch indices come from the chunk's own random stream (seeded by ``seed``, pass and chunk), so
the data order is a function of the position ``(pass, chunk, batches served)`` alone; the
training state saves it and a resumed run continues with exactly the batches it would have seen.

Validation episodes are picked by a hash of their global index (``holdout_every``: one episode in
N, the same set however the files are split).
"""

from __future__ import annotations

import os
import threading
from collections.abc import Callable, Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from typing import TYPE_CHECKING, Any

import numpy as np
import torch

from .data import Batch

if TYPE_CHECKING:
    from .._core import Dataset

#: ``load(files)``: the ``pcdp._core.Dataset`` of those demonstration files.
Loader = Callable[[Sequence[str]], "Dataset"]

#: One episode in this many is held out for validation (5%).
DEFAULT_HOLDOUT_EVERY = 20


class _Loader:
    """Loads one chunk of files in a background thread."""

    def __init__(self, load: Loader, files: Sequence[str]) -> None:
        self.result: Any = None
        self.error: BaseException | None = None
        self.thread = threading.Thread(target=self._run, args=(load, list(files)), daemon=True)
        self.thread.start()

    def _run(self, load: Loader, files: list[str]) -> None:
        try:
            self.result = load(files)
        except BaseException as e:  # re-raised in the training thread
            self.error = e

    def get(self) -> Dataset:
        self.thread.join()
        if self.error is not None:
            raise self.error
        return self.result


class StreamingSource:
    """A :class:`pcdp.training.sources.BatchSource` over demonstration files, ``files_per_chunk`` at a time.

    ``load(files)`` returns a ``pcdp._core.Dataset`` of those files (already filtered to the
    training episodes). ``len()`` is the number of windows of the current chunk.
    """

    def __init__(
        self,
        files: Sequence[str],
        load: Loader,
        files_per_chunk: int,
        batches_per_chunk: int,
        seed: int,
        position: Sequence[int] = (0, 0, 0),
    ) -> None:
        if not files:
            raise ValueError("no demonstration files to stream")
        if files_per_chunk < 1 or batches_per_chunk < 1:
            raise ValueError("files_per_chunk and batches_per_chunk must be at least 1")
        self.files = list(files)
        self.load = load
        self.files_per_chunk = min(files_per_chunk, len(self.files))
        self.batches_per_chunk = batches_per_chunk
        self.seed = seed
        pass_index, chunk_index, served = (list(position) + [0, 0, 0])[:3]
        self._chunk = (pass_index, chunk_index)
        self._next: _Loader | None = None
        self._pool = ThreadPoolExecutor(max_workers=1)
        self._pending: tuple[Future, tuple[int, int, int]] | None = None
        self._position = (pass_index, chunk_index, served)
        self.dataset = self.load(self._chunk_files(*self._chunk))
        self._start_chunk(served)
        if len(self.dataset) == 0:
            self._advance()

    @property
    def chunks_per_pass(self) -> int:
        """Chunks (groups of ``chunk_files`` files) in one pass over the files."""
        return -(-len(self.files) // self.files_per_chunk)

    @property
    def position(self) -> tuple[int, int, int]:
        """(pass, chunk, batches served from the chunk) after the last batch returned."""
        return self._position

    def _chunk_files(self, pass_index: int, chunk_index: int) -> list[str]:
        order = np.random.default_rng([self.seed, pass_index]).permutation(len(self.files))
        start = chunk_index * self.files_per_chunk
        return [self.files[i] for i in order[start : start + self.files_per_chunk]]

    def _following(self) -> tuple[int, int]:
        p, c = self._chunk
        return (p, c + 1) if c + 1 < self.chunks_per_pass else (p + 1, 0)

    def _start_chunk(self, served: int) -> None:
        """Index stream of the current chunk, advanced past ``served`` batches; prefetch the next."""
        self._rng = np.random.default_rng([self.seed, *self._chunk, 1])
        self._served = 0
        self._skip = served
        if self.chunks_per_pass > 1:
            self._next = _Loader(self.load, self._chunk_files(*self._following()))

    def _advance(self) -> None:
        """Moves to the next chunk that holds windows (chunks without any are skipped)."""
        for _ in range(self.chunks_per_pass + 1):
            following = self._following()
            if self._next is not None:
                ds = self._next.get()
            else:  # a single chunk: the next pass reuses it
                ds = self.dataset
            self._chunk, self.dataset = following, ds
            self._start_chunk(0)
            if len(ds) > 0:
                return
        names = ", ".join(os.path.basename(f) for f in self.files[:3])
        raise ValueError(f"no training windows in any chunk of {len(self.files)} files ({names}, ...)")

    def _draw(self, batch_size: int) -> tuple[Any, np.ndarray, tuple[int, int, int]]:
        while self._skip > 0:
            self._rng.integers(0, len(self.dataset), size=batch_size)
            self._served += 1
            self._skip -= 1
        if self._served >= self.batches_per_chunk:
            self._advance()
        idx = self._rng.integers(0, len(self.dataset), size=batch_size)
        self._served += 1
        return self.dataset, idx, (*self._chunk, self._served)

    def __len__(self) -> int:
        return len(self.dataset)

    def batch(self, index: np.ndarray) -> Batch:
        """The windows of the current chunk at ``index`` as one padded batch."""
        return Batch.from_numpy(self.dataset.batch(np.asarray(index, np.int64)))

    def _submit(self, batch_size: int) -> tuple[Future, tuple[int, int, int]]:
        ds, idx, pos = self._draw(batch_size)
        return self._pool.submit(lambda: Batch.from_numpy(ds.batch(idx))), pos

    def sample(self, batch_size: int, generator: torch.Generator | None = None) -> Batch:
        """The next batch of the stream (``generator`` is unused: indices follow the position)."""
        current = self._pending or self._submit(batch_size)
        self._pending = self._submit(batch_size)
        future, self._position = current
        return future.result()
