"""DAgger for the exploration policies: demonstrations from the states a learned policy reaches.

Behaviour cloning trains on the demonstrators' own states; in closed loop a policy drifts to
states they never visit (in this project: the end of an episode, where a team circles the mouth
of the last unexplored corridor) and nothing in its data says what to do there. DAgger (Ross,
Gordon and Bagnell, 2011) runs the learned policy and asks the demonstrator at the states it
reaches. Here a learned method (a method spec or preset, sampled by the Rust runtime:
``pcdp._core.Driver``, no torch) drives each episode; once the belief is
``from_explored`` explored, every ``every`` decisions a demonstrator takes over a *copy* of the
episode and drives it to its end, and that take-over is recorded as a demonstration episode of
its own (``pcdp._core.DemoFile``: the same MCAP schema as ``pcdp demos``, so ``pcdp-train`` reads
it beside the original demonstrations). The learned policy itself drives on; the demonstrators
of successive take-overs cycle through ``experts`` (with the eight demonstrator classes, each
take-over trains the condition of its own class).

One file ``dagger-NNNNNN.mcap`` per learned episode, and after it a ``dagger-NNNNNN.json`` with the
learned episode's metrics and the take-overs: a run resumes at the first episode without one.
Episode indices in the files are ``INDEX_BASE * (seed + 1) + take-over`` with the learned
episode's seed, so runs with disjoint seeds can share a training folder (a reader keeps one
episode per index), apart from ``pcdp demos`` runs (indices below ``INDEX_BASE``).
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .config import planner_list

if TYPE_CHECKING:
    import numpy as np

    from ._core import Episode

#: Take-over ``k`` of the learned episode with seed ``s`` has index ``INDEX_BASE * (s + 1) + k``.
INDEX_BASE = 1_000_000


@dataclass(frozen=True)
class TakeOvers:
    """When demonstrators take over and which ones."""

    #: Demonstrator classes, cycled through take-over by take-over.
    experts: tuple[str, ...] = ("ground_truth",)
    #: Explored fraction from which take-overs start.
    from_explored: float = 0.8
    #: Decisions between take-overs.
    every: int = 4
    #: Take-overs per learned episode at most.
    max_per_episode: int = 12

    def __post_init__(self) -> None:
        object.__setattr__(self, "experts", planner_list(self.experts, "experts"))
        if not self.experts:
            raise ValueError("take-overs need at least one demonstrator class")
        if not 0.0 <= self.from_explored <= 1.0:
            raise ValueError(f"from_explored must be in [0, 1], got {self.from_explored!r}")
        if not 1 <= self.max_per_episode < INDEX_BASE:
            raise ValueError(f"max_per_episode must be in 1..{INDEX_BASE - 1}, got {self.max_per_episode}")
        if self.every < 1:
            raise ValueError(f"every must be >= 1, got {self.every}")


@dataclass(frozen=True)
class LearnedEpisode:
    """One episode the learned method drives: its map and seed."""

    index: int
    map_file: str | None
    generated: tuple[int, float] | None
    seed: int

    def build(self, agents: int, max_steps: int | None) -> Episode:
        """The ``pcdp._core.Episode`` at its start."""
        from . import _core

        if self.map_file is not None:
            m = _core.Map.load(self.map_file)
        elif self.generated is not None:
            seed, size_m = self.generated
            m = _core.Map.generate(size_m, seed)
        else:
            raise ValueError(f"learned episode {self.index} names neither a map file nor a generated map")
        return _core.Episode(m, agents=agents, seed=self.seed, max_steps=max_steps)


def episode_paths(out: Path, index: int) -> tuple[Path, Path]:
    """The demonstration file and the record of learned episode ``index``."""
    return out / f"dagger-{index:06d}.mcap", out / f"dagger-{index:06d}.json"


def run_learned_episode(
    method: str,
    sampler: str,
    spec: LearnedEpisode,
    take_overs: TakeOvers,
    out: Path,
    agents: int,
    max_steps: int | None = None,
    metadata: dict[str, str] | None = None,
    models: str | None = None,
) -> dict[str, Any]:
    """Drives ``spec`` with ``method`` (a method spec or preset name) sampling with ``sampler``
    from the noise stream of the episode's seed (model names: the models index in ``models``,
    default ``$PCDP_MODELS`` else ``./models``), and records the take-overs into its file; writes
    and returns its record (the learned episode's metrics and each take-over's outcome)."""
    from . import _core

    mcap, record = episode_paths(out, spec.index)
    demo = _core.DemoFile(str(mcap), metadata or {})
    map_file = None if spec.map_file is None else Path(spec.map_file).name
    taken: list[dict[str, Any]] = []
    last = [-take_overs.every]

    def on_step(
        episode: Episode, cells: list[tuple[int, int]], candidates: np.ndarray, chosen: list[int]
    ) -> None:
        t = episode.steps
        if (
            episode.finished
            or len(taken) >= take_overs.max_per_episode
            or t - last[0] < take_overs.every
            or episode.metrics()["explored_rate"] < take_overs.from_explored
        ):
            return
        k = len(taken)
        expert = take_overs.experts[k % len(take_overs.experts)]
        outcome = demo.record(
            episode,
            expert,
            index=INDEX_BASE * (spec.seed + 1) + k,
            seed=spec.seed * 1009 + k,
            map_file=map_file,
            generated=spec.generated,
        )
        taken.append({"step": t, "expert": expert, **outcome})
        last[0] = t

    try:
        driver = _core.Driver(method, agents, sampler, spec.seed, models)
        episode = spec.build(agents, max_steps)
        while not episode.finished:
            cells = episode.agent_cells
            candidates, chosen = driver.step(episode)
            on_step(episode, cells, candidates, chosen)
        metrics = episode.metrics()
    finally:
        demo.close()
    result = {"episode": spec.index, "seed": spec.seed, "metrics": metrics, "take_overs": taken}
    tmp = record.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(result))
    os.replace(tmp, record)
    return result


def pending(out: Path, specs: Sequence[LearnedEpisode]) -> list[LearnedEpisode]:
    """The episodes of ``specs`` without a record in ``out`` (a resumed run runs only these)."""
    return [s for s in specs if not episode_paths(out, s.index)[1].exists()]


def summary(out: Path) -> dict[str, Any]:
    """Totals over the records in ``out``: learned episodes, how many finished, take-overs and
    their recorded agent steps."""
    records = [json.loads(p.read_text()) for p in sorted(out.glob("dagger-*.json"))]
    take = [t for r in records for t in r["take_overs"]]
    return {
        "episodes": len(records),
        "finished": sum(bool(r["metrics"]["success"]) for r in records),
        "take_overs": len(take),
        "take_over_steps": sum(t["steps"] for t in take),
        "take_overs_finished": sum(bool(t["success"]) for t in take),
    }
