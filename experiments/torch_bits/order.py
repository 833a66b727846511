"""The order in which a torch CPU operation sums its terms, read off its results.

A sum of ``n`` ones with ``+2**30`` at position ``i`` and ``-2**30`` at ``j`` loses every one that
is added while the two large terms are apart and keeps the others, so the result tells how many
terms the smallest sub-sum holding both ``i`` and ``j`` has; all pairs give the summation tree
(the idea of FPRev, Xie et al. 2024). How this project found MKL's, ATen's and oneDNN's orders
(docs/results.md, "Parity with torch").

Usage: .venv/bin/python experiments/torch_bits/order.py   (prints the trees of a few products)
"""

from __future__ import annotations

import itertools
import os

# torch's AVX2 kernels, the ones the runtime follows (as tests/python/conftest.py pins them).
os.environ.setdefault("ATEN_CPU_CAPABILITY", "avx2")
os.environ.setdefault("ONEDNN_MAX_CPU_ISA", "AVX2")

import numpy as np  # noqa: E402
import torch  # noqa: E402
import torch.nn.functional as F  # noqa: E402

BIG = 2.0**30


def subsum_sizes(total, n: int, slots: int) -> dict[tuple[int, int], int]:
    """For every pair of positions, the size of the smallest sub-sum holding both. ``total``
    maps ``[slots, n]`` rows of terms to their ``slots`` sums, as the operation under study."""
    pairs = list(itertools.combinations(range(n), 2))
    size = {}
    for start in range(0, len(pairs), slots):
        chunk = pairs[start : start + slots]
        terms = np.ones((slots, n), np.float32)
        for s, (i, j) in enumerate(chunk):
            terms[s, i], terms[s, j] = BIG, -BIG
        sums = total(terms)
        for s, (i, j) in enumerate(chunk):
            size[(i, j)] = n - int(sums[s])
    return size


def tree(total, n: int, slots: int) -> str:
    """The summation tree of ``n`` terms, e.g. ``((0+1)+(2+3))``."""
    group = {i: frozenset([i]) for i in range(n)}
    text = {frozenset([i]): str(i) for i in range(n)}
    for (i, j), _ in sorted(subsum_sizes(total, n, slots).items(), key=lambda kv: kv[1]):
        a, b = group[i], group[j]
        if a is b:
            continue
        merged = a | b
        text[merged] = f"({text[a]}+{text[b]})"
        for k in merged:
            group[k] = merged
    return text[group[0]]


def linear(out: int, inp: int, rows: int) -> str:
    """``F.linear``'s order over its inputs (a row of ``rows``, ``out`` outputs)."""

    def total(terms: np.ndarray) -> np.ndarray:
        x = torch.ones(rows, inp)
        return F.linear(x, torch.from_numpy(terms.copy()), torch.zeros(out))[0].numpy()

    return tree(total, inp, out)


if __name__ == "__main__":
    torch.set_num_threads(1)
    for out, inp, rows in [(64, 16, 216), (10, 16, 216), (64, 16, 1), (64, 16, 3)]:
        print(f"F.linear {rows} rows x {inp} inputs -> {out} outputs:", linear(out, inp, rows))
