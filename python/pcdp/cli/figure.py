"""``pcdp-figure diversity``: the paper's diversity figure, from one observation.

Left, the eight planner-conditioned trajectories of the PCDP model (one per planner id, each in
its planner's colour, named in the legend); right, eight unconditioned samples of the DARE model
from the same observation and noise seed; both over the belief map around the agent (unknown
grey, free white, walls black, frontier points orange). The agent first explores ``--warmup``
steps with ``nearest`` so that the belief has structure. It also prints how diverse each set is:
distinct trajectories and the mean distance between their end points. The models are sampled by
the Rust runtime (:class:`pcdp.Policy`): the figure needs no torch.

    pcdp-figure diversity --generate 3 --warmup 12 --out docs/diversity.png
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image, ImageDraw

from ..config import PLANNERS
from ..constants import CELL_SIZE_M, DEFAULT_SIZE_M
from ..gif import BELIEF_GREY, trajectory_cells
from ..pipes import quiet_broken_pipe
from . import SEED, command_parser, int_range

#: Largest side of one panel in pixels (``--window-m`` / ``CELL_SIZE_M`` x ``--scale``).
MAX_PANEL_PX = 8192

#: One colour per planner id (the eight demonstrator classes), also used for the DARE samples.
PLANNER_COLOURS = [
    (220, 50, 47),
    (38, 139, 210),
    (133, 153, 0),
    (211, 54, 130),
    (181, 137, 0),
    (42, 161, 152),
    (108, 113, 196),
    (203, 75, 22),
]


def diversity(start: tuple[int, int], candidates: np.ndarray) -> dict[str, float]:
    """Distinct trajectories among ``candidates [K, T, 2]`` and the mean distance (m) between
    their end points (over all pairs)."""
    ends = [trajectory_cells(start, c)[-1] for c in candidates]
    pairs = list(itertools.combinations(ends, 2))
    mean = float(np.mean([np.hypot(a[0] - b[0], a[1] - b[1]) for a, b in pairs])) if pairs else 0.0
    return {"distinct": len({c.tobytes() for c in candidates}), "mean_end_distance_m": mean * CELL_SIZE_M}


def draw_panel(
    belief: np.ndarray,
    frontiers: Sequence[tuple[int, int]],
    start: tuple[int, int],
    candidates: np.ndarray,
    title: str,
    labels: Sequence[str] | None,
    window_cells: int,
    scale: int,
) -> Image.Image:
    """One panel: the belief cropped to ``window_cells`` around ``start``, every candidate a line
    in its colour, the agent a black disc, ``title`` above and ``labels`` as a legend."""
    h, w = belief.shape
    half = window_cells // 2
    x0, y0 = max(0, start[0] - half), max(0, start[1] - half)
    x1, y1 = min(w, x0 + window_cells), min(h, y0 + window_cells)
    x0, y0 = max(0, x1 - window_cells), max(0, y1 - window_cells)
    crop = BELIEF_GREY[belief[y0:y1, x0:x1]]
    img = Image.fromarray(crop, mode="L").convert("RGB")
    img = img.resize((img.width * scale, img.height * scale), Image.Resampling.NEAREST)
    draw = ImageDraw.Draw(img)

    def xy(c: tuple[int, int]) -> tuple[float, float]:
        return ((c[0] - x0 + 0.5) * scale, (c[1] - y0 + 0.5) * scale)

    for f in frontiers:
        if x0 <= f[0] < x1 and y0 <= f[1] < y1:
            x, y = xy(f)
            draw.rectangle((x - 1, y - 1, x + 1, y + 1), fill=(255, 140, 0))
    for k, offsets in enumerate(candidates):
        colour = PLANNER_COLOURS[k % len(PLANNER_COLOURS)]
        points = [xy(c) for c in trajectory_cells(start, offsets)]
        draw.line(points, fill=colour, width=3)
        x, y = points[-1]
        draw.ellipse((x - 4, y - 4, x + 4, y + 4), fill=colour)
    x, y = xy(start)
    draw.ellipse((x - 6, y - 6, x + 6, y + 6), fill=(0, 0, 0))
    top = 18
    legend = 14 * len(labels) + 6 if labels else 0
    out = Image.new("RGB", (img.width, img.height + top + legend), (255, 255, 255))
    out.paste(img, (0, top))
    d = ImageDraw.Draw(out)
    d.text((4, 3), title, fill=(0, 0, 0))
    for k, label in enumerate(labels or []):
        yk = top + img.height + 4 + 14 * k
        d.rectangle((6, yk + 3, 18, yk + 9), fill=PLANNER_COLOURS[k % len(PLANNER_COLOURS)])
        d.text((24, yk), label, fill=(0, 0, 0))
    return out


def diversity_figure(args: argparse.Namespace) -> dict[str, Any]:
    """Builds the figure of ``args`` (see :func:`parse_args`), writes ``args.out``; returns the
    diversity numbers of both sets."""
    from .. import _core
    from ..runtime import Policy, model_file

    sampler = f"{args.sampler[0]}:{args.sampler[1]}"
    pcdp_file, dare_file = model_file(args.pcdp_model), model_file(args.dare_model)
    pcdp, dare = Policy.load(pcdp_file, sampler), Policy.load(dare_file, sampler)
    if not pcdp.config["condition_on_planner"]:
        raise ValueError(f"{pcdp_file}: not planner-conditioned (the left panel needs planner ids)")
    m = _core.Map.load(args.map) if args.map else _core.Map.generate(args.size_m, args.generate)
    ep = _core.Episode(m, agents=1, seed=args.seed)
    for _ in range(args.warmup):
        if ep.finished:
            break
        ep.step_planner("nearest")
    if ep.finished:
        raise ValueError(f"the episode finished within --warmup {args.warmup} steps; use fewer")
    obs = ep.observe()
    start = ep.agent_cells[0]
    planners = len(pcdp.config["planners"])
    sets = {
        "pcdp": pcdp.planner_candidates(obs, seed=args.seed)[0],
        "dare": dare.unconditioned_candidates(obs, k=planners, seed=args.seed)[0],
    }
    belief = np.asarray(ep.belief())
    frontiers = ep.frontier_cells()
    window = round(args.window_m / CELL_SIZE_M)
    left = draw_panel(
        belief, frontiers, start, sets["pcdp"], "PCDP: one trajectory per planner id",
        list(PLANNERS[: len(sets["pcdp"])]),
        window, args.scale,
    )  # fmt: skip
    right = draw_panel(
        belief, frontiers, start, sets["dare"], "DARE: eight unconditioned samples",
        [f"sample {k}" for k in range(len(sets["dare"]))], window, args.scale,
    )  # fmt: skip
    fig = Image.new("RGB", (left.width + right.width + 12, max(left.height, right.height)), (255, 255, 255))
    fig.paste(left, (0, 0))
    fig.paste(right, (left.width + 12, 0))
    out = Path(args.out)
    tmp = out.with_name(out.name + ".partial")
    try:
        fig.save(tmp, format="PNG")
        os.replace(tmp, out)
    finally:
        tmp.unlink(missing_ok=True)
    return {
        "out": str(out),
        "step": ep.steps,
        "pcdp": diversity(start, sets["pcdp"]),
        "dare": diversity(start, sets["dare"]),
    }


def parse_args(argv: Sequence[str] | None = None) -> argparse.Namespace:
    """The command line of ``pcdp-figure`` (``--help`` lists every option with its default)."""
    from ..evaluate import parse_sampler

    p = command_parser("pcdp-figure", __doc__, readable_defaults=True)
    p.add_argument("figure", choices=["diversity"], help="which figure")
    src = p.add_mutually_exclusive_group()
    src.add_argument("--map", help="a DARE-format map file")
    src.add_argument("--generate", type=SEED, default=0, help="seed of a generated map")
    p.add_argument("--size-m", type=float, default=DEFAULT_SIZE_M, help="side of a generated map")
    p.add_argument(
        "--warmup", type=int_range(0, 1_000_000), default=12, help="steps of nearest before the observation"
    )
    p.add_argument("--seed", type=SEED, default=0, help="episode and noise seed")
    p.add_argument("--sampler", type=parse_sampler, default="ddim:10", help="ddim:N or ddpm:N")
    p.add_argument("--pcdp-model", default="pcdp", help="PCDP model: a models-index name or a checkpoint")
    p.add_argument("--dare-model", default="dare", help="DARE model: a models-index name or a checkpoint")
    p.add_argument("--window-m", type=float, default=48.0, help="side of the area shown, metres")
    p.add_argument("--scale", type=int_range(1, 64), default=4, help="pixels per cell")
    p.add_argument("--out", default="diversity.png", help="PNG to write")
    return p.parse_args(argv)


@quiet_broken_pipe
def main(argv: Sequence[str] | None = None) -> int:
    """``pcdp-figure``: writes the figure and prints its numbers as JSON; returns the exit status."""
    from .. import _core

    args = parse_args(argv)
    if not 0 < args.window_m <= 1000 or round(args.window_m / CELL_SIZE_M) * args.scale > MAX_PANEL_PX:
        print(
            f"pcdp-figure: --window-m must be in (0, 1000] metres and --window-m / {CELL_SIZE_M} m x --scale "
            f"at most {MAX_PANEL_PX} pixels, got {args.window_m} m at scale {args.scale}",
            file=sys.stderr,
        )
        return 2
    try:
        result = diversity_figure(args)
    except (OSError, ValueError, _core.MapError) as e:
        print(f"pcdp-figure: {e}", file=sys.stderr)
        return 2
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
