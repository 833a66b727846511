"""Ray: demonstration shards and evaluation episodes on a local two-node cluster (head and one
worker node on loopback, started here), equal to local runs; a killed worker's task is retried.
The documented procedure, ``ray start`` of a head and a worker node with token authentication on
(docs/guides/ray.md), runs ``pcdp-demos --ray`` (``started_cluster``, for ``pcdp-eval --ray`` too).

Every cluster here uses a token of its own in a temporary file (``RAY_AUTH_TOKEN_PATH``), so no
test reads or writes ``~/.ray/auth_token``."""

import csv
import os
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

core = pytest.importorskip("pcdp._core")
ray = pytest.importorskip("ray")
from ray.cluster_utils import Cluster  # noqa: E402

DEMOS = ["--generate", "3", "--size-m", "100", "--planners", "all", "--episodes-per-planner", "5"]


def _new_token(folder: Path) -> Path:
    """A fresh Ray token (32 random bytes as hex, as ``ray get-auth-token --generate`` makes)."""
    path = folder / "ray_token"
    path.write_text(secrets.token_hex(32))
    path.chmod(0o600)
    return path


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    with pytest.MonkeyPatch.context() as mp:
        mp.delenv("RAY_AUTH_TOKEN", raising=False)
        mp.setenv("RAY_AUTH_TOKEN_PATH", str(_new_token(tmp_path_factory.mktemp("auth"))))
        c = Cluster(initialize_head=True, head_node_args={"num_cpus": 1})
        try:
            c.add_node(num_cpus=1)
            c.wait_for_nodes()
            yield c
        finally:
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


def test_eval_over_ray_equals_the_local_table(cluster, tiny_models_dir, tmp_path):
    methods = "nearest,tare,dare-independent,pcdp-rerank"
    argv = ["--generate", "2", "--size-m", "45", "--agents", "2", "--max-steps", "4"]
    argv += ["--methods", methods, "--sampler", "ddim:2", "--quiet", "--models", str(tiny_models_dir)]
    local, remote = tmp_path / "local", tmp_path / "ray"
    _finish(_pcdp("pcdp.cli.eval", *argv, "--threads", "1", "--out", str(local)))
    _finish(_pcdp("pcdp.cli.eval", *argv, "--ray", cluster.address, "--out", str(remote)))
    assert len(_rows(local)) == 8
    assert _rows(remote) == _rows(local)
    assert _main_table(remote) == _main_table(local)
    # Resumable as a local run: everything is finished, a rerun changes nothing.
    before = (remote / "results.csv").read_bytes()
    _finish(_pcdp("pcdp.cli.eval", *argv, "--ray", cluster.address, "--out", str(remote)))
    assert (remote / "results.csv").read_bytes() == before


# ---- the documented procedure: `ray start` with token authentication ---------------------------


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _session_pids(sessions: list[int]) -> list[int]:
    """The live processes of the sessions ``sessions`` (each ``ray start`` runs in its own, and
    the Ray processes it starts stay in it); zombies are not counted."""
    pids = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                fields = (d / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if fields[0] != "Z" and int(fields[3]) in sessions:
                pids.append(int(d.name))
    return pids


def _stop(sessions: list[int], grace_s: float = 15.0) -> None:
    """``ray stop`` for these clusters only: SIGTERM to their processes, SIGKILL after
    ``grace_s`` (``ray stop`` itself would stop every Ray process of this user on the machine)."""
    for sig, wait_s in ((signal.SIGTERM, grace_s), (signal.SIGKILL, 10.0)):
        for pid in _session_pids(sessions):
            try:
                os.kill(pid, sig)
            except ProcessLookupError:
                pass
        deadline = time.monotonic() + wait_s
        while _session_pids(sessions) and time.monotonic() < deadline:
            time.sleep(0.2)
        if not _session_pids(sessions):
            return


def _ray(env: dict, sessions: list[int], *argv: str) -> tuple[int, str]:
    """The ``ray`` command with ``argv`` in a session of its own (recorded in ``sessions``, so
    that :func:`_stop` finds what it started); its exit status and output."""
    cli = shutil.which("ray", path=str(Path(sys.executable).parent)) or shutil.which("ray")
    if cli is None:
        pytest.skip("the ray command is not installed")
    p = subprocess.Popen(
        [cli, *argv],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        start_new_session=True,
    )
    sessions.append(p.pid)
    try:
        out, _ = p.communicate(timeout=180)
    except subprocess.TimeoutExpired:
        p.kill()
        out, _ = p.communicate()
    return p.returncode, out


def _ray_start(env: dict, sessions: list[int], *argv: str) -> str:
    """``ray start ARGV`` with one CPU; its output (a failure fails the test)."""
    rc, out = _ray(env, sessions, "start", *argv, "--num-cpus", "1", "--disable-usage-stats")
    assert rc == 0, out
    return out


@pytest.fixture(scope="module")
def started_cluster(tmp_path_factory):
    """A head and one worker node on loopback started as docs/guides/ray.md says (``ray start``,
    token authentication on, the token shared through ``RAY_AUTH_TOKEN_PATH``); yields the head's
    address and the environment that holds the token. Stopped even when a test fails."""
    home = tmp_path_factory.mktemp("home")  # no ~/.ray/auth_token of this machine is used
    env = {k: v for k, v in os.environ.items() if k not in ("RAY_AUTH_TOKEN", "RAY_ADDRESS")}
    env.update(
        RAY_AUTH_MODE="token",
        RAY_AUTH_TOKEN_PATH=str(_new_token(home)),
        HOME=str(home),
        RAY_USAGE_STATS_ENABLED="0",
        OMP_NUM_THREADS="1",
    )
    port = _free_port()
    address = f"127.0.0.1:{port}"
    temp_dir = tempfile.mkdtemp(prefix="pcdp-ray-", dir="/tmp")  # Ray's socket paths must be short
    node = ["--node-ip-address", "127.0.0.1", "--temp-dir", temp_dir]
    agent = ["--dashboard-agent-listen-port", "--metrics-export-port", "--runtime-env-agent-port"]
    sessions: list[int] = []
    try:
        ports = [a for flag in agent for a in (flag, str(_free_port()))]
        _ray_start(env, sessions, "--head", "--port", str(port), "--include-dashboard=false", *node, *ports)
        ports = [a for flag in agent for a in (flag, str(_free_port()))]
        _ray_start(env, sessions, "--address", address, *node, *ports)
        status = ""
        for _ in range(60):  # both nodes registered
            status = _ray(env, sessions, "status", "--address", address)[1]
            if status.count(" node_") >= 2:
                break
            time.sleep(1)
        assert status.count(" node_") >= 2, status
        yield address, env, sessions
    finally:
        _stop(sessions)
        shutil.rmtree(temp_dir, ignore_errors=True)


def _run(argv: list[str], env: dict, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", *argv], env=env, capture_output=True, text=True, timeout=timeout
    )


def test_ray_start_needs_a_token_and_pcdp_demos_runs_on_the_started_cluster(started_cluster, tmp_path):
    address, env, sessions = started_cluster
    # Without a token `ray start` refuses, as Ray 2.61 does by default (a head it started anyway
    # would be stopped with the cluster: it ran in a session of `sessions`).
    no_token = {k: v for k, v in env.items() if k != "RAY_AUTH_TOKEN_PATH"}
    rc, out = _ray(
        no_token, sessions, "start", "--head", "--port", str(_free_port()), "--include-dashboard=false"
    )
    assert rc != 0 and "no authentication token was found" in out, out

    argv = ["--generate", "2", "--size-m", "40", "--planners", "nearest,tare", "--episodes-per-planner", "2"]
    local, remote = tmp_path / "local", tmp_path / "ray"
    done = _run(["pcdp.cli.demos", *argv, "--out", str(local)], env)
    assert done.returncode == 0, done.stderr
    done = _run(["pcdp.cli.demos", *argv, "--out", str(remote), "--shards", "2", "--ray", address], env)
    assert done.returncode == 0, done.stderr
    assert "over 2 shard(s) on Ray" in done.stdout
    assert core.demo_episode_bytes(remote) == core.demo_episode_bytes(local)

    # A driver without the token, or with another, is refused in one line naming the cluster.
    other = tmp_path / "other"
    other.mkdir()
    for driver_env in (no_token, {**env, "RAY_AUTH_TOKEN_PATH": str(_new_token(other))}):
        done = _run(
            ["pcdp.cli.demos", *argv, "--out", str(tmp_path / "x"), "--ray", address], driver_env, 180
        )
        assert done.returncode == 2, done.stdout + done.stderr
        assert f"pcdp-demos: cannot reach the Ray cluster at '{address}'" in done.stderr
        assert "Traceback" not in done.stderr
