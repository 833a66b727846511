"""pcdp-train under torchrun: two CPU processes (gloo) against one with the same global batch and
seed; rank 0 alone writes; resume with every rank's position; the GPU recipe's CPU path."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch

core = pytest.importorskip("pcdp._core")

ROOT = Path(__file__).resolve().parents[2]
STEPS = 30


@pytest.fixture(scope="module")
def demos(tmp_path_factory):
    path = tmp_path_factory.mktemp("ddp") / "demos"
    for k in (1, 2):  # two shards: two files, one per rank
        core.generate_demos(
            path, generate=3, size_m=60.0, planners="all", episodes_per_planner=2, shard=(k, 2), resume=True
        )
    return path


def _train(demos: Path, out: Path, steps: int, nproc: int = 1, extra: tuple[str, ...] = ()) -> dict:
    argv = ["--demos", str(demos), "--out", str(out), "--steps", str(steps), "--batch-size", "16"]
    argv += ["--threads", "1", "--holdout-every", "4", "--val-files", "2", "--seed", "3", *extra]
    launcher = [sys.executable, "-m", "pcdp.cli.train"]
    if nproc > 1:
        launcher = [sys.executable, "-m", "torch.distributed.run", "--standalone"]
        launcher += [f"--nproc-per-node={nproc}", "-m", "pcdp.cli.train"]
    env = dict(os.environ, OMP_NUM_THREADS="1")
    p = subprocess.run(launcher + argv, capture_output=True, text=True, env=env, timeout=600)
    assert p.returncode == 0, p.stderr[-3000:]
    final = [json.loads(line) for line in p.stdout.splitlines() if line.startswith('{"step"')]
    # Rank 0 alone validates and reports: one line per validation, then the final metrics.
    assert len([m for m in final if m["step"] == steps]) == 2, p.stdout
    return final[-1]


def test_two_processes_match_one_with_the_same_global_batch(demos, tmp_path):
    one = _train(demos, tmp_path / "one.safetensors", STEPS)
    two = _train(demos, tmp_path / "two.safetensors", STEPS, nproc=2)
    assert one["step"] == two["step"] == STEPS
    # Each rank sees its own files and noise, so the runs differ by sampling, not in kind: the
    # validation loss of the averaged weights (fixed windows, noise and timesteps) agrees.
    assert two["val_loss"] == pytest.approx(one["val_loss"], rel=0.15)
    assert two["loss"] == pytest.approx(one["loss"], rel=0.5)
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "one.safetensors",
        "one.safetensors.state",
        "two.safetensors",
        "two.safetensors.state",
    ]


def test_a_two_process_run_resumes_every_rank_where_it_stopped(demos, tmp_path):
    out = tmp_path / "ddp.safetensors"
    _train(demos, out, 4, nproc=2)
    state = torch.load(str(out) + ".state", weights_only=True)
    assert state["step"] == 4 and len(state["ranks"]) == 2
    assert state["ranks"][0]["stream_position"] != state["ranks"][1]["stream_position"] or (
        not torch.equal(state["ranks"][0]["generator"], state["ranks"][1]["generator"])
    )
    assert _train(demos, out, 6, nproc=2)["step"] == 6
    # A one-process resume of a two-process state is refused, naming the difference.
    argv = ["--demos", str(demos), "--out", str(out), "--steps", "8", "--batch-size", "16"]
    argv += ["--holdout-every", "4", "--val-files", "2", "--seed", "3"]
    p = subprocess.run(
        [sys.executable, "-m", "pcdp.cli.train", *argv],
        capture_output=True,
        text=True,
    )
    assert p.returncode == 2 and "world_size" in p.stderr and "--fresh" in p.stderr


def test_the_gpu_recipe_runs_its_cuda_path_as_far_as_a_cpu_allows(demos, tmp_path):
    recipe = ROOT / "scripts" / "train_paper_gpu.sh"
    env = dict(
        os.environ,
        DEMOS=str(demos),
        OUT=str(tmp_path / "paper.safetensors"),
        STEPS="2",
        BATCH="4",
        DEVICE="cpu",
        AMP="bf16",  # the autocast of the CUDA path, on the CPU
        PATH=f"{Path(sys.executable).parent}:{os.environ['PATH']}",
    )
    p = subprocess.run(["bash", str(recipe)], capture_output=True, text=True, env=env, timeout=600)
    assert p.returncode == 0, p.stderr[-3000:]
    metrics = json.loads(p.stdout.strip().splitlines()[-1])
    assert metrics["step"] == 2
    from pcdp.checkpoint import load_checkpoint

    network, _ = load_checkpoint(tmp_path / "paper.safetensors")
    assert sum(p.numel() for p in network.parameters()) > 10_000_000  # DARE's 12.5 M architecture
    if not torch.cuda.is_available():
        env["DEVICE"] = "cuda"
        p = subprocess.run(["bash", str(recipe)], capture_output=True, text=True, env=env, timeout=600)
        assert p.returncode != 0 and "no CUDA device" in p.stderr  # torchrun reports 1
