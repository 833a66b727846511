"""Ray: demonstration shards and evaluation episodes on a local two-node cluster (head and one
worker node on loopback, started here), equal to local runs; a killed worker's task is retried."""

import csv
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

core = pytest.importorskip("pcdp._core")
ray = pytest.importorskip("ray")
from ray.cluster_utils import Cluster  # noqa: E402

DEMOS = ["--generate", "3", "--size-m", "100", "--planners", "all", "--episodes-per-planner", "5"]


@pytest.fixture(scope="module")
def cluster():
    c = Cluster(initialize_head=True, head_node_args={"num_cpus": 1})
    c.add_node(num_cpus=1)
    c.wait_for_nodes()
    yield c
    c.shutdown()


def _pcdp(module: str, *argv: str) -> subprocess.Popen:
    env = dict(os.environ, OMP_NUM_THREADS="1")
    return subprocess.Popen(
        [sys.executable, "-m", module, *argv],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        env=env,
    )


def _finish(p: subprocess.Popen, timeout: float = 300) -> str:
    out, _ = p.communicate(timeout=timeout)
    assert p.returncode == 0, out
    return out


def _shard_workers() -> list[int]:
    """Processes of Ray workers running a demonstration shard now (Ray titles them by task)."""
    pids = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                if (d / "cmdline").read_bytes().startswith(b"ray::demo_shard"):
                    pids.append(int(d.name))
            except OSError:
                pass
    return pids


def test_demos_over_ray_equal_a_local_run_and_survive_a_killed_worker(cluster, tmp_path):
    local, remote = tmp_path / "local", tmp_path / "ray"
    _finish(_pcdp("pcdp.cli.demos", *DEMOS, "--out", str(local), "--threads", "1"))
    p = _pcdp("pcdp.cli.demos", *DEMOS, "--out", str(remote), "--shards", "4", "--ray", cluster.address)
    killed = None
    deadline = time.monotonic() + 120
    while killed is None and p.poll() is None and time.monotonic() < deadline:
        workers = _shard_workers()
        # Kill a shard's worker once it has written part of its file.
        if workers and any(f.stat().st_size > 0 for f in remote.glob("*.partial")):
            killed = workers[0]
            os.kill(killed, signal.SIGKILL)
        time.sleep(0.02)
    assert killed is not None, "no shard was seen running (too fast to kill?)"
    out = _finish(p)
    assert "over 4 shard(s) on Ray" in out
    assert sorted(f.name for f in remote.iterdir() if f.name.endswith(".partial")) == []
    want = core.demo_episode_bytes(local)
    got = core.demo_episode_bytes(remote)
    assert [i for i, _ in want] == list(range(40))
    # Every episode once (nothing lost, nothing written twice), each byte for byte the local one.
    assert [i for i, _ in got] == [i for i, _ in want]
    assert got == want


def test_a_shard_error_is_one_line_naming_the_problem(cluster, tmp_path):
    p = _pcdp(
        "pcdp.cli.demos", "--maps", str(tmp_path / "none"), "--out", str(tmp_path / "o"),
        "--shards", "2", "--ray", cluster.address,
    )  # fmt: skip
    out, _ = p.communicate(timeout=120)
    assert p.returncode == 2 and "pcdp-demos:" in out and str(tmp_path / "none") in out
    assert "Traceback" not in out


TIMING = {"wall_s", "plan_ms_per_step"}


def _rows(path: Path) -> list[dict]:
    with open(path / "results.csv") as f:
        return [{k: v for k, v in r.items() if k not in TIMING} for r in csv.DictReader(f)]


def _main_table(path: Path) -> str:
    text = (path / "table.md").read_text()
    return text.split("## Diagnostics")[0]


def test_eval_over_ray_equals_the_local_table(cluster, tiny_models, tmp_path):
    methods = "nearest,tare,dare-independent,pcdp-rerank"
    argv = ["--generate", "2", "--size-m", "45", "--agents", "2", "--max-steps", "4"]
    argv += ["--methods", methods, "--sampler", "ddim:2", "--quiet"]
    for name, path in tiny_models.items():
        argv += [f"--{name}-model", str(path)]
    local, remote = tmp_path / "local", tmp_path / "ray"
    _finish(_pcdp("pcdp.cli.eval", *argv, "--workers", "1", "--out", str(local)))
    _finish(_pcdp("pcdp.cli.eval", *argv, "--ray", cluster.address, "--out", str(remote)))
    assert len(_rows(local)) == 8
    assert _rows(remote) == _rows(local)
    assert _main_table(remote) == _main_table(local)
    # Resumable as a local run: everything is finished, a rerun changes nothing.
    before = (remote / "results.csv").read_bytes()
    _finish(_pcdp("pcdp.cli.eval", *argv, "--ray", cluster.address, "--out", str(remote)))
    assert (remote / "results.csv").read_bytes() == before
