"""``pcdp-explore``: one multi-agent episode with a trained policy, beside a classical planner.

Every step each agent's two observation frames go through the policy, which proposes K candidate
trajectories per agent (PCDP: one per planner id; DARE: K unconditioned samples); the team then
selects one per agent in coordination groups and every agent executes the first move of its
choice. ``--method`` is a learned preset or spec (``pcdp methods`` lists them); the episode runs
in Rust (``pcdp._core.Driver``, no torch), with the models index of ``models/`` unless
``--checkpoint`` names a model file.

    pcdp-explore --generate 0 --agents 4 --gif pcdp_run.gif
    pcdp-explore --method pcdp-rerank --generate 3 --compare tare --log run.mcap --json

prints a short table of the episode and of ``--compare`` (default ``nearest``) on the same map and
start nodes, and one line that compares them; ``--json`` prints every metric of both as JSON.
"""

from __future__ import annotations

import argparse
import os
import time
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

from ..constants import DEFAULT_SIZE_M
from ..pipes import quiet_broken_pipe
from . import AGENTS, SEED, STEPS, command_parser, int_range, print_json_result

if TYPE_CHECKING:
    import numpy as np

    from .._core import Episode

#: The method ``pcdp-explore`` and ``make run`` use by default (our best PCDP row).
DEFAULT_METHOD = "pcdp-gain"


def parse_args(argv: Sequence[str] | None = None) -> argparse.Namespace:
    """The command line of ``pcdp-explore`` (``--help`` lists every option with its default)."""
    p = command_parser("pcdp-explore", __doc__, readable_defaults=True)
    p.add_argument(
        "--checkpoint",
        default=None,
        help="model file in place of the model of --method",
    )
    src = p.add_mutually_exclusive_group()
    src.add_argument("--map", help="a DARE-format map file")
    src.add_argument("--generate", type=SEED, default=0, help="seed of a generated map")
    p.add_argument("--size-m", type=float, default=DEFAULT_SIZE_M, help="side of a generated map")
    p.add_argument("--agents", type=AGENTS, default=4, help="agents in the team")
    p.add_argument("--seed", type=SEED, default=0, help="episode and noise seed")
    p.add_argument(
        "--max-steps", type=STEPS, default=None, help="decision limit (default: 128/256 by map size)"
    )
    p.add_argument(
        "--method", default=DEFAULT_METHOD, help="learned preset or spec (`pcdp methods` lists them)"
    )
    p.add_argument("--sampler", default="ddim:10", help="reverse process: ddim:N or ddpm:N")
    p.add_argument(
        "--compare", default="nearest", help="classical planner run on the same episode ('' for none)"
    )
    p.add_argument("--gif", default=None, help="write the run as an animated GIF here")
    p.add_argument(
        "--log",
        default=None,
        metavar="RUN.mcap",
        help="write the run as an MCAP log Foxglove opens (docs/foxglove_layout.json), candidates included",
    )
    p.add_argument(
        "--log-start",
        type=int_range(0, 2**32 - 1),
        default=None,
        metavar="UNIX_S",
        help="count the log's times from this Unix time (whole seconds) instead of the wall clock at the "
        "start of the run: two runs of one seed then write the same bytes",
    )
    p.add_argument("--physics", action="store_true", help="drive every hop with mecanum robots under rapier")
    p.add_argument("--json", action="store_true", help="print every metric as JSON in place of the table")
    p.add_argument(
        "--recovery",
        type=STEPS,
        default=None,
        metavar="W",
        help="stall recovery, as pcdp-eval --recovery: after W decisions in which no node with utility was "
        "used up every agent follows its guidepost for W decisions (default: off, the paper's configuration)",
    )
    return p.parse_args(argv)


def run(args: argparse.Namespace) -> dict[str, Any]:
    """The episode of ``args``; returns ``{method: metrics, compare: metrics}``."""
    from .. import _core
    from ..gif import GifRecorder
    from ..runtime import models_dir

    for out in (args.gif, args.log):
        for given in (args.map, args.checkpoint):
            if out and given and os.path.exists(out) and os.path.samefile(out, given):
                raise ValueError(f"{out}: is an input of this run ({given}); write it elsewhere")
    driver = _core.Driver(
        args.method, args.agents, args.sampler, args.seed, str(models_dir()), args.checkpoint
    )
    if args.compare and args.compare not in _core.PLANNER_NAMES:
        raise ValueError(
            f"--compare {args.compare!r}: not a planner; known: {', '.join(_core.PLANNER_NAMES)}"
        )
    m = _core.Map.load(args.map) if args.map else _core.Map.generate(args.size_m, args.generate)

    def new_episode() -> Episode:
        return _core.Episode(
            m,
            agents=args.agents,
            seed=args.seed,
            max_steps=args.max_steps,
            physics=args.physics,
            recovery=args.recovery,
        )

    episode = new_episode()
    recorder = GifRecorder() if args.gif else None
    log = _core.EpisodeLog(args.log, args.agents, args.log_start) if args.log else None
    if log is not None:
        log.record(episode)

    def on_step(ep: Episode, cells: list[tuple[int, int]], candidates: np.ndarray, chosen: list[int]) -> None:
        if recorder is not None:
            recorder.add(ep, cells, candidates, chosen)
        if log is not None:
            log.record(ep, candidates=candidates, chosen=list(chosen), cells_before=list(cells))

    t = time.perf_counter()
    while not episode.finished:
        cells = episode.agent_cells
        candidates, chosen = driver.step(episode)
        on_step(episode, cells, candidates, chosen)
    result: dict[str, Any] = {args.method: episode.metrics(), "wall_s": time.perf_counter() - t}
    if args.compare:  # the same episode, built now: its wall_s measures this row alone
        result[args.compare] = new_episode().run_planner(args.compare)
    if recorder is not None:
        result["gif"] = str(recorder.save(args.gif))
    if log is not None:
        log.finish(episode)
        result["log"] = args.log
    return result


def table(result: dict[str, Any], args: argparse.Namespace) -> str:
    """The human output of ``pcdp-explore``: what ran, one row per method (success, decisions,
    D_max, D_sum, explored) and one line comparing the method with ``--compare``."""
    where = f"map {args.map}" if args.map else f"generated map {args.generate} ({args.size_m:g} m)"
    lines = [
        f"{args.agents} agents on {where}, seed {args.seed}",
        f"{'method':<26} {'success':>8} {'steps':>6} {'D_max':>8} {'D_sum':>8} {'explored':>9}",
    ]
    rows = [name for name in (args.method, args.compare) if name]
    for name in rows:
        m = result[name]
        lines.append(
            f"{name:<26} {'yes' if m['success'] else 'no':>8} {m['steps']:>6} {m['d_max']:>8.1f} "
            f"{m['d_sum']:>8.1f} {100 * m['explored_rate']:>8.0f}%"
        )
    if len(rows) == 2:
        ours, theirs = result[rows[0]]["d_max"], result[rows[1]]["d_max"]
        gap = f"{abs(theirs - ours):.1f} m {'shorter' if ours < theirs else 'longer'} than"
        lines.append(f"{rows[0]}'s makespan (D_max) is {gap if ours != theirs else 'as long as'} {rows[1]}'s")
    for key, what in (("gif", "the run drawn to"), ("log", "the Foxglove log in")):
        if key in result:
            lines.append(f"{what} {result[key]}")
    return "\n".join(lines)


@quiet_broken_pipe
def main(argv: Sequence[str] | None = None) -> int:
    """``pcdp-explore``: one episode with a method beside a classical planner; prints both as a
    short table (``--json``: every metric as JSON)."""
    args = parse_args(argv)
    return print_json_result("pcdp-explore", run, args, None if args.json else lambda r: table(r, args))


if __name__ == "__main__":
    raise SystemExit(main())
