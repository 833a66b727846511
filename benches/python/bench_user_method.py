"""The harness's own cost for a Python method (pcdp.user), per decision: the episodes' planning
time per step (``plan_ms_per_step``: building the TeamView, calling ``plan``, checking its paths)
minus the time the method spends in its own ``plan`` body, for a method that returns a fixed
valid move (every agent steps to its first neighbour, else stays); then nearest in Python
(examples/methods/nearest_py.py) against the Rust nearest on the same episodes.

    .venv/bin/python benches/python/bench_user_method.py --maps 5 --size-m 140 --agents 4
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from pcdp import _core
from pcdp.constants import DEFAULT_SIZE_M
from pcdp.user import run_episode

ROOT = Path(__file__).resolve().parents[2]


class FixedMove:
    """Every agent to its first neighbour (offset order), else stays; times its own work."""

    own_s = 0.0
    calls = 0

    def plan(self, view):
        t = time.perf_counter()
        paths = []
        for a in view.agents.tolist():
            row = view.neighbours[a]
            nxt = next((int(n) for n in row if n >= 0), a)
            paths.append([a, nxt] if nxt != a else [a])
        FixedMove.own_s += time.perf_counter() - t
        FixedMove.calls += 1
        return paths


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--maps", type=int, default=5)
    p.add_argument("--size-m", type=float, default=DEFAULT_SIZE_M)
    p.add_argument("--agents", type=int, default=4)
    p.add_argument("--out", default="/tmp/pcdp-bench-user-method")
    args = p.parse_args()
    methods = ["nearest", "fixed"]
    ev = _core.Evaluation(
        args.out, methods, external=["fixed"], generate=args.maps, size_m=args.size_m, agents=args.agents
    )
    spent, steps, own = 0.0, 0, 0.0
    for m in range(ev.maps):
        FixedMove.own_s, FixedMove.calls = 0.0, 0
        metrics = json.loads(run_episode(ev.spec(m), FixedMove, f"fixed on {ev.map_name(m)}"))
        spent += metrics["plan_ms_per_step"] * metrics["steps"]
        steps += metrics["steps"]
        own += FixedMove.own_s * 1e3
    harness = (spent - own) / steps
    print(
        f"fixed move: {steps} decisions, planning {spent / steps:.3f} ms/decision, of which the method's "
        f"own work {own / steps:.3f} ms: harness {harness:.3f} ms/decision"
    )
    nearest_py = f"py:{ROOT / 'examples/methods/nearest_py.py'}:Method"
    rust, py = [], []
    for m in range(ev.maps):
        started = time.perf_counter()
        a = json.loads(_core.run_episode(ev.spec(m), "nearest"))
        rust.append((a, time.perf_counter() - started))
        started = time.perf_counter()
        b = json.loads(run_episode(ev.spec(m), nearest_py, "nearest_py"))
        py.append((b, time.perf_counter() - started))
    same = all(
        a["d_max"] == b["d_max"] and a["steps"] == b["steps"] for (a, _), (b, _) in zip(rust, py, strict=True)
    )
    ms = [
        sum(x["plan_ms_per_step"] * x["steps"] for x, _ in r) / sum(x["steps"] for x, _ in r)
        for r in (rust, py)
    ]
    wall = [sum(w for _, w in r) for r in (rust, py)]
    print(
        f"nearest: Rust {ms[0]:.3f} ms/decision, Python {ms[1]:.3f} ms/decision ({ms[1] / ms[0]:.0f}x); "
        f"episodes {wall[0]:.2f} s against {wall[1]:.2f} s; identical D_max and steps on every map: {same}"
    )
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
