"""pcdp's jobs on a Ray cluster: demonstration shards and evaluation episodes as Ray tasks.

Ray is an optional dependency (``pip install 'pcdp[ray]'``; ``make`` installs it). Nothing here
is a scheduler of its own: Ray places the tasks, retries those whose worker process died
(``max_retries``), and this module only says what a task is and gathers the results.

- **Demonstrations** (``pcdp-demos --ray ADDRESS --shards N``): shard ``K`` of ``N`` is one task
  that runs the Rust generator (``pcdp._core.generate_demos``, GIL released) on the episodes
  ``i`` with ``i mod N == K - 1`` and writes its own files (``shard{K}of{N}-*``) into the shared
  output folder. Tasks always resume, so a retried task keeps what its killed attempt finished
  and rewrites only its own cut file; the set equals a local run episode for episode.
- **Evaluation** (``pcdp-eval --ray ADDRESS``): every pending (map, method) episode is one task,
  a Rust episode (``pcdp._core.run_episode``: classical or learned, no torch); the run's sampler,
  sampling seed and models folder travel with every task as one value. The driver alone writes
  the CSV and the table, as in a local run.

``ADDRESS`` is what ``ray.init`` takes (``auto``, ``HOST:PORT``, ``ray://HOST:PORT``), or ``local``
to start a one-machine cluster for this run.

**Token authentication** (on by default for every cluster from Ray 2.61): every node and every
driver (the machine running ``pcdp-demos`` or ``pcdp-eval``) needs the cluster's token, in
``RAY_AUTH_TOKEN``, in the file ``RAY_AUTH_TOKEN_PATH`` names, or in ``~/.ray/auth_token``
(``ray get-auth-token --generate`` makes one there). A driver without it, or with another, is
refused with a :class:`ClusterError` that says so. The procedure: ``docs/guides/ray.md``.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator
from typing import Any

#: The Ray versions this module is tested with (tests/python/test_cluster.py starts a head and a
#: worker node with ``ray start`` under token authentication): ray>=2.61,<2.62.
TESTED_RAY = ">=2.61,<2.62"


class ClusterError(RuntimeError):
    """Ray is missing, or the cluster cannot be reached."""


def connect(address: str) -> Any:  # the ray module
    """Connects to the Ray cluster at ``address`` (``local``: starts one here); returns ``ray``."""
    try:
        import ray
    except ImportError as e:
        raise ClusterError("--ray needs Ray: pip install 'pcdp[ray]'") from e
    try:
        if address == "local":
            ray.init(ignore_reinit_error=True, log_to_driver=False)
        else:
            ray.init(address=address, ignore_reinit_error=True, log_to_driver=False)
    except (ConnectionError, RuntimeError, ValueError) as e:
        auth = getattr(ray.exceptions, "AuthenticationError", ())
        hint = " (token authentication: see docs/guides/ray.md)" if isinstance(e, auth) else ""
        raise ClusterError(f"cannot reach the Ray cluster at {address!r}{hint}: {e}") from e
    return ray


def as_completed(ray: Any, refs: list[Any]) -> Iterator[Any]:
    """The results of ``refs`` in the order they finish (a failed task raises its error)."""
    pending = list(refs)
    while pending:
        done, pending = ray.wait(pending, num_returns=1)
        try:
            result = ray.get(done[0])
        except ray.exceptions.RayTaskError:
            raise  # the task's own error (an instance of its class, e.g. DatasetError)
        except ray.exceptions.RayError as e:  # a worker died more often than it was retried
            raise ClusterError(f"a task failed on the cluster: {e}") from e
        yield result


# ---- demonstrations ---------------------------------------------------------------------------


def demo_shard(settings: dict[str, Any], shard: int, shards: int) -> dict[str, Any]:
    """Task body: generates (or resumes) shard ``shard`` of ``shards`` with ``settings`` (the
    keyword arguments of ``pcdp._core.generate_demos``); returns its report and the shard."""
    from functools import partial

    from . import _core
    from .user import demonstrator

    user = [(name, partial(demonstrator, ref)) for name, ref in settings.get("user_planners", [])]
    report = _core.generate_demos(**{**settings, "user_planners": user}, shard=(shard, shards), resume=True)
    return {**report, "shard": shard, "files": [str(f) for f in report["files"]]}


def run_demo_shards(
    ray: Any,
    settings: dict[str, Any],
    shards: int,
    retries: int = 3,
    cpus_per_task: int = 1,
    on_done: Callable[[dict[str, Any]], object] | None = None,  # its result is ignored
) -> list[dict[str, Any]]:
    """Runs the ``shards`` shards of a demonstration run as Ray tasks; returns their reports in
    shard order. A task whose worker dies is retried up to ``retries`` times."""
    task = ray.remote(num_cpus=cpus_per_task, max_retries=retries)(demo_shard)
    refs = [task.remote(settings, k, shards) for k in range(1, shards + 1)]
    reports = []
    for report in as_completed(ray, refs):
        reports.append(report)
        if on_done is not None:
            on_done(report)
    return sorted(reports, key=lambda r: r["shard"])


# ---- evaluation -------------------------------------------------------------------------------


def episode_task(task: tuple[int, str, dict[str, Any]], settings: dict[str, Any]) -> tuple[int, str, str]:
    """Task body: method ``task[1]`` (a planner, a learned preset or a spec) on the episode
    ``task[2]`` (``Evaluation.spec``) as a Rust episode (``pcdp._core.run_episode``); returns (map
    index, method, metrics JSON) for ``Evaluation.record``. ``settings``: the sampler, sampling seed
    and models folder of the run, and each learned method's model hash, which the node's model
    must have."""
    from . import _core

    map_index, method, spec = task
    digest = settings.get("model_sha256", {}).get(method)
    run = {k: v for k, v in settings.items() if k != "model_sha256"}
    metrics = _core.run_episode(spec, method, **run, model_sha256=digest)
    return map_index, method, metrics


def run_episodes(
    ray: Any,
    tasks: Iterable[tuple[int, str, dict[str, Any]]],
    settings: dict[str, Any],
    retries: int = 3,
) -> Iterator[tuple[int, str, str]]:
    """Runs the evaluation episodes as Ray tasks (one CPU each); yields (map index, method,
    metrics JSON) as they finish. ``settings`` travel to every task as one value."""
    run = ray.remote(num_cpus=1, max_retries=retries)(episode_task)
    refs = [run.remote(t, settings) for t in tasks]
    yield from as_completed(ray, refs)
