"""``pcdp-export-onnx``: a shipped model as two ONNX graphs, for engines outside Python.

The cut is the Rust runtime's (crates/pcdp-policy): what is computed once per decision, and the
denoiser's cached pass, run once per denoising step.

``encoder.onnx`` (once per decision)
    ``features`` [B, T_o, N, F] float32, ``node_mask`` [B, T_o, N] bool, ``neighbours``
    [B, T_o, N, 25] int64, ``current`` [B, T_o] int64 and, for a planner-conditioned model only,
    ``planner`` [B] int64 (the null id allowed) -> ``memory_keys`` and
    ``memory_values`` [B, L, S-1, D] float32: every decoder layer's cross-attention keys and
    values of the static memory rows (frame latents, planner token), ``Denoiser.cache``. One row
    ``B`` is one candidate: an agent's frames repeated once per planner id.
``denoiser_step.onnx`` (once per denoising step)
    ``sample`` [B, T_p, A] float32 (the noisy actions), ``timestep`` [1] int64 (the diffusion
    step, shared by every row) and the two memory tensors -> ``prediction`` [B, T_p, A]
    (``Denoiser.forward_cached``: the noise, or the clean actions with ``prediction="sample"``).

``B`` (candidates) and ``N`` (nodes, padded) are dynamic axes; everything else is fixed by the
model's config. The sampler (the DDIM/DDPM update between passes) is not in the graphs: it is a
few elementwise lines (``pcdp.diffusion``). The encoder graph is a dense form of
``GraphEncoder`` (padding nodes computed and masked rather than packed out, the neighbour mean
as a gather rather than a sparse product), the same function within float rounding;
tests/python/test_export_onnx.py pins both graphs to the torch modules.

    pcdp-export-onnx pcdp --out onnx/pcdp
    pcdp-export-onnx models/dare-cpu.safetensors --out onnx/dare --opset 17

Needs torch and onnx: ``pip install 'pcdp[train,export]'``.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast
from unittest import mock

if TYPE_CHECKING:
    import torch

    from .model import PolicyNetwork

#: The ONNX opset the graphs are written with.
OPSET = 17
ENCODER_FILE = "encoder.onnx"
DENOISER_FILE = "denoiser_step.onnx"
ENCODER_INPUTS = ["features", "node_mask", "neighbours", "current", "planner"]
ENCODER_OUTPUTS = ["memory_keys", "memory_values"]
DENOISER_INPUTS = ["sample", "timestep", "memory_keys", "memory_values"]
DENOISER_OUTPUTS = ["prediction"]


class ExportError(RuntimeError):
    """The export cannot run (a missing package, an unreadable model)."""


def _require() -> None:
    """An :class:`ExportError` naming the extra if torch or onnx is not installed."""
    missing = []
    for name in ("torch", "onnx"):
        try:
            __import__(name)
        except ImportError:
            missing.append(name)
    if missing:
        raise ExportError(
            f"pcdp-export-onnx needs {' and '.join(missing)}, which {'is' if len(missing) == 1 else 'are'} "
            "not installed: pip install 'pcdp[train,export]' (torch and diffusers, onnx)"
        )


def _modules() -> tuple[type, type]:
    """The two exported modules (defined here so that importing this module needs no torch)."""
    import torch
    from torch import nn
    from torch.nn import functional as F

    from .model import denoiser as denoiser_module
    from .model.denoiser import MemoryCache, _split_heads

    def _softmax_last(scores: torch.Tensor) -> torch.Tensor:
        return scores.softmax(-1)

    from .model.encoder import EncoderLayer, NeighbourAttention, NeighbourMean, fourier_positions

    class EncoderGraph(nn.Module):
        """Frames and planner ids -> the denoiser's memory cache (``Denoiser.cache`` of
        ``PolicyNetwork.memory(encode(...))``), written densely over padded nodes."""

        def __init__(self, net: PolicyNetwork) -> None:
            super().__init__()
            self.net = net

        def forward(
            self,
            features: torch.Tensor,
            node_mask: torch.Tensor,
            neighbours: torch.Tensor,
            current: torch.Tensor,
            planner: torch.Tensor,
        ) -> tuple[torch.Tensor, torch.Tensor]:
            net = self.net
            enc = net.encoder
            b, t, n, f = features.shape
            g = b * t
            mask = node_mask.reshape(g, n)
            valid, flat = self._neighbour_rows(neighbours.reshape(g, n, -1), mask)
            x = features.reshape(g, n, f)
            if enc.position_octaves:
                x = torch.cat([x, fourier_positions(x[..., :2], enc.position_octaves)], dim=-1)
            x = enc.embed(x)  # [G, N, D]
            for block in enc.layers:
                layer = cast(EncoderLayer, block)
                x = x + self._mix(layer, layer.norm1(x), valid, flat)
                x = x + layer.ff(layer.norm2(x))
            x = enc.norm(x)
            d = x.shape[-1]
            cur = x.gather(1, current.reshape(g, 1, 1).expand(g, 1, d))  # [G, 1, D]
            if net.planner is not None and net.pool_query is not None:
                emb = net.planner.embedding(planner)  # [B, model_dim]
                cur = cur + net.pool_query(emb).repeat_interleave(t, dim=0)[:, None]
            z = enc.proj(self._pool(x, mask, cur)).view(b, t, -1)
            tokens = [z]
            if net.planner is not None:
                tokens.append(net.planner.embedding(planner)[:, None])
            return self._cache(net.denoiser.static_memory(torch.cat(tokens, dim=1)))

        @staticmethod
        def _neighbour_rows(nbr: torch.Tensor, mask: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
            """The valid neighbour slots [G, N, K] (as ``encode_nodes`` has them; none for padding
            nodes) and every slot's row of the flattened [G * N, D] nodes (a node's own where
            the slot is invalid)."""
            g, n, _ = nbr.shape
            own = torch.arange(n, device=nbr.device)
            clamped = nbr.clamp(min=0, max=n - 1)
            frame = torch.arange(g, device=nbr.device)[:, None, None] * n
            flat = (frame + clamped).reshape(-1)
            valid = (nbr >= 0) & (nbr < n) & mask.reshape(-1)[flat].view_as(nbr)
            first = valid[..., :1] | ~valid.any(-1, keepdim=True)  # a node without edges keeps one
            valid = torch.cat([first, valid[..., 1:]], -1) & mask[..., None]
            return valid, (frame + torch.where(valid, clamped, own[None, :, None])).reshape(-1)

        @staticmethod
        def _mix(
            layer: EncoderLayer, h: torch.Tensor, valid: torch.Tensor, flat: torch.Tensor
        ) -> torch.Tensor:
            """A layer's neighbour mixing (mean or attention) of normed node states [G, N, D]."""
            g, n, d = h.shape
            k_nb = valid.shape[-1]
            attn = layer.attn
            if isinstance(attn, NeighbourMean):
                weight = valid.float() / valid.sum(-1, keepdim=True).clamp(min=1).float()
                gathered = attn.neighbour(h).reshape(g * n, d)[flat].view(g, n, k_nb, d)
                return attn.own(h) + (weight[..., None] * gathered).sum(2)
            assert isinstance(attn, NeighbourAttention)
            heads, hd = attn.heads, attn.head_dim
            keys = attn.key(h).reshape(g * n, d)[flat].view(g, n, k_nb, heads, hd)
            values = attn.value(h).reshape(g * n, d)[flat].view(g, n, k_nb, heads, hd)
            q = attn.query(h).view(g, n, 1, heads, hd) * hd**-0.5
            scores = (q * keys).sum(-1).masked_fill(~valid[..., None], float("-inf"))
            p = scores.softmax(dim=2).nan_to_num(0.0)  # padding rows: no valid slot
            return attn.out((p[..., None] * values).sum(2).reshape(g, n, d))

        def _pool(self, x: torch.Tensor, mask: torch.Tensor, cur: torch.Tensor) -> torch.Tensor:
            """The pooling cross-attention from each frame's (biased) current node [G, 1, D] over
            its real nodes -> [G, D] (``GraphEncoder.pool`` before ``proj``)."""
            pool = self.net.encoder.pool_attn
            g, _, d = x.shape
            heads = pool.num_heads
            w, bias = pool.in_proj_weight, pool.in_proj_bias
            q = _split_heads(F.linear(cur, w[:d], bias[:d]), heads) * (d // heads) ** -0.5
            keys = _split_heads(F.linear(x, w[d : 2 * d], bias[d : 2 * d]), heads)
            values = _split_heads(F.linear(x, w[2 * d :], bias[2 * d :]), heads)
            scores = (q @ keys.transpose(-1, -2)).masked_fill(~mask[:, None, None], float("-inf"))
            return pool.out_proj((scores.softmax(-1) @ values).transpose(1, 2).reshape(g, d))

        def _cache(self, memory: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
            """Static memory rows [B, S-1, D] -> every layer's cross-attention keys and values,
            stacked [B, L, S-1, D] (``Denoiser.cache`` before the split into heads)."""
            keys, values = [], []
            for dec in self.net.denoiser.decoder.layers:
                ca = dec.multihead_attn
                dm = ca.embed_dim
                w, bias = ca.in_proj_weight, ca.in_proj_bias
                keys.append(F.linear(memory, w[dm : 2 * dm], bias[dm : 2 * dm]))
                values.append(F.linear(memory, w[2 * dm :], bias[2 * dm :]))
            return torch.stack(keys, 1), torch.stack(values, 1)

    class DenoiserStepGraph(nn.Module):
        """``Denoiser.forward_cached`` with its cache as two stacked tensors [B, L, S-1, D]."""

        def __init__(self, net: PolicyNetwork) -> None:
            super().__init__()
            self.denoiser = net.denoiser

        def forward(
            self,
            sample: torch.Tensor,
            timestep: torch.Tensor,
            memory_keys: torch.Tensor,
            memory_values: torch.Tensor,
        ) -> torch.Tensor:
            den = self.denoiser
            heads = den.decoder.layers[0].multihead_attn.num_heads
            layers = range(len(den.decoder.layers))
            cache = MemoryCache(
                [_split_heads(memory_keys[:, i], heads) for i in layers],
                [_split_heads(memory_values[:, i], heads) for i in layers],
            )
            # forward_cached's softmax moves the key axis first (a CPU speed trick of eager torch),
            # which the TorchScript exporter writes as a Transpose with a negative perm (invalid
            # ONNX); the graph takes the plain softmax over the last axis, the same function.
            with mock.patch.object(denoiser_module, "_softmax_keys", _softmax_last):
                return den.forward_cached(sample, timestep, cache)

    return EncoderGraph, DenoiserStepGraph


def example_inputs(
    net: PolicyNetwork, candidates: int = 2, nodes: int = 40, seed: int = 0
) -> tuple[tuple[torch.Tensor, ...], tuple[torch.Tensor, ...]]:
    """Inputs of the two graphs of the shapes and dtypes the export traces with: ``candidates`` rows
    of ``nodes`` nodes (the last few padding), each node its own and the next node's neighbour."""
    import torch

    cfg = net.config
    gen = torch.Generator().manual_seed(seed)
    t_o, k_nb = cfg.obs_horizon, cfg.max_degree
    features = torch.rand(candidates, t_o, nodes, cfg.node_features, generator=gen)
    node_mask = torch.arange(nodes).expand(candidates, t_o, nodes) < nodes - 3
    neighbours = torch.full((candidates, t_o, nodes, k_nb), -1, dtype=torch.long)
    neighbours[..., 0] = torch.arange(nodes)
    neighbours[..., 1] = (torch.arange(nodes) + 1) % (nodes - 3)
    current = torch.zeros(candidates, t_o, dtype=torch.long)
    planner = torch.arange(candidates, dtype=torch.long) % (cfg.num_planners + 1)
    sample = torch.randn(candidates, cfg.pred_horizon, cfg.action_dim, generator=gen)
    rows = cfg.obs_horizon + (1 if cfg.condition_on_planner else 0)
    kv_shape = (candidates, cfg.denoiser_layers, rows, cfg.model_dim)
    keys, values = (torch.randn(kv_shape, generator=gen) for _ in range(2))
    encoder = (features, node_mask, neighbours, current, planner)
    return encoder, (sample, torch.tensor([10], dtype=torch.long), keys, values)


def graphs(net: PolicyNetwork) -> tuple[torch.nn.Module, torch.nn.Module]:
    """The two exported modules of ``net`` (in eval mode), callable in torch as the graphs are."""
    encoder_cls, denoiser_cls = _modules()
    net = net.eval()
    return encoder_cls(net).eval(), denoiser_cls(net).eval()


def export(model: str | os.PathLike, out: str | os.PathLike, opset: int = OPSET) -> dict[str, Any]:
    """Export ``model`` (a ``.safetensors`` path or a models-index name) to ``out``/encoder.onnx and
    ``out``/denoiser_step.onnx, check both with ``onnx.checker`` (full check) and return a summary
    (files, inputs and outputs with their shapes)."""
    _require()
    import onnx
    import torch

    from .checkpoint import load_checkpoint
    from .runtime import model_file

    path = model_file(model)
    if not path.is_file():
        raise ExportError(f"{path}: no such model file")
    network, _ = load_checkpoint(path)
    enc, den = graphs(network)
    enc_in, den_in = example_inputs(network)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rows, nodes = {0: "candidates"}, {0: "candidates", 2: "nodes"}
    enc_axes = dict(zip(ENCODER_INPUTS, [nodes, nodes, nodes, rows, rows], strict=True))
    den_axes = {name: rows for name in DENOISER_INPUTS if name != "timestep"}
    jobs = [
        (enc, enc_in, ENCODER_FILE, ENCODER_INPUTS, ENCODER_OUTPUTS, enc_axes),
        (den, den_in, DENOISER_FILE, DENOISER_INPUTS, DENOISER_OUTPUTS, den_axes),
    ]
    summary: dict[str, Any] = {"model": str(path), "opset": opset, "graphs": {}}
    for module, inputs, name, in_names, out_names, axes in jobs:
        dynamic = {**axes, **{o: rows for o in out_names}}
        target = out / name
        with torch.no_grad(), warnings.catch_warnings():
            # the legacy exporter's deprecation notice, and the tracer's notes on shape checks
            # (static_memory's), which hold for every input the config allows
            warnings.simplefilter("ignore", category=DeprecationWarning)
            warnings.simplefilter("ignore", category=torch.jit.TracerWarning)
            results = module(*inputs)
            torch.onnx.export(
                module,
                inputs,
                str(target),
                input_names=in_names,
                output_names=out_names,
                dynamic_axes=dynamic,
                opset_version=opset,
                do_constant_folding=True,
                dynamo=False,
            )
        graph = onnx.load(str(target))
        results = results if isinstance(results, tuple) else (results,)
        for value, result in zip(graph.graph.output, results, strict=True):
            # the tracer names computed output dims (``Addprediction_dim_1``); all but the first
            # are fixed by the config
            for dim, size in zip(value.type.tensor_type.shape.dim[1:], result.shape[1:], strict=True):
                dim.Clear()
                dim.dim_value = int(size)
        graph.doc_string = f"pcdp {name} of {path.name} (pcdp-export-onnx)"
        onnx.save(graph, str(target))
        onnx.checker.check_model(graph, full_check=True)
        summary["graphs"][name] = {
            "inputs": {i.name: _shape(i) for i in graph.graph.input},
            "outputs": {o.name: _shape(o) for o in graph.graph.output},
            "nodes": len(graph.graph.node),
            "bytes": target.stat().st_size,
        }
    return summary


def _shape(value: Any) -> str:
    """``float32[candidates, 8, 10]`` for an ONNX value info."""
    import onnx

    t = value.type.tensor_type
    dims = [d.dim_param or str(d.dim_value) for d in t.shape.dim]
    return f"{onnx.helper.tensor_dtype_to_np_dtype(t.elem_type)}[{', '.join(dims)}]"


def parse_args(argv: Sequence[str] | None = None) -> argparse.Namespace:
    """The command line of ``pcdp-export-onnx``."""
    from .cli import command_parser

    p = command_parser("pcdp-export-onnx", __doc__)
    p.add_argument("model", help="a .safetensors checkpoint or a models-index name (pcdp, dare, ...)")
    p.add_argument("--out", required=True, help="folder for encoder.onnx and denoiser_step.onnx")
    p.add_argument("--opset", type=int, default=OPSET, help="ONNX opset")
    return p.parse_args(argv)


def main(argv: Sequence[str] | None = None) -> None:
    """``pcdp-export-onnx MODEL --out DIR``: export, check, print the graphs' inputs and outputs."""
    args = parse_args(argv)
    try:
        summary = export(args.model, args.out, args.opset)
    except (ExportError, FileNotFoundError, ValueError) as e:
        sys.exit(f"pcdp-export-onnx: {e}")
    print(json.dumps(summary, indent=2))


if __name__ == "__main__":
    main()
