"""PCDP's and DARE's selection with perfect imitation: the demonstrators' own plans as candidates.

    .venv/bin/python experiments/demonstrator_candidates.py MAPS [--first F] [--selector S]
        [--score paper|frontier_gain] [--classes all|ground_truth] [--samples K] [--solo] [--blind]
    # e.g. 100 --solo                       PCDP's paper row, perfect imitation
    #      100 --solo --classes ground_truth DARE's rows, perfect imitation
    #      100 --solo --classes ground_truth --samples 8   ... of the expert's random restarts

A trained PCDP model can at best propose, for each planner id, what that planner would do; a
trained DARE model at best the expert's move. This runs the paper's configuration with that best
case: every agent's candidates are the next ``T_p - 1`` moves of the demonstrator classes
themselves (``pcdp.methods.planner_plan``: each planner rolled out on a copy of the episode,
every planner keeping its state from decision to decision), selected with the paper's score
(overlap + 0.02 x travel) in 25 m groups by the exhaustive reranking, as ``pcdp-rerank`` (or
``--selector independent``; ``--score frontier_gain``, as ``pcdp-gain``). ``--classes
ground_truth`` offers the expert's plan alone: DARE's rows with a perfect model of a
deterministic expert (all eight of its samples would be that plan); ``--samples K`` offers K
plans of each class from K differently seeded instances (the expert is random through its
restarts, so K = 8 is DARE's reranking with a perfect model of that randomness). With
``--solo`` each agent's candidates are the plans the planners make for it alone on the shared
belief, as the single-agent demonstrations the models imitate; without it, the planners' team
forms (claimed targets, the min-max route of TARE and the expert), which no single-agent model
is shown. A plan's later moves come from a roll-out that senses the true map as it goes, which
no observation holds; with ``--blind`` the roll-out does not sense (``planner_plan(...,
sensing=False)``), so every move is planned on the belief the model would see. Privileged
wherever the expert's plan is a candidate. The episodes are
``runs/gen140``'s (maps F..F+MAPS-1, the same starts and seeds), so the rows compare map for map
with its table (with ``--maps-dir ../shared/maps/dare-train --dir-first 3900``: ``runs/val``'s);
one line per map, then the mean and which class's candidate the selector took.
No model is loaded.
"""

import argparse
import tempfile
from collections import Counter

import numpy as np

from pcdp import _core
from pcdp.constants import COORDINATION_RADIUS_M as RADIUS_M
from pcdp.constants import DEFAULT_SIZE_M
from pcdp.evaluate import episode_from_spec
from pcdp.methods import planner_plan

#: The gen140 table's team size.
AGENTS = 4


def run_episode(
    episode, args: argparse.Namespace, names: list[str], seeds: list, chosen: Counter, alone: Counter
) -> dict:
    """One episode with the demonstrators' plans as candidates (each class once per seed, class
    major); counts the chosen classes."""
    steps = _core.PRED_HORIZON - 1
    while not episode.finished:
        plans = [
            planner_plan(episode, n, steps, solo=args.solo, seed=s, sensing=not args.blind)
            for n in names
            for s in seeds
        ]
        candidates = np.stack(plans, axis=1)  # [A, K, steps, 2]
        xy = np.array(episode.agent_cells, dtype=float) * _core.CELL_SIZE_M
        picks = episode.step_candidates(
            candidates, selector=args.selector, score=args.score, radius_m=RADIUS_M
        )
        gaps = np.linalg.norm(xy[:, None] - xy[None], axis=-1)
        for a, k in enumerate(picks):
            chosen[names[k // len(seeds)]] += 1
            if (gaps[a] <= RADIUS_M).sum() == 1:
                alone[names[k // len(seeds)]] += 1
    return episode.metrics()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("maps", type=int)
    parser.add_argument("--first", type=int, default=0)
    parser.add_argument("--selector", default="exhaustive", choices=["exhaustive", "independent"])
    parser.add_argument("--score", default="paper", choices=["paper", "frontier_gain"])
    parser.add_argument("--classes", default="all", choices=["all", "ground_truth"])
    parser.add_argument("--samples", type=int, default=1, help="plans per class (seeded instances)")
    parser.add_argument("--solo", action="store_true")
    parser.add_argument("--blind", action="store_true", help="roll-outs do not sense (current belief only)")
    parser.add_argument(
        "--maps-dir",
        default=None,
        help="map files instead of the generated 140 m maps (MAPS and --first count within --dir-first..)",
    )
    parser.add_argument("--dir-first", type=int, default=0, help="with --maps-dir: files skipped")
    args = parser.parse_args()
    names = list(_core.DEMONSTRATOR_CLASSES) if args.classes == "all" else ["ground_truth"]
    last = args.first + args.maps
    with tempfile.TemporaryDirectory() as folder:  # only the episodes' specs are wanted
        if args.maps_dir is None:
            where = dict(generate=last, size_m=DEFAULT_SIZE_M)
        else:
            where = dict(maps_dir=args.maps_dir, first=args.dir_first, count=last)
        ev = _core.Evaluation(folder, ["nearest"], [], **where, agents=AGENTS, seed=0)
        specs = [ev.spec(m) for m in range(args.first, last)]
    chosen, alone = Counter(), Counter()
    rows = []
    for m, spec in zip(range(args.first, last), specs, strict=True):
        # Sample 0 is the episode's own planner seed; the others are further draws.
        seeds = [None] + [(spec["seed"] + 7919 * k) % 2**64 for k in range(1, args.samples)]
        metrics = run_episode(episode_from_spec(spec), args, names, seeds, chosen, alone)
        rows.append(metrics)
        print(
            f"map {m}: D_max {metrics['d_max']:.2f} m, success {metrics['success']}, "
            f"steps {metrics['steps']}, {metrics['plan_ms_per_step']:.1f} ms/step",
            flush=True,
        )
    d_max = np.array([r["d_max"] for r in rows])
    done = sum(bool(r["success"]) for r in rows)
    form = ("solo" if args.solo else "team") + (", blind roll-outs" if args.blind else "")
    print(
        f"{args.classes} demonstrators x{args.samples} ({form}), {args.selector}, {args.score} score: "
        f"maps {args.first}-{last - 1}, {done}/{args.maps} finished, mean D_max {d_max.mean():.1f} m"
    )
    decisions, lone = sum(chosen.values()), sum(alone.values())
    print(f"agent decisions {decisions}, alone {lone / decisions:.3f}")
    print("chosen (all):   " + ", ".join(f"{s} {chosen[s] / decisions:.3f}" for s in names))
    print("chosen (alone): " + ", ".join(f"{s} {alone[s] / max(lone, 1):.3f}" for s in names))


if __name__ == "__main__":
    main()
