"""Coverage-guided fuzzing of checkpoint loading (``pcdp.checkpoint.load_checkpoint``) and of the
training state (``pcdp.training.state.TrainState.load``) with atheris (libFuzzer for Python).

The first byte picks what the rest is: 0 a whole checkpoint file, 1 a whole training-state file,
2 the ``model_config`` JSON of the seed checkpoint (structure-aware: the fuzzer then explores the
config validation and what building the network allocates). Every input is written to a file in
``/dev/shm`` and loaded; a clear error
(``CheckpointError``/``ValueError``) is the expected answer to bad bytes, anything else (another
exception, a crash, a hang over ``-timeout`` seconds, memory over ``-rss_limit_mb``) is a finding.
The seed corpus is written on first use from a tiny model (``--make-seeds DIR``).

    pip install atheris
    python fuzz/python/fuzz_checkpoint.py --make-seeds fuzz/corpus/checkpoint
    python fuzz/python/fuzz_checkpoint.py fuzz/corpus/checkpoint -runs=1000000 -timeout=1 -rss_limit_mb=2048

Regression inputs (anything it found) live in ``fuzz/regressions/checkpoint`` and are replayed by
``tests/python/test_fuzz_regressions.py``.
"""

from __future__ import annotations

import json
import os
import struct
import sys
import tempfile

import atheris

with atheris.instrument_imports(include=["pcdp"]):
    import torch

    from pcdp.checkpoint import CheckpointError, load_checkpoint
    from pcdp.training.state import TrainState

torch.set_num_threads(1)
SCRATCH = tempfile.mkdtemp(prefix="pcdp-fuzz-", dir="/dev/shm" if os.path.isdir("/dev/shm") else None)


SEED_CHECKPOINT: bytes | None = None


def with_model_config(checkpoint: bytes, config: bytes) -> bytes:
    """``checkpoint`` (safetensors bytes) with its ``model_config`` metadata replaced by ``config``."""
    (n,) = struct.unpack("<Q", checkpoint[:8])
    header = json.loads(checkpoint[8 : 8 + n])
    header["__metadata__"]["model_config"] = config.decode("utf-8", errors="replace")
    raw = json.dumps(header).encode()
    raw += b" " * (-len(raw) % 8)
    return struct.pack("<Q", len(raw)) + raw + checkpoint[8 + n :]


def load(data: bytes) -> None:
    """Loads ``data[1:]`` as what ``data[0] % 3`` says (see the module docstring)."""
    kind, body = (data[0] % 3, data[1:]) if data else (0, b"")
    if kind == 2:
        if SEED_CHECKPOINT is None:
            return
        body = with_model_config(SEED_CHECKPOINT, body)
    path = os.path.join(SCRATCH, "input.state" if kind == 1 else "input.safetensors")
    with open(path, "wb") as f:
        f.write(body)
    if kind == 1:
        TrainState.load(path)
    else:
        load_checkpoint(path)


def load_bytes(data: bytes) -> None:
    """The fuzz target: :func:`load`, where a clear error is the right answer to bad bytes."""
    try:
        load(data)
    except (CheckpointError, ValueError):
        pass


def make_seeds(folder: str) -> None:
    """A tiny checkpoint and training state (with the kind byte) as the seed corpus."""
    from pcdp.checkpoint import save_checkpoint
    from pcdp.config import ModelConfig
    from pcdp.model import PolicyNetwork

    os.makedirs(folder, exist_ok=True)
    small = dict(encoder_dim=8, encoder_ff=8, model_dim=8, denoiser_layers=1, denoiser_ff=8)
    cfg = ModelConfig.preset("cpu", **small)
    net = PolicyNetwork(cfg)
    ckpt = os.path.join(SCRATCH, "seed.safetensors")
    save_checkpoint(ckpt, net, extra={"step": 1})
    with open(ckpt, "rb") as f, open(os.path.join(folder, "checkpoint"), "wb") as out:
        out.write(b"\x00" + f.read())
    with open(os.path.join(folder, "model_config"), "wb") as out:
        out.write(b"\x02" + json.dumps(cfg.to_dict()).encode())
    state = TrainState(
        model=net.state_dict(),
        ema=net.state_dict(),
        optimizer={},
        lr_schedule={},
        step=1,
        model_config=cfg,
        train_config={},
        run={"seed": 0},
        ranks=[
            {
                "stream_position": [0, 0, 0],
                "generator": torch.Generator().get_state(),
                "torch_rng": torch.get_rng_state(),
            }
        ],
    )
    spath = os.path.join(SCRATCH, "seed.state")
    state.save(spath)
    with open(spath, "rb") as f, open(os.path.join(folder, "state"), "wb") as out:
        out.write(b"\x01" + f.read())


if __name__ == "__main__":
    if len(sys.argv) == 3 and sys.argv[1] == "--make-seeds":
        make_seeds(sys.argv[2])
    else:
        here = os.path.dirname(os.path.abspath(__file__))
        seed = os.path.join(here, "..", "corpus", "checkpoint", "checkpoint")
        with open(seed, "rb") as f:
            SEED_CHECKPOINT = f.read()[1:]
        # Torch imports parts of itself (torch._dynamo, triton) on first building a network,
        # which takes seconds: do that before the clock of -timeout runs, so it is no finding.
        for name in sorted(os.listdir(os.path.dirname(seed))):
            with open(os.path.join(os.path.dirname(seed), name), "rb") as f:
                load_bytes(f.read())
        atheris.Setup(sys.argv, load_bytes)
        atheris.Fuzz()
