"""The policy API: K candidate trajectories per agent from one observation each.

Each agent's two frames are encoded once (the previous frame, which the last decision encoded as
its current frame, comes from :class:`FrameCache`); their node states are pooled once per
candidate's planner id (with ``planner_pooling``, else once and repeated K times), and every denoising step
runs one batched pass over all ``A x K`` candidates, with the memory's attention keys and values
projected once per decision (:meth:`pcdp.model.denoiser.Denoiser.forward_cached`).

- PCDP: ``K = 8`` candidates, one per planner id (:meth:`Policy.planner_candidates`).
- DARE baseline: ``K`` unconditioned stochastic samples (:meth:`Policy.unconditioned_candidates`):
  the null planner id, or a model trained with ``condition_on_planner=False``.

Example::

    >>> import torch
    >>> from pcdp.config import ModelConfig
    >>> from pcdp.training.data import synthetic_batch
    >>> from pcdp.model import PolicyNetwork
    >>> policy = Policy(PolicyNetwork(ModelConfig.preset("cpu")), method="ddim", steps=4)
    >>> obs = synthetic_batch(2, num_nodes=30, seed=0).observation()
    >>> policy.planner_candidates(obs, generator=torch.Generator().manual_seed(0)).shape
    torch.Size([2, 8, 7, 2])
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import torch

from .actions import decode_actions
from .constants import CURRENT_STEP
from .diffusion import NUM_TRAIN_TIMESTEPS, ReverseProcess, make_scheduler
from .model import PolicyNetwork
from .model.encoder import EncodedNodes

if TYPE_CHECKING:
    from .training.data import Batch

#: DDIM step count recommended for fast decisions (quality close to DDPM-100 at a tenth of the cost).
RECOMMENDED_DDIM_STEPS = 10


class FrameCache:
    """The node states of the last decision's current frames, reused when the next decision's
    previous frames are the same observation (as ``pcdp._core.Episode.observe`` hands them on).

    A hit needs the same frames exactly: equal features, neighbours and current node of every
    agent, and only padding beyond the cached node count. The node states belong to the weights
    they were computed with: a :class:`Policy` over a network that is still being trained must not
    outlive a weight update (training's validation builds a new one each time).
    """

    def __init__(self) -> None:
        self.frame: tuple[torch.Tensor, ...] | None = None
        self.encoded: EncodedNodes | None = None

    def lookup(
        self, features: torch.Tensor, node_mask: torch.Tensor, neighbours: torch.Tensor, current: torch.Tensor
    ) -> EncodedNodes | None:
        """The cached node states padded to this frame's node count, or None (a miss)."""
        if self.frame is None or self.encoded is None:
            return None
        f0, m0, nb0, c0 = self.frame
        b, n0 = m0.shape
        if features.shape[0] != b or features.shape[1] < n0 or bool(node_mask[:, n0:].any()):
            return None
        same = (
            torch.equal(current, c0)
            and torch.equal(node_mask[:, :n0], m0)
            and torch.equal(features[:, :n0], f0)
            and torch.equal(neighbours[:, :n0], nb0)
        )
        if not same:
            return None
        pad = features.shape[1] - n0
        e = self.encoded
        return EncodedNodes(
            torch.nn.functional.pad(e.nodes, (0, 0, 0, pad)),
            torch.nn.functional.pad(e.padding, (0, pad), value=True),
            e.current,
        )

    def store(
        self,
        features: torch.Tensor,
        node_mask: torch.Tensor,
        neighbours: torch.Tensor,
        current: torch.Tensor,
        encoded: EncodedNodes,
    ) -> None:
        """Remembers one frame per agent (tensors ``[B, N, ...]``) and its node states."""
        self.frame = (features, node_mask, neighbours, current)
        self.encoded = encoded


class Policy:
    """Samples candidate trajectories from a :class:`PolicyNetwork` with a DDPM or DDIM sampler of
    ``steps`` steps."""

    def __init__(
        self,
        network: PolicyNetwork,
        method: str = "ddpm",
        steps: int = NUM_TRAIN_TIMESTEPS,
        compile: bool = False,
    ) -> None:
        """``compile``: ``torch.compile`` the cached denoising step (fused kernels; decisions about
        1.5x faster on this project's CPU machine, after a compilation per candidate count
        that took minutes the first time, then seconds from torch's on-disk cache; needs a C++
        compiler). The compiled step calls its kernels from C++ (``cpp_wrapper``) and skips the
        guards on torch's built-in modules inside the network (whose structure a policy never
        changes; the network itself stays guarded, so another network recompiles): both cut
        per-call overhead, neither changes a kernel, so samples are bit for bit those of the
        plain compiled step."""
        self.network = network.eval()
        self.config = network.config
        self.process = ReverseProcess(make_scheduler(method, steps, network.config.prediction))
        self.frames = FrameCache()
        step = network.denoiser.forward_cached
        guards = torch.compiler.skip_guard_on_inbuilt_nn_modules_unsafe
        options: dict[str, str | int | bool | Callable[..., Any]] = {
            "cpp_wrapper": True,
            "guard_filter_fn": guards,
        }
        self.denoise_step = torch.compile(step, dynamic=False, options=options) if compile else step

    def encode_nodes(self, obs: Batch) -> EncodedNodes:
        """Node states of both frames of every agent; the previous frames come from
        :class:`FrameCache` when the last decision encoded them."""
        net = self.network
        if obs.features.shape[1] != 2:
            return net.encode_nodes(obs)
        frames = [
            (obs.features[:, t], obs.node_mask[:, t], obs.neighbours[:, t], obs.current[:, t]) for t in (0, 1)
        ]
        prev = self.frames.lookup(*frames[0])
        if prev is None:
            both = net.encode_nodes(obs)
            now = EncodedNodes(both.nodes[:, 1:], both.padding[:, 1:], both.current[:, 1:])
        else:
            f, m, nb, c = frames[1]
            now = net.encoder.encode_nodes(f[:, None], m[:, None], nb[:, None], c[:, None])
            both = EncodedNodes(
                torch.cat([prev.nodes, now.nodes], 1),
                torch.cat([prev.padding, now.padding], 1),
                torch.cat([prev.current, now.current], 1),
            )
        self.frames.store(*frames[1], now)
        return both

    @property
    def device(self) -> torch.device:
        """The device of the network's parameters."""
        return next(self.network.parameters()).device

    @torch.inference_mode()
    def sample_actions(
        self,
        obs: Batch,
        planner: torch.Tensor,
        generator: torch.Generator | None = None,
        guidance: float | None = None,
        noise: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """Continuous samples ``[A, K, T_p, 10]`` for observations of A agents and ids ``planner`` [A, K].

        ``guidance`` ``w`` (classifier-free guidance with the null id the model learnt under planner
        dropout, REFERENCE.md A): every denoising step predicts under the candidate's id and under
        the null id and takes ``null + w * (id - null)``; ``w = 1`` (or None) is plain conditioning,
        ``w = 0`` the null id's prediction, ``w > 1`` pushes each candidate towards its style. It
        costs a second pass of the denoiser per step. ``noise``: the Gaussian draws to use
        instead of ``generator``'s (see :meth:`pcdp.diffusion.ReverseProcess.sample`)."""
        a, k = planner.shape
        if len(obs) != a:
            raise ValueError(f"planner ids are for {a} agents but the observation has {len(obs)}")
        if guidance is not None and not self.config.condition_on_planner:
            raise ValueError("guidance needs a planner-conditioned model")
        nodes = self.encode_nodes(obs)
        memory = self.candidate_memory(nodes, planner)
        w = 1.0 if guidance is None else guidance
        guided = w != 1.0
        if guided:
            null = torch.full_like(planner, self.config.null_planner_id)
            memory = torch.cat([memory, self.candidate_memory(nodes, null)])
        cache = self.network.denoiser.cache(memory)
        shape = (a * k, self.config.pred_horizon, self.config.action_dim)

        def eps(x: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
            if not guided:
                return self.denoise_step(x, t, cache)
            conditioned, unconditioned = self.denoise_step(torch.cat([x, x]), t, cache).chunk(2)
            return unconditioned + w * (conditioned - unconditioned)

        x = self.process.sample(eps, shape, generator=generator, device=self.device, noise=noise)
        return x.view(a, k, self.config.pred_horizon, self.config.action_dim)

    def candidate_memory(self, nodes: EncodedNodes, planner: torch.Tensor) -> torch.Tensor:
        """The denoiser's static memory for every (agent, candidate) pair, ``[A * K, S, D]``: the
        agents' encoded frames (:meth:`encode_nodes`) pooled per planner id (with
        ``planner_pooling``, else once)."""
        a, k = planner.shape
        ids = planner.reshape(-1)
        if self.network.pool_query is None or self.network.planner is None:  # pooling needs conditioning
            no_bias = nodes.current.new_zeros(a, 1, nodes.current.shape[-1])
            z = self.network.encoder.pool_candidates(nodes, no_bias).repeat_interleave(k, dim=0)
        else:
            bias = self.network.pool_query(self.network.planner(ids)).view(a, k, -1)
            z = self.network.encoder.pool_candidates(nodes, bias)
        return self.network.memory(z, ids)

    def sample(
        self,
        obs: Batch,
        planner: torch.Tensor,
        generator: torch.Generator | None = None,
        guidance: float | None = None,
    ) -> torch.Tensor:
        """Decoded candidate trajectories ``[A, K, T_p - 1, 2]`` (lattice offsets) that start at the
        current action: a window's index ``T_o - 1`` (:data:`pcdp.constants.CURRENT_STEP`). The
        window's index 0 is the model's reconstruction of the move that led to the current
        observation (already executed), so it is dropped; the first offset is the move to make
        now (``pcdp._core.Episode.step_candidates`` repairs it if it is not an edge). ``guidance``:
        see :meth:`sample_actions`."""
        return decode_actions(self.sample_actions(obs, planner, generator, guidance))[:, :, CURRENT_STEP:]

    def planner_candidates(
        self,
        obs: Batch,
        generator: torch.Generator | None = None,
        per_planner: int = 1,
        guidance: float | None = None,
    ) -> torch.Tensor:
        """PCDP: ``per_planner`` candidates per planner id, ``[A, per_planner * num_planners, T_p -
        1, 2]``, in the order of the ids, then again (see :meth:`sample`; ``guidance``: the
        classifier-free guidance scale of :meth:`sample_actions`)."""
        if per_planner < 1:
            raise ValueError(f"per_planner must be at least 1, got {per_planner}")
        ids = torch.arange(self.config.num_planners, device=self.device).repeat(per_planner)
        return self.sample(obs, ids.expand(len(obs), -1), generator, guidance)

    def unconditioned_candidates(
        self, obs: Batch, k: int = 8, generator: torch.Generator | None = None
    ) -> torch.Tensor:
        """DARE: ``k`` samples under the null condition, ``[A, k, T_p - 1, 2]`` (see :meth:`sample`)."""
        ids = torch.full((len(obs), k), self.config.null_planner_id, dtype=torch.long, device=self.device)
        return self.sample(obs, ids, generator)
