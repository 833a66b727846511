"""How closely PCDP's candidates imitate their planners in closed loop, class by class.

    .venv/bin/python experiments/imitation_fidelity.py MODELS_DIR MAPS [--first F] [--method M]
    #     [--first-move model|planner] [--later-moves model|planner] [--blind] [--sampler ddpm:100]
    # e.g. models 20        (models/next for the 20,000-step model)

Runs ``--method`` (default ``pcdp-rerank``, the paper's row) on ``runs/gen140``'s episodes (maps
F..F+MAPS-1, same starts and seeds, sampling seed 0, so each D_max printed is its table row's;
``--sampler ddpm:100`` as ``runs/gen140-ddpm100``) and, at every decision before the move, asks
each demonstrator class for the plan it would make for every agent alone on the shared belief
(``pcdp.methods.planner_plan(..., solo=True)``: the single-agent demonstrations the model was
trained on; the candidates of ``demonstrator_candidates.py --solo``, the perfect-imitation bound).
Per class, over agent decisions: how often the model's candidate for that planner id starts with
the planner's move, how many of its ``T_p - 1`` moves agree before the first difference, its
travel and stand-still moves against the planner's (a plan stays once its roll-out ends the
episode), how often the selector took it, and the same agreement over the decisions where it
was taken (a selector that favours a model's mistakes takes the candidates that imitate worst).
One torch thread, the compiled denoising step, as ``pcdp-eval``'s workers.

``--first-move planner`` offers the selector each candidate with the planner's first move in place
of the model's (a model that imitates the executed move perfectly), ``--later-moves planner`` with
the planner's later moves (which the planner made while its roll-out sensed the true map, so they
hold information no observation has); both give the bound. ``--blind``: the roll-outs do not
sense (``planner_plan(..., sensing=False)``), every move planned on the current belief.
Privileged where the expert is asked (only measured, never executed).
"""

import argparse
import tempfile
from collections import defaultdict

import numpy as np
import torch

from pcdp import _core
from pcdp.checkpoint import load_checkpoint
from pcdp.constants import DEFAULT_SIZE_M
from pcdp.evaluate import episode_from_spec, parse_sampler, sampler_seed
from pcdp.methods import DIFFUSION_METHODS, MODELS, planner_plan, propose
from pcdp.policy import Policy
from pcdp.training.data import Batch

#: The gen140 table's team size.
AGENTS = 4


def run_episode(
    policy,
    method,
    episode,
    seed: int,
    names: list[str],
    tally: dict,
    swap: tuple[bool, bool],
    sensing: bool = True,
) -> dict:
    """``method``'s episode (as ``run_diffusion_episode``), comparing every candidate with its
    planner's solo plan first; adds to ``tally[name][field]``. ``swap``: whether the selector is
    given the planner's first move and its later moves instead of the model's; ``sensing``: whether
    the planners' roll-outs sense as they go."""
    generator = torch.Generator().manual_seed(seed)
    steps = _core.PRED_HORIZON - 1
    while not episode.finished:
        obs = Batch.from_numpy(episode.observe()).observation()
        candidates = propose(policy, method, obs, generator).numpy().astype(np.int64)  # [A, K, steps, 2]
        plans = [planner_plan(episode, n, steps, solo=True, sensing=sensing) for n in names]
        plans = np.stack(plans, axis=1)
        offered = candidates.copy()
        if swap[0]:
            offered[:, :, 0] = plans[:, :, 0]
        if swap[1]:
            offered[:, :, 1:] = plans[:, :, 1:]
        picks = episode.step_candidates(offered, selector=method.selector, score=method.score)
        same = (candidates == plans).all(-1)  # [A, K, steps]
        prefix = np.cumprod(same, axis=-1).sum(-1)  # [A, K]: moves that agree before the first difference
        for a, pick in enumerate(picks):
            for k, name in enumerate(names):
                t = tally[name]
                t["decisions"] += 1
                t["first"] += bool(same[a, k, 0])
                t["prefix"] += int(prefix[a, k])
                t["model_m"] += float(np.linalg.norm(candidates[a, k] * _core.NODE_SPACING_M, axis=-1).sum())
                t["plan_m"] += float(np.linalg.norm(plans[a, k] * _core.NODE_SPACING_M, axis=-1).sum())
                t["model_stays"] += int((candidates[a, k] == 0).all(-1).sum())
                t["plan_stays"] += int((plans[a, k] == 0).all(-1).sum())
                if pick == k:
                    t["chosen"] += 1
                    t["chosen_first"] += bool(same[a, k, 0])
                    t["chosen_prefix"] += int(prefix[a, k])
    return episode.metrics()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("models")
    parser.add_argument("maps", type=int)
    parser.add_argument("--first", type=int, default=0)
    parser.add_argument("--method", default="pcdp-rerank")
    for part in ("first-move", "later-moves"):
        parser.add_argument(
            f"--{part}", default="model", choices=["model", "planner"], help="offered to the selector"
        )
    parser.add_argument("--blind", action="store_true", help="the planners' roll-outs do not sense")
    parser.add_argument("--sampler", type=parse_sampler, default=("ddim", 10), help="ddim:N or ddpm:N")
    args = parser.parse_args()
    torch.set_num_threads(1)
    method = DIFFUSION_METHODS[args.method]
    if method.proposer != "planner" or method.k != 8 or method.extra is not None:
        parser.error(f"{args.method}: needs one candidate per planner id and nothing else")
    net, _ = load_checkpoint(f"{args.models}/{MODELS[method.model]}")
    names = list(net.config.planners)
    if names != list(_core.DEMONSTRATOR_CLASSES):
        parser.error(f"the model's planner ids {names} are not the demonstrator classes")
    policy = Policy(net, method=args.sampler[0], steps=args.sampler[1], compile=True)
    last = args.first + args.maps
    with tempfile.TemporaryDirectory() as folder:  # only the episodes' specs are wanted
        ev = _core.Evaluation(
            folder, [args.method], [args.method], generate=last, size_m=DEFAULT_SIZE_M, agents=AGENTS, seed=0
        )
        specs = [{**ev.spec(m), "sampling_seed": 0} for m in range(args.first, last)]
    swap = (args.first_move == "planner", args.later_moves == "planner")
    tally: dict = defaultdict(lambda: defaultdict(float))
    d_max = []
    for m, spec in zip(range(args.first, last), specs, strict=True):
        metrics = run_episode(
            policy, method, episode_from_spec(spec), sampler_seed(spec), names, tally, swap, not args.blind
        )
        d_max.append(metrics["d_max"])
        print(f"map {m}: D_max {metrics['d_max']:.2f} m, success {metrics['success']}", flush=True)
    print(
        f"{args.method}, {args.models}, first move {args.first_move}'s, later moves {args.later_moves}'s"
        f"{' (blind roll-outs)' if args.blind else ''}, {args.sampler[0]}-{args.sampler[1]}: "
        f"maps {args.first}-{last - 1}, mean D_max {np.mean(d_max):.1f} m"
    )
    print(
        "class | first move = planner's | moves agreeing (of 7) | travel model / planner (m)"
        " | stays model / planner | chosen | first move / moves agreeing when chosen"
    )
    for name in names:
        t = tally[name]
        n, c = t["decisions"], max(t["chosen"], 1)
        print(
            f"{name} | {t['first'] / n:.3f} | {t['prefix'] / n:.2f}"
            f" | {t['model_m'] / n:.1f} / {t['plan_m'] / n:.1f}"
            f" | {t['model_stays'] / n:.2f} / {t['plan_stays'] / n:.2f} | {t['chosen'] / n:.3f}"
            f" | {t['chosen_first'] / c:.3f} / {t['chosen_prefix'] / c:.2f}"
        )


if __name__ == "__main__":
    main()
