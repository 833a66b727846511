"""Validation loss of checkpoints on the windows ``pcdp-train`` holds out, so models compare alike.

    .venv/bin/python experiments/val_loss.py DEMOS CKPT [CKPT ...] [--batches 4 16]

The held-out episodes (one in 20, by a hash of the index) of the first two files of ``DEMOS``,
scored by :func:`pcdp.training.loop.validate` with ``pcdp-train``'s seed for a run of seed 0 (fixed noise
and timesteps), at each of ``--batches`` batch counts of 128 windows (4 is what ``pcdp-train``
prints). One torch thread.
"""

import argparse

import torch

from pcdp import _core
from pcdp.checkpoint import load_checkpoint
from pcdp.training.loop import validate
from pcdp.training.sources import DatasetSource
from pcdp.training.stream import DEFAULT_HOLDOUT_EVERY


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("demos")
    parser.add_argument("checkpoints", nargs="+")
    parser.add_argument("--batches", type=int, nargs="+", default=[4, 16])
    args = parser.parse_args()
    torch.set_num_threads(1)
    files = [str(f) for f in _core.demo_files(args.demos)]
    held_out = _core.Dataset(args.demos, files=files[:2], holdout_every=DEFAULT_HOLDOUT_EVERY, holdout=True)
    source = DatasetSource(held_out)
    print(f"{len(source)} validation windows")
    for path in args.checkpoints:
        network, _ = load_checkpoint(path)
        for batches in args.batches:
            m = validate(network, source, batches, 128, seed=1)
            print(
                f"{path}: {batches} batches: val_loss {m['val_loss']:.4f}, "
                f"current move {m['val_current_action_acc']:.3f}",
                flush=True,
            )


if __name__ == "__main__":
    main()
