import pytest
import torch

from pcdp.actions import (
    NUM_OFFSETS,
    SELF_OFFSET,
    all_offsets,
    decode_actions,
    encode_actions,
    offset_index,
    valid_offsets,
)
from pcdp.training.data import synthetic_batch


def test_encoding_round_trips_every_offset():
    offsets = all_offsets()[None]  # [1, 25, 2]
    encoded = encode_actions(offsets)
    assert encoded.shape == (1, 25, 10)
    assert set(encoded.unique().tolist()) == {-1.0, 1.0}
    assert (encoded == 1).sum(-1).eq(2).all()  # one hot per 5-group
    assert torch.equal(decode_actions(encoded), offsets)


def test_decoding_noisy_samples_takes_argmax_per_group():
    offsets = torch.randint(-2, 3, (64, 8, 2))
    noisy = encode_actions(offsets) * 0.6 + 0.3 * torch.randn(64, 8, 10).clamp(-1, 1)
    assert torch.equal(decode_actions(noisy), offsets)


def test_encoding_rejects_out_of_range():
    with pytest.raises(ValueError, match="-2..=2"):
        encode_actions(torch.tensor([[3, 0]]))


def test_offset_index_matches_all_offsets_order():
    assert torch.equal(offset_index(all_offsets()), torch.arange(NUM_OFFSETS))
    assert all_offsets()[SELF_OFFSET].tolist() == [0, 0]


def test_valid_offsets_reads_the_current_nodes_edges():
    b = synthetic_batch(3, num_nodes=30, seed=2)
    t = 1
    mask = valid_offsets(b.features[:, t], b.neighbours[:, t], b.current[:, t])
    assert mask.shape == (3, 25) and mask[:, SELF_OFFSET].all()
    for r in range(3):
        nbrs = b.neighbours[r, t, b.current[r, t]]
        assert int(mask[r].sum()) == int((nbrs >= 0).sum())
