"""A training run that fails while saving (disk full, a derived name too long) leaves the previous
checkpoint and state as they were, never a checkpoint without its state nor a temporary file."""

import errno

import pytest
import torch

from pcdp.checkpoint import load_checkpoint
from pcdp.config import TrainConfig
from pcdp.training.data import synthetic_batch
from pcdp.training.loop import train
from pcdp.training.sources import BatchListSource
from pcdp.training.state import read_state, state_path

CFG = TrainConfig(steps=6, warmup_steps=2, batch_size=8, val_every=3, checkpoint_every=3, val_batches=1)


def _disk_full_at(monkeypatch, call: int) -> None:
    """``torch.save`` writes some bytes, then fails as a full disk does, from its ``call``-th use."""
    real, calls = torch.save, []

    def save(obj, f, *args, **kwargs):
        calls.append(1)
        if len(calls) >= call:
            f.write(b"partial")
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(obj, f, *args, **kwargs)

    monkeypatch.setattr(torch, "save", save)


def _train(tiny_config, out):
    return train(
        tiny_config, CFG, BatchListSource([synthetic_batch(8, num_nodes=16, seed=0)]), out, progress=False
    )


def test_a_full_disk_at_the_first_save_leaves_nothing(tiny_config, tmp_path, monkeypatch):
    _disk_full_at(monkeypatch, 1)
    with pytest.raises(OSError, match="No space left"):
        _train(tiny_config, tmp_path / "m.safetensors")
    assert sorted(p.name for p in tmp_path.iterdir()) == []


def test_a_full_disk_at_a_later_save_keeps_the_previous_pair(tiny_config, tmp_path, monkeypatch):
    out = tmp_path / "m.safetensors"
    _disk_full_at(monkeypatch, 2)  # the save at step 3 succeeds, the one at step 6 fails
    with pytest.raises(OSError, match="No space left"):
        _train(tiny_config, out)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.safetensors", "m.safetensors.state"]
    assert load_checkpoint(out)[1]["step"] == 3 and read_state(out).step == 3
    monkeypatch.undo()
    assert _train(tiny_config, out)["step"] == 6  # and it resumes


def test_a_state_name_too_long_for_the_folder_fails_before_training(tiny_config, tmp_path):
    out = tmp_path / ("m" * 238 + ".safetensors")  # 250 bytes; its state's name is 256
    assert len(out.name) <= 255 < len(state_path(out).name)
    with pytest.raises(ValueError, match="longer than the 255 bytes"):
        _train(tiny_config, out)
    assert list(tmp_path.iterdir()) == []
