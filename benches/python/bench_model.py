"""Speed of the policy network: training throughput and time per decision, per preset.

    .venv/bin/python benches/python/bench_model.py [--presets cpu paper] [--threads 2]

Training: one optimiser step (forward, backward, AdamW) at batch 128 on synthetic windows with about
300 nodes per frame (``pcdp.training.data.synthetic_batch``). Decision: 4 agents x 8 candidates (one per
planner id), encode once, then every denoising step in one batched pass; DDPM with 100 steps (the
paper's evaluation) and DDIM with the recommended step count. "module DDIM" is the same decision
through the training modules (memory per repeated observation, ``nn.TransformerDecoder`` at every
step), the baseline of the cached sampling path; the ratio is measured in the same run. Medians
over the repeats.
"""

from __future__ import annotations

import argparse
import statistics
import time

import torch

from pcdp.config import ModelConfig
from pcdp.diffusion import make_scheduler, sample
from pcdp.model import PolicyNetwork, count_parameters
from pcdp.policy import RECOMMENDED_DDIM_STEPS, Policy
from pcdp.training.data import BATCH_KEYS, Batch, synthetic_batch
from pcdp.training.loop import training_loss


def time_train_step(net: PolicyNetwork, batch, repeats: int) -> float:
    net.train()
    opt = torch.optim.AdamW(net.parameters(), lr=1e-4, betas=(0.9, 0.95), weight_decay=1e-3)
    scheduler = make_scheduler("ddpm", prediction=net.config.prediction)
    gen = torch.Generator().manual_seed(0)
    times = []
    for i in range(repeats + 1):
        t0 = time.perf_counter()
        loss = training_loss(net, batch, scheduler, gen, dropout_rate=0.1)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        if i:  # the first step warms up allocators
            times.append(time.perf_counter() - t0)
    return statistics.median(times)


def time_decision(net: PolicyNetwork, obs, method: str, steps: int, repeats: int) -> float:
    policy = Policy(net, method, steps)
    gen = torch.Generator().manual_seed(0)
    policy.planner_candidates(obs, gen)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        policy.planner_candidates(obs, gen)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def time_module_decision(net: PolicyNetwork, obs, steps: int, repeats: int) -> float:
    """The DDIM decision through the training modules (the cached path's baseline)."""
    scheduler = make_scheduler("ddim", steps, net.config.prediction)
    k = net.config.num_planners
    ids = torch.arange(k).repeat(len(obs))
    gen = torch.Generator().manual_seed(0)

    @torch.inference_mode()
    def decide() -> torch.Tensor:
        repeated = Batch(**{f: getattr(obs, f).repeat_interleave(k, dim=0) for f in BATCH_KEYS[:4]})
        memory = net.memory(net.encode(repeated, ids), ids)
        shape = (len(ids), net.config.pred_horizon, net.config.action_dim)
        return sample(lambda x, t: net.predict_noise(x, t.expand(x.shape[0]), memory), shape, scheduler, gen)

    decide()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        decide()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--presets", nargs="+", default=["cpu", "paper"])
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--nodes", type=int, default=300)
    p.add_argument("--batch-size", type=int, default=128)
    p.add_argument("--train-repeats", type=int, default=3)
    p.add_argument("--decision-repeats", type=int, default=5)
    p.add_argument("--compile", action="store_true", help="also time training with the compiled attention")
    args = p.parse_args()
    torch.set_num_threads(args.threads)
    batch = synthetic_batch(args.batch_size, num_nodes=args.nodes, seed=0)
    obs = batch.select(slice(0, 4)).observation()
    k = RECOMMENDED_DDIM_STEPS
    rows = []
    for name in args.presets:
        torch.manual_seed(0)
        net = PolicyNetwork(ModelConfig.preset(name))
        few = name == "paper"
        step_s = time_train_step(net, batch, 1 if few else args.train_repeats)
        compiled_s = float("nan")
        if args.compile:
            compiled = PolicyNetwork(ModelConfig.preset(name))
            compiled.compile_neighbour_attention()
            compiled_s = time_train_step(compiled, batch, 1 if few else args.train_repeats)
        ddpm_s = time_decision(net, obs, "ddpm", 100, 1 if few else args.decision_repeats)
        ddim_s = time_decision(net, obs, "ddim", k, 2 if few else args.decision_repeats)
        module_s = time_module_decision(net.eval(), obs, k, 2 if few else args.decision_repeats)
        rows.append(
            (name, count_parameters(net), step_s, compiled_s, args.batch_size / step_s)
            + (ddpm_s, ddim_s, module_s)
        )
    print(
        f"threads {args.threads}, batch {args.batch_size}, N = {batch.num_nodes} nodes per frame, "
        f"decision = 4 agents x 8 candidates"
    )
    print(
        f"| preset | parameters | train step (s) | compiled (s) | samples/s | DDPM-100 decision (ms) "
        f"| DDIM-{k} decision (ms) | module DDIM-{k} (ms) | speed-up |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for name, n, step_s, compiled_s, sps, ddpm_s, ddim_s, module_s in rows:
        print(
            f"| {name} | {n:,} | {step_s:.3f} | {compiled_s:.3f} | {sps:.0f} | {ddpm_s * 1e3:.0f} "
            f"| {ddim_s * 1e3:.1f} | {module_s * 1e3:.1f} | {module_s / ddim_s:.2f}x |"
        )


if __name__ == "__main__":
    main()
