import pytest
import torch
import torch.nn.functional as F

from pcdp.actions import encode_actions
from pcdp.config import ConfigError, ModelConfig
from pcdp.diffusion import diffusion_loss, make_scheduler
from pcdp.model import GraphEncoder, PlannerEmbedding, PolicyNetwork, planner_dropout
from pcdp.model.encoder import neighbour_mean
from pcdp.training.data import Batch, synthetic_batch


def pad_nodes(b: Batch, extra: int) -> Batch:
    """Append ``extra`` padding nodes (garbage features, -1 neighbours) to every frame."""

    def pad(x, value):
        return F.pad(x, (0, 0) * (x.ndim - 3) + (0, extra), value=value)

    features = pad(b.features, 0.0)
    features[:, :, -extra:] = 7.0  # padding content must not matter
    return Batch(
        features=features,
        node_mask=F.pad(b.node_mask, (0, extra), value=False),
        neighbours=pad(b.neighbours, -1),
        current=b.current,
        actions=b.actions,
        planner=b.planner,
    )


def test_synthetic_batch_layout():
    b = synthetic_batch(5, num_nodes=40, seed=3)
    n = b.num_nodes
    assert b.features.shape == (5, 2, n, 5) and b.features.dtype == torch.float32
    assert b.node_mask.shape == (5, 2, n) and b.node_mask.dtype == torch.bool
    assert b.neighbours.shape == (5, 2, n, 25) and b.neighbours.dtype == torch.int64
    assert b.current.shape == (5, 2) and b.actions.shape == (5, 8, 2) and b.planner.shape == (5,)
    assert b.actions.abs().max() <= 2 and b.planner.max() <= 7
    # padding rows have no neighbours; real nodes list themselves
    assert (b.neighbours[~b.node_mask] == -1).all()
    idx = torch.arange(n).expand(5, 2, n)
    assert ((b.neighbours == idx[..., None]).any(-1) | ~b.node_mask).all()
    assert b.node_mask.gather(2, b.current[..., None]).all()


@pytest.mark.parametrize("mixing", ["attention", "mean"])
def test_encoder_shape_and_padding_invariance(mixing):
    enc = GraphEncoder(5, 16, 2, 4, 32, out_dim=24, mixing=mixing).eval()
    b = synthetic_batch(3, num_nodes=25, seed=0)
    z = enc(b.features, b.node_mask, b.neighbours, b.current)
    assert z.shape == (3, 2, 24)
    p = pad_nodes(b, 9)
    zp = enc(p.features, p.node_mask, p.neighbours, p.current)
    torch.testing.assert_close(z, zp, rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize("mixing", ["attention", "mean"])
def test_encoder_is_local_per_layer(mixing):
    """With one layer and no pooling of far nodes' influence through the graph, a node's embedding
    depends only on its neighbours: changing a non-neighbour leaves the current node's query alone."""
    enc = GraphEncoder(5, 16, 1, 2, 32, out_dim=16, mixing=mixing).eval()
    b = synthetic_batch(1, num_nodes=60, seed=5)
    cur = int(b.current[0, 1])
    emb = {}

    def hook(_m, _inp, out):
        emb["x"] = out

    enc.layers[0].register_forward_hook(hook)
    enc(b.features, b.node_mask, b.neighbours, b.current)
    base = emb["x"].clone()
    nbrs = set(b.neighbours[0, 1, cur].tolist())
    far = next(i for i in range(int(b.node_mask[0, 1].sum())) if i not in nbrs)
    feats = b.features.clone()
    feats[0, 1, far, 2] += 1.0
    enc(feats, b.node_mask, b.neighbours, b.current)
    # packed rows: frame 0 nodes first, then frame 1 nodes
    row = int(b.node_mask[0, 0].sum()) + cur
    torch.testing.assert_close(emb["x"][row], base[row])


def test_network_shapes_and_padding_invariance(tiny_config):
    net = PolicyNetwork(tiny_config).eval()
    b = synthetic_batch(4, num_nodes=30, seed=1)
    x = torch.randn(4, 8, 10)
    t = torch.tensor([0, 10, 50, 99])
    out = net(b, x, t, b.planner)
    assert out.shape == (4, 8, 10)
    torch.testing.assert_close(out, net(pad_nodes(b, 5), x, t, b.planner), rtol=1e-5, atol=1e-5)


def test_causal_denoiser_first_tokens_ignore_later_ones(tiny_config):
    net = PolicyNetwork(tiny_config).eval()
    b = synthetic_batch(2, num_nodes=20, seed=1)
    x = torch.randn(2, 8, 10)
    t = torch.tensor([5, 5])
    y = x.clone()
    y[:, 5:] += 1.0
    torch.testing.assert_close(net(b, x, t, b.planner)[:, :5], net(b, y, t, b.planner)[:, :5])


def test_planner_condition_changes_prediction_and_null_is_default(tiny_config):
    net = PolicyNetwork(tiny_config).eval()
    b = synthetic_batch(2, num_nodes=20, seed=1)
    x, t = torch.randn(2, 8, 10), torch.tensor([3, 3])
    a = net(b, x, t, torch.tensor([0, 0]))
    c = net(b, x, t, torch.tensor([5, 5]))
    assert not torch.allclose(a, c)
    torch.testing.assert_close(net(b, x, t, None), net(b, x, t, torch.tensor([8, 8])))


def test_planner_pooling_gives_each_planner_its_own_latent(tiny_config):
    from dataclasses import replace

    b = synthetic_batch(3, num_nodes=20, seed=1)
    a, c = torch.zeros(3, dtype=torch.long), torch.full((3,), 4)
    net = PolicyNetwork(tiny_config).eval()
    assert tiny_config.planner_pooling
    assert not torch.allclose(net.encode(b, a), net.encode(b, c))
    torch.testing.assert_close(net.encode(b, None), net.encode(b, torch.full((3,), 8)))
    plain = PolicyNetwork(replace(tiny_config, planner_pooling=False)).eval()
    torch.testing.assert_close(plain.encode(b, a), plain.encode(b, c))


def test_planner_pooling_needs_a_planner():
    with pytest.raises(ConfigError, match="planner_pooling needs condition_on_planner"):
        ModelConfig.preset("cpu", condition_on_planner=False, planner_pooling=True)
    assert not ModelConfig.preset("cpu", condition_on_planner=False).planner_pooling


def test_unconditioned_network_ignores_planner(tiny_config):
    from dataclasses import replace

    net = PolicyNetwork(replace(tiny_config, condition_on_planner=False, planner_pooling=False)).eval()
    assert net.planner is None
    b = synthetic_batch(2, num_nodes=20, seed=1)
    x, t = torch.randn(2, 8, 10), torch.tensor([3, 3])
    torch.testing.assert_close(net(b, x, t, torch.tensor([0, 1])), net(b, x, t, None))


def test_planner_dropout_rate_and_seeding():
    labels = torch.randint(0, 8, (20_000,), generator=torch.Generator().manual_seed(0))
    out = planner_dropout(labels, 0.2, 8, torch.Generator().manual_seed(1))
    frac = (out == 8).float().mean().item()
    assert abs(frac - 0.2) < 4 * (0.2 * 0.8 / 20_000) ** 0.5
    kept = out != 8
    assert torch.equal(out[kept], labels[kept])
    assert torch.equal(out, planner_dropout(labels, 0.2, 8, torch.Generator().manual_seed(1)))
    assert torch.equal(planner_dropout(labels, 0.0, 8), labels)
    assert (planner_dropout(labels, 1.0, 8) == 8).all()


def test_planner_embedding_rejects_unknown_ids():
    emb = PlannerEmbedding(8, 4)
    assert emb(torch.tensor([0, 8])).shape == (2, 4)
    try:
        emb(torch.tensor([9]))
    except ValueError as e:
        assert "0..=8" in str(e)
    else:
        raise AssertionError("id 9 accepted")


def test_a_few_optimisation_steps_lower_the_loss(tiny_config):
    torch.manual_seed(0)
    net = PolicyNetwork(tiny_config)
    b = synthetic_batch(16, num_nodes=20, seed=0)
    acts = encode_actions(b.actions)
    sched = make_scheduler("ddpm", prediction=tiny_config.prediction)
    opt = torch.optim.AdamW(net.parameters(), lr=3e-3)

    def loss_at(seed):
        g = torch.Generator().manual_seed(seed)
        mem = net.memory(net.encode(b, b.planner), b.planner)
        return diffusion_loss(lambda x, t: net.predict_noise(x, t, mem), acts, sched, g)

    with torch.no_grad():
        before = sum(loss_at(100 + i).item() for i in range(4)) / 4
    for step in range(40):
        loss = loss_at(step)
        opt.zero_grad()
        loss.backward()
        opt.step()
    with torch.no_grad():
        after = sum(loss_at(100 + i).item() for i in range(4)) / 4
    assert after < 0.8 * before, (before, after)


def test_neighbour_mean_matrix_averages_valid_neighbours():
    index = torch.tensor([[0, 1, 0], [1, 0, 2], [2, 2, 2]])
    valid = torch.tensor([[True, True, False], [True, True, True], [True, False, False]])
    m = neighbour_mean(index, valid).to_dense()
    expect = torch.tensor([[0.5, 0.5, 0.0], [1 / 3, 1 / 3, 1 / 3], [0.0, 0.0, 1.0]])
    torch.testing.assert_close(m, expect)
    # Unsorted input gives the same matrix.
    m2 = neighbour_mean(index.flip(-1), valid.flip(-1)).to_dense()
    torch.testing.assert_close(m2, expect)


def test_action_head_adds_a_cross_entropy_term(tiny_config):
    from dataclasses import replace

    from pcdp.training.loop import training_loss

    torch.manual_seed(0)
    net = PolicyNetwork(tiny_config).eval()
    b = synthetic_batch(4, num_nodes=20, seed=1)
    z = net.encode(b, b.planner)
    assert net.action_logits(z, b.planner).shape == (4, 8, 2, 5)
    sched = make_scheduler("ddpm", prediction=tiny_config.prediction)
    losses = [
        training_loss(net, b, sched, torch.Generator().manual_seed(3), 0.0, action_head_weight=w).item()
        for w in (0.0, 1.0)
    ]
    assert losses[1] > losses[0] + 0.5  # untrained: cross-entropy near log 5 per component
    plain = PolicyNetwork(replace(tiny_config, action_head=False))
    assert plain.action_head is None
    with pytest.raises(ValueError, match="no action head"):
        plain.action_logits(z, b.planner)


def test_prediction_type_is_validated():
    with pytest.raises(ConfigError, match="prediction must be one of"):
        ModelConfig.preset("cpu", prediction="velocity")
    assert ModelConfig.preset("paper").prediction == "epsilon"
    assert ModelConfig.preset("cpu").prediction == "sample"
