"""The diffusion rows of one table run with several sampling seeds (``pcdp-eval --sampling-seed``).

    .venv/bin/python experiments/across_seeds.py FOLDER FOLDER ... [--vs A:B,...] [--against F,F]
    # e.g. runs/gen140 runs/gen140-sampling1 runs/gen140-sampling2 --vs pcdp-rerank:dare-rerank
    # runs/rust-gen140 runs/rust-gen140-sampling1 runs/rust-gen140-sampling2 \
    #     --against runs/gen140,runs/gen140-sampling1,runs/gen140-sampling2

Reads each folder's ``results.csv`` (the same maps and starts in every folder; ``pcdp-eval``
checks that per folder, this checks that the maps and seeds agree). Per method: mean D_max and
unfinished episodes per folder, and the mean over folders. Per pair ``A:B`` (default: the paper's
pcdp-rerank:dare-rerank and dare-rerank:dare-independent): the paired difference of D_max per
folder and of the per-map mean over folders, with its standard error over maps and the number of
maps on which A is lower. With ``--against`` (other folders of the same maps and starts, e.g.
another implementation's): per method in both, the paired difference of the per-map means over
each set's folders.
"""

import argparse
import csv
from pathlib import Path

import numpy as np

PAPER_PAIRS = "pcdp-rerank:dare-rerank,dare-rerank:dare-independent"


def load(folder: Path) -> dict[str, dict[int, dict[str, str]]]:
    """``results.csv`` of ``folder`` as method -> map index -> row."""
    rows: dict[str, dict[int, dict[str, str]]] = {}
    with open(folder / "results.csv", newline="") as f:
        for row in csv.DictReader(f):
            rows.setdefault(row["method"], {})[int(row["map_index"])] = row
    return rows


def d_max(rows: dict[int, dict[str, str]], maps: list[int]) -> np.ndarray:
    return np.array([float(rows[m]["d_max"]) for m in maps])


def paired(label: str, diff: np.ndarray) -> str:
    se = diff.std(ddof=1) / np.sqrt(len(diff))
    return f"{label} {diff.mean():+.1f} m (s.e. {se:.1f}, lower on {(diff < 0).sum()})"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("folders", nargs="+", type=Path)
    p.add_argument("--vs", default=PAPER_PAIRS, help="comma-separated A:B method pairs")
    p.add_argument("--against", default="", help="comma-separated folders to compare with")
    args = p.parse_args()
    others = [load(Path(f)) for f in filter(None, args.against.split(","))]
    tables = [load(f) for f in args.folders]
    methods = [m for m in tables[0] if all(m in t for t in tables)]
    maps = sorted(set.intersection(*(set(t[m]) for t in tables for m in methods)))
    for i in maps:
        episodes = {(t[m][i]["map"], t[m][i]["seed"]) for t in tables for m in methods}
        if len(episodes) != 1:
            raise SystemExit(f"map index {i}: the folders hold different episodes {sorted(episodes)}")
    print(f"{len(args.folders)} folders, {len(maps)} maps in all of them")
    for m in methods:
        means = [d_max(t[m], maps).mean() for t in tables]
        unfinished = [sum(t[m][i]["success"] != "true" for i in maps) for t in tables]
        per = ", ".join(f"{x:.1f} ({u})" for x, u in zip(means, unfinished, strict=True))
        print(f"{m}: D_max per folder (unfinished) {per}; over folders {np.mean(means):.1f} m")
    for pair in filter(None, args.vs.split(",")):
        a, b = pair.split(":")
        if a not in methods or b not in methods:
            print(f"{pair}: not in every folder")
            continue
        diffs = [d_max(t[a], maps) - d_max(t[b], maps) for t in tables]
        per = "; ".join(paired(str(f), d) for f, d in zip(args.folders, diffs, strict=True))
        print(f"{a} - {b}: {per}; {paired('over folders', np.mean(diffs, axis=0))}")
    for m in [m for m in methods if others and all(m in t for t in others)]:
        if any(set(maps) - set(t[m]) for t in others):
            raise SystemExit(f"{m}: --against folders lack some of the maps")
        mine = np.mean([d_max(t[m], maps) for t in tables], axis=0)
        theirs = np.mean([d_max(t[m], maps) for t in others], axis=0)
        print(f"{m}: these folders - --against folders, per-map means: {paired('', mine - theirs)}")


if __name__ == "__main__":
    main()
