import pytest
import torch

from pcdp.actions import (
    NUM_OFFSETS,
    SELF_OFFSET,
    all_offsets,
    decode_actions,
    encode_actions,
    offset_index,
    repair_current_step,
    valid_offsets,
)
from pcdp.data import synthetic_batch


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


def test_valid_move_is_kept():
    traj = torch.tensor([[[0, 0], [1, 0], [1, 0], [0, 1]]])
    valid = torch.zeros(1, 25, dtype=torch.bool)
    valid[0, offset_index(torch.tensor([1, 0]))] = True
    assert torch.equal(repair_current_step(traj, valid), traj)


def test_repair_picks_valid_neighbour_matching_direction():
    # Predicted: (2, 2) then more of the same; only (1, 1), (-1, 0) and (0, 1) are edges.
    traj = torch.tensor([[[0, 0], [2, 2], [1, 1], [1, 1], [0, 0]]])
    valid = torch.zeros(1, 25, dtype=torch.bool)
    for off in ([1, 1], [-1, 0], [0, 1]):
        valid[0, offset_index(torch.tensor(off))] = True
    out = repair_current_step(traj, valid)
    assert out[0, 1].tolist() == [1, 1]
    assert torch.equal(out[:, [0, 2, 3, 4]], traj[:, [0, 2, 3, 4]])


def test_repair_weights_the_next_three_cumulative_displacements():
    # Step 1 goes +x (invalid), then two big +y moves: cumulative (2,0), (2,2), (2,4).
    # Scores with 3:2:1: (1,0) -> 3 + 2*0.707 + 0.447 = 4.86; (0,1) -> 0 + 1.41 + 0.894 = 2.31.
    traj = torch.tensor([[[0, 0], [2, 0], [0, 2], [0, 2]]])
    valid = torch.zeros(1, 25, dtype=torch.bool)
    for off in ([1, 0], [0, 1]):
        valid[0, offset_index(torch.tensor(off))] = True
    assert repair_current_step(traj, valid)[0, 1].tolist() == [1, 0]


def test_repair_stays_without_neighbours():
    traj = torch.tensor([[[0, 0], [2, 2], [0, 0]]])
    valid = torch.zeros(1, 25, dtype=torch.bool)
    valid[0, SELF_OFFSET] = True
    assert repair_current_step(traj, valid)[0, 1].tolist() == [0, 0]


def test_repair_result_is_always_an_edge():
    g = torch.Generator().manual_seed(1)
    traj = torch.randint(-2, 3, (200, 8, 2), generator=g)
    valid = torch.rand(200, 25, generator=g) < 0.3
    valid[:, SELF_OFFSET] = True
    out = repair_current_step(traj, valid)
    assert valid.gather(1, offset_index(out[:, 1])[:, None]).all()


def test_valid_offsets_reads_the_current_nodes_edges():
    b = synthetic_batch(3, num_nodes=30, seed=2)
    t = 1
    mask = valid_offsets(b.features[:, t], b.neighbours[:, t], b.current[:, t])
    assert mask.shape == (3, 25) and mask[:, SELF_OFFSET].all()
    for r in range(3):
        nbrs = b.neighbours[r, t, b.current[r, t]]
        assert int(mask[r].sum()) == int((nbrs >= 0).sum())
