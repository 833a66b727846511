#!/usr/bin/env python3
"""Plain-Python reference of the paper's joint reranking, implemented literally.

Usage: plain_rerank.py INSTANCE.json [REPEATS]

The instance is {"agents": [[{"cells": [[x, y], ...], "travel": f}, ...], ...]}
(one list of candidates per agent of a single coordination group). Every joint
combination is enumerated with itertools.product; its score is
1.0 * (sum over agent pairs of |cells_i & cells_j|) + 0.02 * (sum of travel).
The first minimum in product order (the lexicographically smallest
combination) wins. Prints {"best": [...], "score": f, "seconds_per_group": f}.
"""

import itertools
import json
import sys
import time

LAMBDA_OVERLAP = 1.0
LAMBDA_TRAVEL = 0.02


def rerank(agents):
    best, best_score = None, float("inf")
    for combo in itertools.product(*[range(len(a)) for a in agents]):
        cands = [agents[i][c] for i, c in enumerate(combo)]
        overlap = 0
        for i in range(len(cands)):
            for j in range(i + 1, len(cands)):
                overlap += len(cands[i]["cells"] & cands[j]["cells"])
        travel = sum(c["travel"] for c in cands)
        score = LAMBDA_OVERLAP * overlap + LAMBDA_TRAVEL * travel
        if score < best_score:
            best, best_score = list(combo), score
    return best, best_score


def main():
    with open(sys.argv[1]) as f:
        data = json.load(f)
    repeats = int(sys.argv[2]) if len(sys.argv) > 2 else 1
    agents = [
        [{"cells": {tuple(c) for c in cand["cells"]}, "travel": cand["travel"]} for cand in agent]
        for agent in data["agents"]
    ]
    start = time.perf_counter()
    for _ in range(repeats):
        best, score = rerank(agents)
    elapsed = (time.perf_counter() - start) / repeats
    print(json.dumps({"best": best, "score": score, "seconds_per_group": elapsed}))


if __name__ == "__main__":
    main()
