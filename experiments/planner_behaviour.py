"""How a trained model's trajectories differ by planner id, from the same observations.

Observations: single-agent episodes on held-out maps (dare-train 3901-3920 by default, the
validation set), each started at a random node and advanced a few steps by ``nearest`` so the
states vary. From every observation the model samples one 8-step trajectory per planner id (and
the null id), and, for comparison, each demonstrator itself drives a copy of the episode 8 steps
from the same state. Printed per id: the mean displacement after 8 steps (dx, dy in metres, world
frame: +x = image right, +y = image down) of the model and of the demonstrator, the share of the
model's trajectories whose displacement points along +x / -x / +y / -y most, and its mean path
length.

With ``--demos DIR`` (demonstrations on held-out maps, e.g. ``pcdp demos --maps`` a folder of the
validation maps), it also prints two cross-conditioning matrices over each demonstrator's windows
when the model is conditioned on each id: the denoising loss (same noise and timesteps in every
column), and how often the sampled current move is the demonstrator's. A model that uses the
planner id has its best value on the diagonal; one that ignores it has flat rows.

Measured on the 2-core development machine, ``cpu`` preset after 12,000 steps (49 min) on 1000
demonstration episodes, 60 states and 384 held-out windows per demonstrator: directional ids move
their way (+x: dx +8.1 m, -x: -9.1 m, +y: dy +12.1 m, -y: -6.5 m in 8 steps); the own id gives the
lowest loss in 8 of 8 rows and the demonstrator's current move 98-100% of the time for nearest
and the directional ids (45-73% under the other ids).

    python experiments/planner_behaviour.py --checkpoint CKPT [--maps DIR] [--episodes 40] [--demos DIR]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import torch

from pcdp import _core
from pcdp.actions import CURRENT_STEP, encode_actions
from pcdp.checkpoint import load_checkpoint
from pcdp.constants import CELL_SIZE_M, LATTICE_M
from pcdp.diffusion import make_scheduler
from pcdp.policy import RECOMMENDED_DDIM_STEPS, Policy
from pcdp.training.data import Batch

#: DARE's training maps beside the repository (``../shared``); 3901-4000 are the validation set.
DARE_TRAIN = Path(__file__).resolve().parents[2] / "shared/maps/dare-train"


def held_out_parser(description: str) -> argparse.ArgumentParser:
    """``--checkpoint``, ``--maps DIR``, ``--first``, ``--count`` (maps ``first .. first + count``)."""
    p = argparse.ArgumentParser(description=description)
    p.add_argument("--checkpoint", required=True)
    p.add_argument("--maps", type=Path, default=DARE_TRAIN, help="folder of numbered map files")
    p.add_argument("--first", type=int, default=3901, help="first map number (3901: validation)")
    p.add_argument("--count", type=int, default=20)
    return p


def observations(
    maps: Path, first: int, count: int, episodes: int, warmup: int, seed: int
) -> tuple[Batch, list]:
    rng = np.random.default_rng(seed)
    frames, states = [], []
    for e in range(episodes):
        m = _core.Map.load(maps / f"{first + e % count}.png")
        ep = _core.Episode(m, agents=1, seed=seed + e, random_start=True)
        for _ in range(int(rng.integers(0, warmup + 1))):
            if ep.finished:
                break
            ep.observe()
            ep.step_planner("nearest")
        frames.append(ep.observe())
        states.append(ep)
    n = max(f["features"].shape[2] for f in frames)

    def pad(a: np.ndarray, fill) -> np.ndarray:
        width = [(0, 0)] * a.ndim
        width[2] = (0, n - a.shape[2])
        return np.pad(a, width, constant_values=fill)

    arrays = {
        "features": np.concatenate([pad(f["features"], 0.0) for f in frames]),
        "node_mask": np.concatenate([pad(f["node_mask"], False) for f in frames]),
        "neighbours": np.concatenate([pad(f["neighbours"], -1) for f in frames]),
        "current": np.concatenate([f["current"] for f in frames]),
    }
    return Batch.from_numpy(arrays).observation(), states


def demonstrator_displacement(states: list, planner: str, steps: int) -> np.ndarray:
    """Mean displacement (m) of the agent when ``planner`` drives a copy of each state."""
    out = []
    for ep in states:
        run = ep.copy()
        x0, y0 = run.agent_cells[0]
        for _ in range(steps):
            if run.finished:
                break
            run.step_planner(planner)
        x1, y1 = run.agent_cells[0]
        out.append(((x1 - x0) * CELL_SIZE_M, (y1 - y0) * CELL_SIZE_M))
    return np.mean(out, axis=0)


@torch.no_grad()
def cross_conditioning(network, policy: Policy, demos: Path, windows: int, seed: int):
    """Two [P, P + 1] matrices over windows of demonstrator p (rows) under id q (columns, null
    last): the denoising loss (same noise and timesteps in every column), and the share of sampled
    current moves equal to the demonstrator's."""
    dataset = _core.Dataset(str(demos))
    planner = np.asarray(dataset.planner_index())
    scheduler = make_scheduler("ddpm", prediction=network.config.prediction)
    rng = np.random.default_rng(seed)
    p_count = network.config.num_planners
    loss, agree = np.zeros((p_count, p_count + 1)), np.zeros((p_count, p_count + 1))
    for p in range(p_count):
        own = np.nonzero(planner == p)[0]
        pick = np.sort(rng.choice(own, min(windows, len(own)), replace=False))
        chunks = np.array_split(pick, max(1, len(pick) // 128))
        for chunk in chunks:
            batch = Batch.from_numpy(dataset.batch(chunk))
            nodes = network.encode_nodes(batch)
            clean = encode_actions(batch.actions)
            g = torch.Generator().manual_seed(seed + p)
            noise = torch.randn(clean.shape, generator=g)
            t = torch.randint(0, scheduler.config.num_train_timesteps, (len(batch),), generator=g)
            noisy = scheduler.add_noise(clean, noise, t)
            target = noise if network.config.prediction == "epsilon" else clean
            ids = torch.arange(p_count + 1).expand(len(batch), -1)
            sampled = policy.sample(batch.observation(), ids, generator=g)[:, :, 0]  # current move [B, Q, 2]
            same = (sampled == batch.actions[:, None, CURRENT_STEP]).all(-1).float().mean(0)
            for q in range(p_count + 1):
                q_ids = torch.full((len(batch),), q)
                memory = network.memory(network.pool(nodes, q_ids), q_ids)
                err = (network.predict_noise(noisy, t, memory) - target) ** 2
                loss[p, q] += float(err.mean()) / len(chunks)
                agree[p, q] += float(same[q]) / len(chunks)
    return loss, agree


def print_matrix(title: str, values: np.ndarray, names: list[str], best, fmt: str) -> None:
    print(f"\n{title} (rows: demonstrator; columns: id conditioned on)")
    print("| demonstrator | " + " | ".join(names) + " | own id best |")
    print("|---" * (len(names) + 2) + "|")
    for p, row in enumerate(values):
        cells = [f"**{v:{fmt}}**" if q == p else f"{v:{fmt}}" for q, v in enumerate(row)]
        print(f"| {names[p]} | " + " | ".join(cells) + f" | {'yes' if best(row) == p else 'no'} |")
    wins = sum(int(best(row) == p) for p, row in enumerate(values))
    print(f"own id best in {wins} of {len(values)} rows")


def main() -> None:
    p = held_out_parser(__doc__.split("\n\n")[0])
    p.add_argument("--episodes", type=int, default=40)
    p.add_argument("--warmup", type=int, default=30, help="up to this many nearest steps first")
    p.add_argument("--steps", type=int, default=RECOMMENDED_DDIM_STEPS)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--demos", type=Path, help="held-out demonstrations for the cross-conditioning matrix")
    p.add_argument("--windows", type=int, default=384, help="windows per demonstrator in the matrix")
    args = p.parse_args()
    torch.set_num_threads(1)
    network, _ = load_checkpoint(args.checkpoint)
    policy = Policy(network, method="ddim", steps=args.steps)
    obs, states = observations(args.maps, args.first, args.count, args.episodes, args.warmup, args.seed)
    ids = list(range(network.config.num_planners)) + [network.config.null_planner_id]
    names = list(network.config.planners) + ["(null)"]
    planner = torch.tensor(ids).expand(len(obs), -1)
    offsets = policy.sample(obs, planner, generator=torch.Generator().manual_seed(args.seed)).numpy()
    disp = offsets.sum(axis=2) * LATTICE_M  # [A, K, 2] metres
    length = np.linalg.norm(offsets * LATTICE_M, axis=-1).sum(axis=2)  # [A, K]
    axes = np.array([[1, 0], [-1, 0], [0, 1], [0, -1]])
    dominant = np.argmax(disp @ axes.T, axis=-1)  # [A, K]
    print(f"{len(obs)} observations from maps {args.first}..{args.first + args.count - 1}, DDIM-{args.steps}")
    header = ["planner id", "model dx, dy (m)", "demonstrator dx, dy (m)"]
    header += ["mostly +x", "mostly -x", "mostly +y", "mostly -y"]
    print("| " + " | ".join(header + ["path (m)"]) + " |")
    print("|---" * len(header + ["path"]) + "|")
    for k, name in enumerate(names):
        share = [f"{(dominant[:, k] == d).mean():.0%}" for d in range(4)]
        dx, dy = disp[:, k].mean(axis=0)
        demo = "-"
        if k < network.config.num_planners:
            ddx, ddy = demonstrator_displacement(states, name, network.config.pred_horizon - CURRENT_STEP)
            demo = f"{ddx:+.1f}, {ddy:+.1f}"
        row = [name, f"{dx:+.1f}, {dy:+.1f}", demo, *share, f"{length[:, k].mean():.1f}"]
        print("| " + " | ".join(row) + " |")
    if args.demos is not None:
        loss, agree = cross_conditioning(network, policy, args.demos, args.windows, args.seed)
        print_matrix("Denoising loss of held-out windows", loss, names, np.argmin, ".4f")
        print_matrix("Sampled current move = the demonstrator's", agree, names, np.argmax, ".0%")


if __name__ == "__main__":
    main()
