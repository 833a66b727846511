"""The worker side of ``pcdp-eval`` (:mod:`pcdp.cli.eval`): one diffusion episode per task.

A worker process loads its models once (:func:`init_worker`); :func:`run_task` runs one
episode of a diffusion method (:mod:`pcdp.methods`) from the spec the Rust evaluation
(``pcdp._core.Evaluation``) gives it and returns its metrics as JSON. The same task body runs
in ``multiprocessing`` pools and as Ray tasks (:mod:`pcdp.cluster`). :func:`settings_mismatch`
decides whether a folder's finished results can be extended with the given models and sampler.
"""

from __future__ import annotations

import argparse
import hashlib
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from .methods import (
    DIFFUSION_METHODS,
    run_diffusion_episode,
)

#: ``--sampler`` values: DDIM with few steps (fast) or the paper's DDPM-100.
SAMPLERS = {"ddim": "ddim", "ddpm": "ddpm"}


def parse_sampler(text: str) -> tuple[str, int]:
    """``ddim:10`` -> ("ddim", 10)."""
    name, _, steps = text.partition(":")
    if name not in SAMPLERS or not steps.isdigit() or int(steps) < 1:
        raise argparse.ArgumentTypeError(f"sampler must be ddim:N or ddpm:N (N >= 1), got {text!r}")
    return name, int(steps)


# Worker state: the policies of this process, loaded once.
_POLICIES: dict[str, Any] = {}
_SETTINGS: dict[str, Any] = {}


def init_worker(
    models: dict[str, str], sampler: tuple[str, int], threads: int, compile: bool = False
) -> None:
    """Sets up a worker process: torch threads, the model files and sampler of its tasks, and
    whether its policies compile their denoising step."""
    import torch

    torch.set_num_threads(threads)
    _SETTINGS.update(models=models, sampler=sampler, compile=compile)


def _policy(model: str):
    from .checkpoint import load_checkpoint
    from .policy import Policy

    if model not in _POLICIES:
        network, _ = load_checkpoint(_SETTINGS["models"][model])
        method, steps = _SETTINGS["sampler"]
        _POLICIES[model] = Policy(
            network, method=method, steps=steps, compile=_SETTINGS.get("compile", False)
        )
    return _POLICIES[model]


def episode_from_spec(spec: dict[str, Any]):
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


def run_task(task: tuple[int, str, dict[str, Any]]) -> tuple[int, str, str]:
    """One diffusion episode; returns (map index, method, metrics JSON), sampled with
    :func:`sampler_seed`."""
    map_index, name, spec = task
    episode = episode_from_spec(spec)
    method = DIFFUSION_METHODS[name]
    metrics = run_diffusion_episode(_policy(method.model), method, episode, seed=sampler_seed(spec))
    return map_index, name, json.dumps(metrics)


#: The diffusion settings of an evaluation folder (a resumed run must match them).
SETTINGS_JSON = "pcdp_eval.json"


def sha256(path: str | Path) -> str:
    """The hex SHA-256 of a file (a model's identity in ``pcdp_eval.json``)."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def settings_mismatch(path: Path, settings: dict[str, Any], rerun: Sequence[str] = ()) -> str | None:
    """Why ``settings`` cannot extend the results in ``path``'s folder (None if they can).

    Methods in ``rerun`` run again from scratch, so their description may change, and so may a
    model's file once every saved method that uses it is re-run."""
    if not path.exists():
        return None
    try:
        saved = json.loads(path.read_text())
    except (OSError, ValueError) as e:
        return f"{path}: unreadable ({e})"
    if saved.get("sampler") != settings["sampler"]:
        sampler = saved.get("sampler")
        return f"{path}: results were sampled with {sampler}, not {settings['sampler']}; use another --out"
    # Folders written before --sampling-seed existed were sampled with 0.
    seed, now = saved.get("sampling_seed", 0), settings.get("sampling_seed", 0)
    if seed != now:
        return f"{path}: results were sampled with --sampling-seed {seed}, not {now}; use another --out"
    saved_methods = saved.get("methods", {})
    for model, digest in settings["model_sha256"].items():
        old = saved.get("model_sha256", {}).get(model)
        kept = [
            m
            for m in saved_methods
            if m not in rerun and getattr(DIFFUSION_METHODS.get(m), "model", model) == model
        ]
        if old is not None and old != digest and kept:
            return (
                f"{path}: the {model} model file changed since these results "
                f"(sha256 {old[:12]}...; rows of {', '.join(kept)}); use another --out or --rerun them"
            )
    settings["model_sha256"] = {**saved.get("model_sha256", {}), **settings["model_sha256"]}
    for name, describe in settings["methods"].items():
        if name in saved_methods and name not in rerun and saved_methods[name] != describe:
            was = saved_methods[name]
            return f"{path}: {name} was {was!r}, now {describe!r}; --rerun it or use another --out"
    settings["methods"] = {**saved_methods, **settings["methods"]}
    return None
