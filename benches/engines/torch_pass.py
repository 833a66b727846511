"""The torch side of benches/engines: ``Denoiser.forward_cached`` of a shipped model, eager, on one
thread, on the inputs the Rust harness wrote (raw little-endian float32: ``sample.f32``
[B, T_p, A], ``keys.f32`` and ``values.f32`` [B, L, S-1, D]). Writes its prediction at the first
timestep to ``prediction.f32`` and prints the timings (and every sample, in ms) as JSON (the
harness runs it once per round; see README.md).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import torch

from pcdp.checkpoint import load_checkpoint
from pcdp.model.denoiser import MemoryCache


def stats(ms: list[float]) -> dict[str, float]:
    s = sorted(ms)
    at = lambda q: s[min(max(int(np.ceil(q * len(s))), 1), len(s)) - 1]  # noqa: E731 (nearest rank)
    return {"median": at(0.5), "p95": at(0.95), "samples": len(s)}


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--model", required=True)
    p.add_argument("--dir", required=True, type=Path)
    p.add_argument("--candidates", type=int, required=True)
    p.add_argument("--passes", type=int, default=300)
    p.add_argument("--decisions", type=int, default=40)
    p.add_argument("--timesteps", default="900,800,700,600,500,400,300,200,100,0")
    args = p.parse_args()
    torch.set_num_threads(1)
    torch.set_num_interop_threads(1)
    network, _ = load_checkpoint(args.model)
    den = network.eval().denoiser
    cfg = network.config
    b, layers = args.candidates, cfg.denoiser_layers
    heads, d = cfg.denoiser_heads, cfg.model_dim

    def load(name: str, shape: tuple[int, ...]) -> torch.Tensor:
        return torch.from_numpy(np.fromfile(args.dir / name, dtype="<f4").reshape(shape))

    sample = load("sample.f32", (b, cfg.pred_horizon, cfg.action_dim))
    rows = cfg.obs_horizon + (1 if cfg.condition_on_planner else 0)
    kv = [load(n, (b, layers, rows, d)) for n in ("keys.f32", "values.f32")]
    split = lambda x: x.view(b, rows, heads, d // heads).transpose(1, 2)  # noqa: E731
    cache = MemoryCache(*([split(x[:, i]) for i in range(layers)] for x in kv))
    steps = [int(t) for t in args.timesteps.split(",")]
    with torch.inference_mode():
        first = den.forward_cached(sample, torch.tensor([steps[0]]), cache)
        first.numpy().astype("<f4").tofile(args.dir / "prediction.f32")
        for _ in range(10):
            den.forward_cached(sample, torch.tensor([steps[0]]), cache)
        one = []
        for i in range(args.passes):
            ts = torch.tensor([steps[i % len(steps)]])
            t0 = time.perf_counter()
            den.forward_cached(sample, ts, cache)
            one.append((time.perf_counter() - t0) * 1e3)
        ten = []
        for _ in range(args.decisions):
            t0 = time.perf_counter()
            x = sample
            for t in steps:
                x = den.forward_cached(x, torch.tensor([t]), cache)
            ten.append((time.perf_counter() - t0) * 1e3)
    out = {
        "pass_ms": stats(one),
        "ddim10_ms": stats(ten),
        "pass_samples": one,
        "ddim10_samples": ten,
        "torch": torch.__version__,
        "threads": torch.get_num_threads(),
    }
    print(json.dumps(out))


if __name__ == "__main__":
    main()
