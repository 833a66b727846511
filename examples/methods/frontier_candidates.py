"""A method that proposes and lets the team choose (the :mod:`pcdp.user` ``propose`` protocol):
each agent offers the paths to its four nearest frontier nodes, and the built-in joint selection
(the paper's exhaustive reranking in 25 m groups, score ``paper``: overlap plus travel) picks one
per agent, as it does for PCDP's diffusion candidates.

    pcdp-eval --generate 5 --methods nearest,py:examples/methods/frontier_candidates.py:Method --out runs/fc
"""

from __future__ import annotations

import math

from pcdp import TeamView
from pcdp.user import path_to, shortest_paths


class Method:
    """Four frontier candidates per agent, jointly selected."""

    selection = "joint"  # or "independent"
    score = "paper"  # or frontier_gain, coverage_tour, team_tour
    candidates = 4

    def propose(self, view: TeamView) -> list[list[list[int]]]:
        useful = [t for t, u in enumerate(view.utility.tolist()) if u > 0]
        out = []
        for at in view.agents.tolist():
            dist, prev = shortest_paths(view, at)
            nearest = sorted((t for t in useful if math.isfinite(dist[t])), key=lambda t: dist[t])
            out.append([path_to(prev, at, t) for t in nearest[: self.candidates]] or [[at]])
        return out
