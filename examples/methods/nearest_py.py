"""The ``nearest`` planner written in Python through the :mod:`pcdp.user` protocol: each agent
walks the shortest path to the nearest node with utility; agents choose in index order and skip
targets claimed by an earlier agent this step (when every useful node is claimed an agent takes
its nearest anyway); ties go to the smaller node index. It makes the same moves as the built-in
``nearest`` (tests/python/test_user_methods.py checks D_max episode by episode).

    pcdp-eval --generate 5 --methods nearest,py:examples/methods/nearest_py.py:Method --out runs/py
"""

from __future__ import annotations

import math

import numpy as np

from pcdp import TeamView
from pcdp.user import path_to, shortest_paths


class Method:
    """Nearest frontier, one path per agent."""

    name = "nearest_py"

    def plan(self, view: TeamView) -> list[list[int]]:
        useful = np.flatnonzero(view.utility > 0).tolist()
        claimed: list[int] = []
        paths = []
        for at in view.agents.tolist():
            dist, prev = shortest_paths(view, at)
            reachable = [t for t in useful if math.isfinite(dist[t])]
            free = [t for t in reachable if t not in claimed]
            # min() keeps the first of equal distances: the smaller index.
            target = min(free or reachable, key=lambda t: dist[t], default=None)
            if target is None:
                paths.append([at])
                continue
            claimed.append(target)
            paths.append(path_to(prev, at, target))
        return paths
