"""The policy network: graph encoder + planner embedding + denoiser, built from a ModelConfig.

Example::

    >>> import torch
    >>> from pcdp.config import ModelConfig
    >>> from pcdp.training.data import synthetic_batch
    >>> net = PolicyNetwork(ModelConfig.preset("cpu")).eval()
    >>> batch = synthetic_batch(2, num_nodes=30, seed=0)
    >>> z = net.encode(batch, batch.planner)
    >>> memory = net.memory(z, batch.planner)
    >>> noise = net.predict_noise(torch.zeros(2, 8, 10), torch.tensor([5, 5]), memory)
    >>> noise.shape
    torch.Size([2, 8, 10])
"""

from __future__ import annotations

from typing import TYPE_CHECKING, cast

import torch
from torch import nn

from ..config import ModelConfig
from .conditioning import PlannerEmbedding
from .denoiser import Denoiser
from .encoder import EncodedNodes, EncoderLayer, GraphEncoder

if TYPE_CHECKING:
    from ..training.data import Batch


class PolicyNetwork(nn.Module):
    def __init__(self, config: ModelConfig) -> None:
        super().__init__()
        self.config = config
        self.encoder = GraphEncoder(
            config.node_features,
            config.encoder_dim,
            config.encoder_layers,
            config.encoder_heads,
            config.encoder_ff,
            config.model_dim,
            mixing=config.encoder_mixing,
            position_octaves=config.position_octaves,
        )
        self.planner = (
            PlannerEmbedding(config.num_planners, config.model_dim) if config.condition_on_planner else None
        )
        self.pool_query = (
            nn.Linear(config.model_dim, config.encoder_dim, bias=False) if config.planner_pooling else None
        )
        cond_tokens = 1 + config.obs_horizon + (1 if config.condition_on_planner else 0)
        self.action_head = (
            nn.Sequential(
                nn.Linear((cond_tokens - 1) * config.model_dim, 4 * config.model_dim),
                nn.GELU(),
                nn.Linear(4 * config.model_dim, config.pred_horizon * config.action_dim),
            )
            if config.action_head
            else None
        )
        self.denoiser = Denoiser(
            config.action_dim,
            config.pred_horizon,
            config.model_dim,
            config.denoiser_layers,
            config.denoiser_heads,
            config.denoiser_ff,
            config.dropout,
            cond_tokens,
        )

    def compile_neighbour_attention(self) -> None:
        """``torch.compile`` the encoder's neighbour attention (fuses the gathered products; about 3x
        faster training steps on CPU, ~20 s of compilation once, needs a C++ compiler). Weights and
        results are unchanged; call it on the network being trained, after any ``deepcopy``."""
        for layer in self.encoder.layers:
            attn = cast(EncoderLayer, layer).attn
            # The instance's forward replaced on purpose (the module and its weights stay as they are).
            attn.forward = torch.compile(attn.forward, dynamic=True)  # type: ignore[method-assign]

    def encode_nodes(self, obs: Batch) -> EncodedNodes:
        """Observation frames (a :class:`pcdp.training.data.Batch`) -> node states, before pooling."""
        return self.encoder.encode_nodes(obs.features, obs.node_mask, obs.neighbours, obs.current)

    def pool(self, nodes: EncodedNodes, planner: torch.Tensor | None) -> torch.Tensor:
        """Node states and planner ids -> latents Z [B, T_o, model_dim] (ids matter with
        ``planner_pooling`` only; None is the null id)."""
        if self.pool_query is None or self.planner is None:  # planner_pooling needs conditioning
            return self.encoder.pool(nodes)
        return self.encoder.pool(nodes, self.pool_query(self.planner(self._ids(planner, len(nodes.current)))))

    def encode(self, obs: Batch, planner: torch.Tensor | None = None) -> torch.Tensor:
        """Observation frames -> latents Z [B, T_o, model_dim] under planner ids ``planner`` [B]."""
        return self.pool(self.encode_nodes(obs), planner)

    def memory(self, z: torch.Tensor, planner: torch.Tensor | None) -> torch.Tensor:
        """The static memory rows for latents ``z`` and planner ids (ignored without conditioning)."""
        tokens = [z]
        if self.planner is not None:
            tokens.append(self.planner(self._ids(planner, z.shape[0]))[:, None])
        return self.denoiser.static_memory(torch.cat(tokens, dim=1))

    def action_logits(self, z: torch.Tensor, planner: torch.Tensor | None) -> torch.Tensor:
        """The auxiliary head: logits ``[B, T_p, 2, 5]`` of the two offset components per step."""
        if self.action_head is None:
            raise ValueError("this network has no action head (ModelConfig.action_head is off)")
        tokens = [z.flatten(1)]
        if self.planner is not None:
            tokens.append(self.planner(self._ids(planner, z.shape[0])))
        cfg = self.config
        return self.action_head(torch.cat(tokens, dim=-1)).view(-1, cfg.pred_horizon, 2, cfg.action_dim // 2)

    def _ids(self, planner: torch.Tensor | None, rows: int) -> torch.Tensor:
        if planner is None:
            assert self.planner is not None, "ids are asked for only with planner conditioning"
            device = self.denoiser.pos_emb.device
            return torch.full((rows,), self.planner.null_id, dtype=torch.long, device=device)
        return planner

    def predict_noise(
        self, sample: torch.Tensor, timesteps: torch.Tensor, memory: torch.Tensor
    ) -> torch.Tensor:
        """The denoiser's output for noisy actions: the noise, or with ``prediction="sample"`` the
        clean actions."""
        return self.denoiser(sample, timesteps, memory)

    def forward(
        self, obs: Batch, sample: torch.Tensor, timesteps: torch.Tensor, planner: torch.Tensor | None
    ) -> torch.Tensor:
        """The prediction for noisy actions ``sample`` at ``timesteps`` given observations and planner ids
        (the training path)."""
        return self.predict_noise(sample, timesteps, self.memory(self.encode(obs, planner), planner))


def count_parameters(module: nn.Module) -> int:
    """The number of parameters of ``module``."""
    return sum(p.numel() for p in module.parameters())
