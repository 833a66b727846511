"""Training of the diffusion policy (pure PyTorch; the library behind ``pcdp-train``).

- :mod:`pcdp.training.loop`: the training loop, :func:`train`;
- :mod:`pcdp.training.state`: the resumable training state beside a checkpoint;
- :mod:`pcdp.training.data`: the batch layout (:class:`Batch`) and synthetic batches;
- :mod:`pcdp.training.sources`: where windows come from (:class:`BatchSource` and its sources);
- :mod:`pcdp.training.stream`: windows streamed from many demonstration files;
- :mod:`pcdp.training.optim`: EMA weights and the learning-rate schedule;
- :mod:`pcdp.training.distributed`: data-parallel training under ``torchrun``.

This module only re-exports their main names.
"""

from .data import Batch, synthetic_batch
from .loop import train
from .optim import EMA, cosine_with_warmup
from .sources import ArraySource, BatchListSource, BatchSource, DatasetSource
from .state import TrainState, read_state, state_path
from .stream import StreamingSource

__all__ = [
    "EMA",
    "ArraySource",
    "Batch",
    "BatchListSource",
    "BatchSource",
    "DatasetSource",
    "StreamingSource",
    "TrainState",
    "cosine_with_warmup",
    "read_state",
    "state_path",
    "synthetic_batch",
    "train",
]
