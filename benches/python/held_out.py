"""Command-line arguments shared by the policy benchmarks: a checkpoint and held-out maps."""

from __future__ import annotations

import argparse
from pathlib import Path

#: DARE's training maps beside the repository (``../shared``); 3901-4000 are the validation set.
DARE_TRAIN = Path(__file__).resolve().parents[3] / "shared/maps/dare-train"


def parser(description: str) -> argparse.ArgumentParser:
    """``--checkpoint``, ``--maps DIR``, ``--first``, ``--count`` (maps ``first .. first + count``)."""
    p = argparse.ArgumentParser(description=description)
    p.add_argument("--checkpoint", required=True)
    p.add_argument("--maps", type=Path, default=DARE_TRAIN, help="folder of numbered map files")
    p.add_argument("--first", type=int, default=3901, help="first map number (3901: validation)")
    p.add_argument("--count", type=int, default=20)
    return p
