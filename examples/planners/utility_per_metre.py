"""A planner of one's own, in about 30 lines: each agent heads for the frontier node with the most
utility per metre of travel (utility / (distance + 4 m)), skipping targets an earlier agent took
this step. A demonstrator for ``pcdp-demos`` and a row for ``pcdp-eval`` (see docs/tutorial.md):

    pcdp-demos --generate 10 --planners nearest,py:examples/planners/utility_per_metre.py:Planner ...
    pcdp-eval --generate 5 --methods nearest,py:examples/planners/utility_per_metre.py:Planner ...
"""

from __future__ import annotations

import math

from pcdp import TeamView
from pcdp.user import path_to, shortest_paths


class Planner:
    """Frontier choice by utility per metre."""

    name = "utility_per_metre"

    def plan(self, view: TeamView) -> list[list[int]]:
        utility = view.utility.tolist()
        claimed: set[int] = set()
        paths = []
        for at in view.agents.tolist():
            dist, prev = shortest_paths(view, at)
            options = [t for t, u in enumerate(utility) if u > 0 and math.isfinite(dist[t])]
            score = {t: utility[t] / (dist[t] + 4.0) for t in options}
            free = [t for t in options if t not in claimed]
            target = max(free or options, key=score.__getitem__, default=None)
            if target is None:
                paths.append([at])
                continue
            claimed.add(target)
            paths.append(path_to(prev, at, target))
        return paths
