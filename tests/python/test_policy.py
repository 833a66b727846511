from dataclasses import replace

import numpy as np
import pytest
import torch

from pcdp.actions import decode_actions, encode_actions
from pcdp.constants import CURRENT_STEP
from pcdp.diffusion import ReverseProcess, diffusion_loss, make_scheduler, sample
from pcdp.model import PolicyNetwork
from pcdp.policy import FrameCache, Policy
from pcdp.training.data import BATCH_KEYS, Batch, synthetic_batch


def test_pcdp_candidates_one_per_planner(tiny_config):
    policy = Policy(PolicyNetwork(tiny_config), "ddpm", 100)
    obs = synthetic_batch(4, num_nodes=25, seed=0).observation()
    out = policy.planner_candidates(obs, torch.Generator().manual_seed(0))
    assert out.shape == (4, 8, 7, 2) and out.dtype == torch.int64
    assert out.min() >= -2 and out.max() <= 2


def test_more_candidates_per_planner_repeat_the_ids_in_order(tiny_config):
    """``per_planner=2``: 16 candidates, ids 0..7 then 0..7 again, the same as sampling those ids."""
    policy = Policy(PolicyNetwork(tiny_config), "ddim", 3)
    obs = synthetic_batch(2, num_nodes=25, seed=1).observation()
    out = policy.planner_candidates(obs, torch.Generator().manual_seed(5), per_planner=2)
    ids = torch.arange(8).repeat(2).expand(2, -1)
    window = decode_actions(policy.sample_actions(obs, ids, torch.Generator().manual_seed(5)))
    assert out.shape == (2, 16, 8 - CURRENT_STEP, 2)
    assert torch.equal(out, window[:, :, CURRENT_STEP:])
    with pytest.raises(ValueError, match="per_planner"):
        policy.planner_candidates(obs, per_planner=0)


def test_sampling_is_seeded_and_batched_consistently(tiny_config):
    policy = Policy(PolicyNetwork(tiny_config), "ddim", 5)
    obs = synthetic_batch(3, num_nodes=25, seed=0).observation()
    a = policy.sample_actions(obs, torch.zeros(3, 2, dtype=torch.long), torch.Generator().manual_seed(4))
    b = policy.sample_actions(obs, torch.zeros(3, 2, dtype=torch.long), torch.Generator().manual_seed(4))
    assert a.shape == (3, 2, 8, 10)
    torch.testing.assert_close(a, b)
    assert a.abs().max() <= 1.0


@pytest.mark.parametrize("planner_pooling", [True, False])
def test_candidate_memory_matches_the_training_path(tiny_config, planner_pooling):
    """Encoding each agent once and pooling per candidate gives what training computes for the
    agent's observation repeated per planner id."""
    net = PolicyNetwork(replace(tiny_config, planner_pooling=planner_pooling)).eval()
    policy = Policy(net, "ddim", 2)
    batch = synthetic_batch(3, num_nodes=25, seed=2)
    obs = batch.observation()
    ids = torch.tensor([[0, 3, 8], [2, 2, 7], [8, 1, 5]])
    repeated = Batch(**{f: getattr(obs, f).repeat_interleave(3, dim=0) for f in BATCH_KEYS[:4]})
    with torch.no_grad():
        expect = net.memory(net.encode(repeated, ids.reshape(-1)), ids.reshape(-1))
        got = policy.candidate_memory(policy.encode_nodes(obs), ids)
    torch.testing.assert_close(got, expect, rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize("planner_pooling", [True, False])
def test_cached_denoiser_matches_the_module_path(tiny_config, planner_pooling):
    """Sampling's cached cross-attention and written-out layers compute the same noise prediction
    as the nn.TransformerDecoder that training runs, at every timestep."""
    net = PolicyNetwork(replace(tiny_config, planner_pooling=planner_pooling)).eval()
    torch.nn.init.normal_(net.denoiser.pos_emb, std=0.5)  # non-trivial positions and memory
    torch.nn.init.normal_(net.denoiser.cond_pos_emb, std=0.5)
    policy = Policy(net, "ddim", 2)
    obs = synthetic_batch(3, num_nodes=25, seed=5).observation()
    ids = torch.tensor([[0, 3], [2, 8], [7, 1]])
    x = torch.randn(6, 8, 10, generator=torch.Generator().manual_seed(1))
    with torch.no_grad():
        memory = policy.candidate_memory(policy.encode_nodes(obs), ids)
        cache = net.denoiser.cache(memory)
        for t in (0, 37, 99):
            expect = net.predict_noise(x, torch.full((6,), t), memory)
            got = net.denoiser.forward_cached(x, torch.tensor(t), cache)
            torch.testing.assert_close(got, expect, rtol=1e-5, atol=1e-5)


def test_frame_cache_reuses_the_last_current_frames_exactly(tiny_config):
    """In closed loop the previous frames come from the cache and the memory is what encoding both
    frames gives; a batch whose previous frames are not the last current frames is encoded afresh."""
    from pcdp import _core

    net = PolicyNetwork(tiny_config).eval()
    cached, fresh = Policy(net, "ddim", 2), Policy(net, "ddim", 2)
    episode = _core.Episode(_core.Map.generate(60.0, 1), agents=3, seed=0)
    ids = torch.arange(8).expand(3, -1)
    hits = 0
    for _ in range(6):
        obs = Batch.from_numpy(episode.observe()).observation()
        frame0 = (obs.features[:, 0], obs.node_mask[:, 0], obs.neighbours[:, 0], obs.current[:, 0])
        hits += cached.frames.lookup(*frame0) is not None
        with torch.no_grad():
            got = cached.candidate_memory(cached.encode_nodes(obs), ids)
            fresh.frames = FrameCache()
            expect = fresh.candidate_memory(fresh.encode_nodes(obs), ids)
        assert torch.equal(got, expect)
        episode.step_actions(np.array([[1, 0]] * 3, dtype=np.int64))
    assert hits == 5  # every decision but the first
    other = synthetic_batch(3, num_nodes=25, seed=0).observation()
    frame0 = (other.features[:, 0], other.node_mask[:, 0], other.neighbours[:, 0], other.current[:, 0])
    assert cached.frames.lookup(*frame0) is None


def test_dare_candidates_unconditioned(tiny_config):
    net = PolicyNetwork(replace(tiny_config, condition_on_planner=False, planner_pooling=False))
    policy = Policy(net, "ddim", 4)
    obs = synthetic_batch(2, num_nodes=20, seed=0).observation()
    out = policy.unconditioned_candidates(obs, k=8, generator=torch.Generator().manual_seed(0))
    assert out.shape == (2, 8, 7, 2)


def test_candidates_start_at_the_windows_current_action(tiny_config):
    """A candidate is the sampled window from index T_o - 1 on: its first offset is the current
    action (the move to make now), not the reconstructed move that led to the observation."""
    policy = Policy(PolicyNetwork(tiny_config), "ddim", 3)
    obs = synthetic_batch(4, num_nodes=25, seed=0).observation()
    ids = torch.arange(8).expand(4, -1)
    window = decode_actions(policy.sample_actions(obs, ids, torch.Generator().manual_seed(3)))
    out = policy.planner_candidates(obs, torch.Generator().manual_seed(3))
    assert window.shape == (4, 8, 8, 2) and out.shape == (4, 8, 8 - CURRENT_STEP, 2)
    assert torch.equal(out, window[:, :, CURRENT_STEP:])


def test_schedulers_match_the_paper():
    ddpm = make_scheduler("ddpm", 100)
    assert ddpm.config.num_train_timesteps == 100 and ddpm.config.beta_schedule == "squaredcos_cap_v2"
    assert ddpm.config.prediction_type == "epsilon" and ddpm.config.clip_sample
    assert len(ddpm.timesteps) == 100
    assert len(make_scheduler("ddim", 10).timesteps) == 10


def _oracle(clean: torch.Tensor, scheduler, prediction: str):
    """The exact prediction for known clean actions: the actions, or the noise they imply."""

    def predict(x: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
        if prediction == "sample":
            return clean
        ab = scheduler.alphas_cumprod[t.long()].view(-1, 1, 1)
        return (x - ab.sqrt() * clean) / (1 - ab).sqrt()

    return predict


@pytest.mark.parametrize("prediction", ["epsilon", "sample"])
def test_loss_target_follows_the_prediction_type(prediction):
    clean = encode_actions(torch.randint(-2, 3, (6, 8, 2)))
    scheduler = make_scheduler("ddpm", prediction=prediction)
    g = torch.Generator().manual_seed(0)
    exact = diffusion_loss(_oracle(clean, scheduler, prediction), clean, scheduler, g)
    assert exact.item() < 1e-6
    other = "sample" if prediction == "epsilon" else "epsilon"
    wrong = diffusion_loss(_oracle(clean, scheduler, other), clean, scheduler, g)
    assert wrong.item() > 0.1


@pytest.mark.parametrize("prediction", ["epsilon", "sample"])
@pytest.mark.parametrize("method,steps", [("ddpm", 100), ("ddim", 10)])
def test_samplers_recover_actions_from_an_exact_prediction(prediction, method, steps):
    offsets = torch.randint(-2, 3, (5, 8, 2))
    clean = encode_actions(offsets)
    scheduler = make_scheduler(method, steps, prediction)
    train = make_scheduler("ddpm", prediction=prediction)  # alphas of the training schedule
    out = sample(_oracle(clean, train, prediction), tuple(clean.shape), scheduler, torch.Generator())
    assert torch.equal(decode_actions(out), offsets)


def _diffusers_reverse(predict, shape, scheduler, generator, monkeypatch):
    """The reverse process through diffusers' own ``step``, its ``** 0.5`` correctly rounded (as
    :class:`ReverseProcess` takes it): the reference of :class:`ReverseProcess`."""
    from diffusers import DDIMScheduler

    power = torch.Tensor.__pow__

    def pow_(self: torch.Tensor, exponent):
        return self.double().sqrt().to(self.dtype) if exponent == 0.5 else power(self, exponent)

    x = torch.randn(shape, generator=generator)
    with monkeypatch.context() as m:
        m.setattr(torch.Tensor, "__pow__", pow_)
        for t in scheduler.timesteps:
            out = predict(x, t)
            extra = {"eta": 0.0} if isinstance(scheduler, DDIMScheduler) else {}
            x = scheduler.step(out, t, x, generator=generator, **extra).prev_sample
    return x


@pytest.mark.parametrize("prediction", ["epsilon", "sample"])
@pytest.mark.parametrize("method,steps", [("ddpm", 100), ("ddpm", 25), ("ddim", 10), ("ddim", 100)])
def test_reverse_process_is_bit_for_bit_diffusers_step(prediction, method, steps, monkeypatch):
    weight = torch.randn(10, 10, generator=torch.Generator().manual_seed(1))

    def predict(x: torch.Tensor, t: torch.Tensor) -> torch.Tensor:  # varies with x and t, exceeds [-1, 1]
        return 1.5 * torch.tanh(x @ weight + t.float() / 50)

    scheduler = make_scheduler(method, steps, prediction)
    shape = (32, 8, 10)
    ours = ReverseProcess(scheduler).sample(predict, shape, torch.Generator().manual_seed(7))
    reference = _diffusers_reverse(predict, shape, scheduler, torch.Generator().manual_seed(7), monkeypatch)
    assert torch.equal(ours, reference)
    other = _diffusers_reverse(predict, shape, scheduler, torch.Generator().manual_seed(8), monkeypatch)
    assert not torch.equal(ours, other)  # the comparison sees the noise


def test_compiled_policies_of_two_networks_sample_what_their_eager_steps_sample(tiny_config):
    """``Policy(compile=True)`` (``cpp_wrapper``, fewer guards) builds here, and networks of two
    widths compiled in one process each sample what their eager step samples."""
    obs = synthetic_batch(2, num_nodes=25, seed=2).observation()
    ids = torch.arange(8).expand(2, -1)
    for config in (tiny_config, replace(tiny_config, model_dim=48, denoiser_ff=96)):
        net = PolicyNetwork(config)
        eager, compiled = (
            Policy(net, "ddim", 3, compile=c).sample_actions(obs, ids, torch.Generator().manual_seed(9))
            for c in (False, True)
        )
        assert torch.allclose(compiled, eager, atol=1e-5)


def test_reverse_process_refuses_a_scheduler_it_does_not_reproduce():
    from diffusers import DDPMScheduler

    with pytest.raises(ValueError, match="fixed_small"):
        ReverseProcess(DDPMScheduler(num_train_timesteps=10, variance_type="fixed_large"))
    with pytest.raises(ValueError, match="clipped"):
        ReverseProcess(DDPMScheduler(num_train_timesteps=10, thresholding=True))


def test_guidance_one_is_plain_conditioning_zero_the_null_id_and_two_neither(tiny_config):
    policy = Policy(PolicyNetwork(tiny_config), "ddim", 3)
    obs = synthetic_batch(2, num_nodes=25, seed=3).observation()
    ids = torch.arange(8).expand(2, -1)
    null = torch.full((2, 8), tiny_config.null_planner_id)

    def draw(planner, guidance=None):
        return policy.sample_actions(obs, planner, torch.Generator().manual_seed(7), guidance)

    plain, unconditioned = draw(ids), draw(null)
    torch.testing.assert_close(draw(ids, 1.0), plain)
    torch.testing.assert_close(draw(ids, 0.0), unconditioned, rtol=1e-5, atol=1e-5)
    pushed = draw(ids, 2.0)
    assert not torch.allclose(pushed, plain, atol=1e-4)
    assert not torch.allclose(pushed, unconditioned, atol=1e-4)
    assert pushed.abs().max() <= 1.0


def test_guidance_is_refused_without_planner_ids(tiny_config):
    from pcdp.methods import DiffusionMethod, propose

    obs = synthetic_batch(1, num_nodes=25, seed=0).observation()
    unconditioned = replace(tiny_config, condition_on_planner=False, planner_pooling=False)
    dare = Policy(PolicyNetwork(unconditioned), "ddim", 2)
    with pytest.raises(ValueError, match="planner-conditioned"):
        dare.sample_actions(obs, torch.zeros(1, 2, dtype=torch.long), guidance=2.0)
    method = DiffusionMethod("pcdp", "null", "exhaustive", "paper", guidance=2.0)
    policy = Policy(PolicyNetwork(tiny_config), "ddim", 2)
    with pytest.raises(ValueError, match="guidance needs planner ids"):
        propose(policy, method, obs, torch.Generator().manual_seed(0))
    assert "guidance 2" in DiffusionMethod("pcdp", "planner", "exhaustive", "paper", guidance=2.0).describe()
