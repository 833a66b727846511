"""Helpers of the torch-side analyses (``pcdp-dagger``, ``pcdp-figure``, ``experiments/``):
the ``--sampler`` parser, an episode rebuilt from ``Evaluation.spec``, the sampler seed of an
episode and a file's SHA-256. ``pcdp-eval`` itself runs in Rust (``pcdp._core.Evaluation``).
"""

from __future__ import annotations

import argparse
import hashlib
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from ._core import Episode

#: ``--sampler`` values: DDIM with few steps (fast) or the paper's DDPM-100.
SAMPLERS = {"ddim": "ddim", "ddpm": "ddpm"}


def parse_sampler(text: str) -> tuple[str, int]:
    """``ddim:10`` -> ("ddim", 10)."""
    name, _, steps = text.partition(":")
    if name not in SAMPLERS or not steps.isdigit() or not 1 <= int(steps) <= 100:
        raise argparse.ArgumentTypeError(f"sampler must be ddim:N or ddpm:N (N in 1..=100), got {text!r}")
    return name, int(steps)


def episode_from_spec(spec: dict[str, Any]) -> Episode:
    """The episode that ``Evaluation.spec`` describes, rebuilt (in any process)."""
    from . import _core

    if spec["map_file"] is not None:
        m = _core.Map.load(spec["map_file"])
    else:
        m = _core.Map.generate(spec["size_m"], spec["map_seed"])
    return _core.Episode(
        m,
        agents=spec["agents"],
        seed=spec["seed"],
        max_steps=spec["max_steps"],
        physics=spec["physics"],
        recovery=spec.get("recovery"),
    )


def sampler_seed(spec: dict[str, Any]) -> int:
    """The diffusion sampler's seed of an episode: its seed plus the spec's ``sampling_seed``
    (``pcdp-eval --sampling-seed``; 0 if absent), modulo 2**64."""
    return (spec["seed"] + spec.get("sampling_seed", 0)) % 2**64


def sha256(path: str | Path) -> str:
    """The hex SHA-256 of a file (a model's identity in ``pcdp_eval.json``)."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()
