"""The Rust policy runtime (``pcdp._core.Policy``, crates/pcdp-policy) against the torch modules
that train the models: every shipped model, both samplers, the same noise, within 1e-4 of torch
float32 (on this project's CPUs the runtime computes torch's kernels operation for operation, and
the candidates are the same bits); the architectures no shipped model uses (neighbour attention,
epsilon prediction) on fresh networks; classifier-free guidance; and a closed loop in which both
paths draw from one noise stream and must take the same actions."""

from __future__ import annotations

import platform
from pathlib import Path

import numpy as np
import pytest
import torch

from pcdp import _core
from pcdp.checkpoint import load_checkpoint, save_checkpoint
from pcdp.config import ModelConfig
from pcdp.model import PolicyNetwork
from pcdp.policy import Policy
from pcdp.training.data import Batch

MODELS = Path(__file__).resolve().parents[2] / "models"
SHIPPED = sorted(p.name for p in MODELS.glob("*.safetensors"))
SAMPLERS = [("ddim", 10), ("ddpm", 100)]
#: The issue's bound on the candidates' max abs difference from torch float32. The runtime follows
#: torch's CPU kernels (oneDNN's GELU, ATen's Welford layer norm, MKL's summation orders, SLEEF's
#: exp, log1p and tanh; docs/results.md) and measures 0 on every shipped model against torch's
#: AVX2 kernels, to which conftest.py pins torch (on an AVX-512 CPU its default kernels differ
#: from them by up to 1.1e-4, guidance by 4e-4); MKL picks its kernels by CPU, so on another CPU
#: family torch's own last bits, and so this margin, may differ.
TOL = 1e-4
#: The architectures no shipped model uses: their neighbour attention sums in the runtime's
#: order, not torch's, and their smaller widths meet other MKL kernels (measured: at most 5.9e-6
#: over DDIM-10 and DDPM-100 on the fresh networks below).
OTHER_TOL = 1e-4


@pytest.fixture(autouse=True)
def _one_torch_thread():
    """torch float32 on one thread: its reference (on two threads some of its sums split, and its
    candidates move by up to 4e-5), with the AVX2 kernels of conftest.py."""
    if platform.machine() in ("x86_64", "AMD64"):
        assert torch.backends.cpu.get_cpu_capability() in ("AVX2", "DEFAULT"), (
            "torch's kernels are not the AVX2 ones the runtime follows: run with "
            "ATEN_CPU_CAPABILITY=avx2 ONEDNN_MAX_CPU_ISA=AVX2 (tests/python/conftest.py)"
        )
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


def _observations(decisions: int = 3, agents: int = 3) -> list[dict]:
    """Observations of a real episode (generated 60 m map), one per decision."""
    ep = _core.Episode(_core.Map.generate(60.0, 3), agents=agents, seed=5)
    out = []
    for _ in range(decisions):
        out.append(ep.observe())
        ep.step_planner("nearest")
    return out


def _ids(config: ModelConfig, agents: int) -> np.ndarray:
    if config.condition_on_planner:
        ids = list(range(config.num_planners)) + [config.null_planner_id]
    else:
        ids = [config.null_planner_id] * 4
    return np.tile(np.array(ids, dtype=np.int64), (agents, 1))


def _noise(sampler: tuple[str, int], rows: int, seed: int) -> np.ndarray:
    draws = 1 + (sampler[1] - 1 if sampler[0] == "ddpm" else 0)
    return np.random.default_rng(seed).standard_normal(draws * rows * 8 * 10).astype(np.float32)


def _compare(path: Path, sampler: tuple[str, int], guidance: float | None = None) -> float:
    """Over three consecutive decisions (the frame cache hits from the second on): the max abs
    difference of the Rust and torch float32 paths (the decoded candidates must be equal)."""
    network, _ = load_checkpoint(path)
    torch_policy = Policy(network, method=sampler[0], steps=sampler[1])
    rust_policy = _core.Policy(str(path), f"{sampler[0]}:{sampler[1]}")
    worst = 0.0
    for i, obs in enumerate(_observations()):
        ids = _ids(network.config, len(obs["current"]))
        noise = _noise(sampler, ids.size, seed=i)
        ob = Batch.from_numpy(obs).observation()
        expected = torch_policy.sample_actions(
            ob, torch.from_numpy(ids), guidance=guidance, noise=torch.from_numpy(noise)
        )
        got = rust_policy.sample_actions(obs, ids, guidance=guidance, noise=noise)
        assert got.shape == tuple(expected.shape)
        decoded = [a.reshape(*a.shape[:3], 2, 5).argmax(-1) for a in (got, expected.numpy())]
        assert np.array_equal(*decoded), "the decoded candidates differ"
        worst = max(worst, float(np.abs(got - expected.numpy()).max()))
    return worst


def test_every_shipped_model_is_found():
    assert {"pcdp-cpu.safetensors", "dare-cpu.safetensors"} <= set(SHIPPED)


@pytest.mark.parametrize("sampler", SAMPLERS, ids=lambda s: f"{s[0]}{s[1]}")
@pytest.mark.parametrize("model", SHIPPED)
def test_shipped_model_samples_equal_torch(model, sampler):
    assert _compare(MODELS / model, sampler) <= TOL


def test_guidance_equals_torch():
    assert _compare(MODELS / "pcdp-cpu.safetensors", ("ddim", 10), guidance=2.0) <= TOL


@pytest.mark.parametrize(
    "overrides",
    [
        dict(encoder_mixing="attention", prediction="epsilon", planner_pooling=False, position_octaves=0),
        dict(encoder_mixing="attention", condition_on_planner=False),
        dict(prediction="epsilon", action_head=False),
    ],
    ids=["attention-epsilon", "attention-unconditioned", "mean-epsilon"],
)
@pytest.mark.parametrize("sampler", SAMPLERS, ids=lambda s: f"{s[0]}{s[1]}")
def test_other_architectures_equal_torch(tmp_path, overrides, sampler):
    torch.manual_seed(0)
    net = PolicyNetwork(ModelConfig.preset("tiny", **overrides))
    with torch.no_grad():  # weights far from their init, so every path carries signal
        for p in net.parameters():
            p.add_(0.05 * torch.randn_like(p))
    path = tmp_path / "net.safetensors"
    save_checkpoint(path, net)
    assert _compare(path, sampler) <= OTHER_TOL


def test_closed_loop_takes_the_same_actions():
    """pcdp-rerank's loop (one candidate per planner id, exhaustive joint selection) driven by
    each path on its own copy of the episode, both from one noise stream."""
    path = MODELS / "pcdp-cpu.safetensors"
    network, _ = load_checkpoint(path)
    torch_policy = Policy(network, method="ddim", steps=10)
    rust_policy = _core.Policy(str(path), "ddim:10")
    episodes = [_core.Episode(_core.Map.generate(60.0, 3), agents=3, seed=5) for _ in range(2)]
    rng = np.random.default_rng(0)
    ids = np.tile(np.arange(network.config.num_planners), (3, 1))
    for _ in range(20):
        if episodes[0].finished:
            break
        noise = rng.standard_normal(ids.size * 80).astype(np.float32)
        chosen = []
        for ep, rust in zip(episodes, (False, True), strict=True):
            obs = ep.observe()
            if rust:
                actions = rust_policy.sample_actions(obs, ids, noise=noise)
            else:
                actions = torch_policy.sample_actions(
                    Batch.from_numpy(obs).observation(), torch.from_numpy(ids), noise=torch.from_numpy(noise)
                ).numpy()
            groups = actions.reshape(*actions.shape[:3], 2, 5)
            offsets = (groups.argmax(-1) - 2)[:, :, 1:].astype(np.int64)
            chosen.append(ep.step_candidates(offsets, selector="exhaustive", score="paper"))
        assert chosen[0] == chosen[1]
        assert episodes[0].agent_cells == episodes[1].agent_cells
    assert episodes[0].steps >= 10


def test_seeded_sampling_is_reproducible_and_seed_dependent():
    obs = _observations(1)[0]
    ids = _ids(ModelConfig.preset("cpu"), len(obs["current"]))
    path = str(MODELS / "pcdp-cpu.safetensors")
    a = _core.Policy(path).sample_actions(obs, ids, seed=7)
    b = _core.Policy(path).sample_actions(obs, ids, seed=7)
    c = _core.Policy(path).sample_actions(obs, ids, seed=8)
    assert np.array_equal(a, b) and not np.array_equal(a, c)


def test_bad_inputs_are_model_errors(tmp_path):
    obs = _observations(1)[0]
    path = str(MODELS / "pcdp-cpu.safetensors")
    policy = _core.Policy(path)
    with pytest.raises(_core.ModelError, match="planner id 10"):
        policy.sample_actions(obs, np.full((3, 2), 10, dtype=np.int64))
    with pytest.raises(_core.ModelError, match="has 3"):
        policy.sample_actions(obs, np.zeros((2, 8), dtype=np.int64))
    with pytest.raises(_core.ModelError, match="noise"):
        policy.sample_actions(obs, np.zeros((3, 8), dtype=np.int64), noise=np.zeros(5, np.float32))
    with pytest.raises(_core.ModelError, match="sampler"):
        _core.Policy(path, "ddim:1000000")
    with pytest.raises(_core.ModelError, match="guidance"):
        _core.Policy(str(MODELS / "dare-cpu.safetensors")).sample_actions(
            obs, np.full((3, 2), 8, dtype=np.int64), guidance=2.0
        )
    bad = tmp_path / "bad.safetensors"
    bad.write_bytes(b"\xff" * 8 + b"{}")
    with pytest.raises(_core.ModelError, match="bad.safetensors"):
        _core.Policy(str(bad))
