"""Bring your own planner or method: a Python object that plans for the team is a row of
``pcdp-eval`` and a demonstrator of ``pcdp-demos``, on the maps, starts, seeds, episode loop,
metrics and table of the built-in planners.

The protocol (the one the Rust planners follow, ``pcdp_sim::planners::Planner``)::

    class Planner:
        name = "utility_per_metre"          # optional: its name in demonstrations
        def reset(self, info: dict) -> None  # optional: a new episode (map, seed, agents, ...)
        def plan(self, view: pcdp.TeamView) -> list[list[int]]
            # one path per agent: node indices of ``view``, starting at the agent's node
            # (``view.agents[a]``), every hop an edge (``view.neighbours``); the episode
            # executes the first hop of each; a path of one node stays

    class Method:                            # or: propose, and let the team choose
        selection = "joint"                  # the paper's joint selection, or "independent"
        score = "paper"                      # a score of SCORE_NAMES
        def propose(self, view) -> list[list[list[int]]]
            # per agent, candidate paths from its node (hops of at most 2 lattice steps per
            # axis, the first 8 used); the built-in selection picks one per agent

:class:`pcdp.TeamView` holds the shared lattice graph as arrays over its nodes (``ij``,
``xy_m``, ``utility``, ``visited``, ``neighbours``, ``hop_m``), every agent's node
(``agents``) and the shared belief. A method with ``propose`` in place of ``plan`` is a row of
``pcdp-eval`` only (a demonstrator plans). A planner is named on the command line as
``py:MODULE:ATTR`` or ``py:FILE.py:ATTR``; ``ATTR`` is a class (made once per episode, with no
arguments) or a function returning such an object. Every episode runs in a worker process;
one that raises, returns a bad path or runs past the time limit is reported with the method,
the map and the step, and the rest of the run goes on.

    pcdp-eval --generate 5 --methods nearest,py:examples/methods/nearest_py.py:Method --out runs/mine
"""

from __future__ import annotations

import hashlib
import heapq
import importlib
import importlib.util
import inspect
import math
import multiprocessing
import sys
from collections.abc import Callable, Iterator, Mapping, Sequence
from concurrent.futures import TimeoutError as FutureTimeout
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

from . import _core

#: Prefix of a user planner or method on a command line.
PREFIX = "py:"
#: Default time limit of one episode of a user method, in seconds.
EPISODE_TIMEOUT_S = 600.0


class UserError(ValueError):
    """A user planner or method that cannot be loaded or failed an episode."""


@runtime_checkable
class Planner(Protocol):
    """A planner for a team: one lattice path per agent at each decision (see the module)."""

    def plan(self, view: _core.TeamView) -> Sequence[Sequence[int]]:
        """One path per agent: node indices of ``view``, starting at ``view.agents[a]``."""
        ...


def is_user_ref(name: str) -> bool:
    """Whether a method or planner name refers to Python code (``py:...``)."""
    return name.startswith(PREFIX)


def load(ref: str) -> Callable[[], Planner]:
    """The factory that ``ref`` (``py:MODULE:ATTR`` or ``py:FILE.py:ATTR``) names: a class or a
    function that makes a planner. Errors name ``ref`` and what is wrong."""
    if not is_user_ref(ref):
        raise UserError(f"{ref!r}: a user planner is named py:MODULE:ATTR or py:FILE.py:ATTR")
    target, sep, attr = ref[len(PREFIX) :].rpartition(":")
    if not sep or not target or not attr:
        raise UserError(f"{ref!r}: name the attribute after the last ':' (py:MODULE:ATTR or py:FILE.py:ATTR)")
    if target.endswith(".py"):
        path = Path(target)
        if not path.is_file():
            raise UserError(f"{ref!r}: {path} is not a file")
        module_name = "pcdp_user_" + hashlib.sha1(str(path.resolve()).encode()).hexdigest()[:12]
        spec = importlib.util.spec_from_file_location(module_name, path)
        if spec is None or spec.loader is None:
            raise UserError(f"{ref!r}: {path} cannot be imported")
        module = importlib.util.module_from_spec(spec)
        sys.modules[module_name] = module
        try:
            spec.loader.exec_module(module)
        except Exception as e:
            del sys.modules[module_name]
            raise UserError(f"{ref!r}: importing {path} raised {e!r}") from e
    else:
        try:
            module = importlib.import_module(target)
        except Exception as e:
            raise UserError(f"{ref!r}: importing {target} raised {e!r}") from e
    factory = getattr(module, attr, None)
    if factory is None:
        raise UserError(f"{ref!r}: {target} has no attribute {attr!r}")
    if not callable(factory):
        raise UserError(f"{ref!r}: {attr} is not a class or function")
    return factory


#: A user method as the evaluation takes it: a ``py:`` reference, or the class (or function)
#: itself (importable by name in a worker process, as a module-level class is).
MethodRef = str | Callable[[], Planner]


def make(ref: MethodRef) -> Planner:
    """A fresh planner of ``ref``, checked to have ``plan`` or ``propose``."""
    factory = load(ref) if isinstance(ref, str) else ref
    try:
        planner = factory()
    except Exception as e:
        raise UserError(f"{ref!r}: making the planner raised {e!r}") from e
    if not any(callable(getattr(planner, m, None)) for m in ("plan", "propose")):
        raise UserError(f"{ref!r}: the object has no plan(view) or propose(view) method (see pcdp.user)")
    return planner


def source_sha256(ref: MethodRef) -> str:
    """SHA-256 of the source file that defines ``ref`` (empty when there is none): the identity
    its rows of ``results.csv`` record, so a resume does not mix two versions of a method."""
    factory = load(ref) if isinstance(ref, str) else ref
    try:
        source = inspect.getsourcefile(factory)
    except TypeError:  # a built-in
        source = None
    if source is None or not Path(source).is_file():
        return ""
    return hashlib.sha256(Path(source).read_bytes()).hexdigest()


def label(ref: str) -> str:
    """The planner's name in demonstrations: its ``name`` attribute, else the attribute name in
    ``ref`` in lower case."""
    name = getattr(load(ref), "name", None)
    return name if isinstance(name, str) and name else ref.rpartition(":")[2].lower()


def run_episode(spec: dict[str, Any], ref: MethodRef, where: str) -> str:
    """One episode of ``ref`` (a fresh planner, ``reset`` with the episode's ``info``) from the
    ``spec`` of ``Evaluation.spec``; returns its metrics as JSON. ``where`` names the method and
    episode in errors."""
    planner = make(ref)
    reset = getattr(planner, "reset", None)
    if callable(reset):
        try:
            reset(dict(spec))
        except Exception as e:
            raise UserError(f"{where}: reset() raised {e!r}") from e
    try:
        return _core.run_user_episode(spec, planner, where)
    except _core.EpisodeError as e:
        raise UserError(str(e)) from e.__cause__


def shortest_paths(view: _core.TeamView, source: int) -> tuple[list[float], list[int]]:
    """Dijkstra over ``view``'s graph from node ``source``: distance in metres and predecessor
    per node (ties settle the smaller index first, as the Rust search)."""
    n = len(view.utility)
    dist = [math.inf] * n
    prev = [source] * n
    done = [False] * n
    dist[source] = 0.0
    heap = [(0.0, source)]
    neighbours, hop_m = view.neighbours.tolist(), view.hop_m.tolist()
    while heap:
        d, node = heapq.heappop(heap)
        if done[node]:
            continue
        done[node] = True
        for other, length in zip(neighbours[node], hop_m[node], strict=True):
            if other < 0 or done[other]:
                continue
            nd = d + length
            if nd < dist[other]:
                dist[other] = nd
                prev[other] = node
                heapq.heappush(heap, (nd, other))
    return dist, prev


def path_to(prev: list[int], source: int, target: int) -> list[int]:
    """The node path from ``source`` to ``target`` along ``prev``."""
    path = [target]
    while path[-1] != source:
        path.append(prev[path[-1]])
    return path[::-1]


def demonstrator(ref: str, seed: int) -> Planner:
    """A planner of ``ref`` for a demonstration episode seeded ``seed`` (``reset`` with
    ``{"seed": seed}`` if it has one): the factory ``pcdp-demos`` gives the Rust generator."""
    planner = make(ref)
    if not callable(getattr(planner, "plan", None)):
        raise UserError(f"{ref!r}: a demonstrator needs plan(view) (propose is for pcdp-eval rows)")
    reset = getattr(planner, "reset", None)
    if callable(reset):
        reset({"seed": seed})
    return planner


def split_planners(planners: str) -> tuple[str, list[tuple[str, str]]]:
    """A ``--planners`` value of built-in class names and ``py:`` references as the built-in
    generator takes it: the class names (each reference by its :func:`label`) and the
    ``(name, reference)`` of each user class, in order."""
    names: list[str] = []
    user: list[tuple[str, str]] = []
    for item in (p.strip() for p in planners.split(",")):
        if is_user_ref(item):
            user.append((label(item), item))
            names.append(user[-1][0])
        else:
            names.append(item)
    return ",".join(names), user


@dataclass(frozen=True)
class Failure:
    """A user method's episode that ended without a result."""

    map_index: int
    method: str
    message: str


def run_rows(
    ev: _core.Evaluation,
    pending: Sequence[tuple[int, str]],
    workers: int,
    timeout_s: float = EPISODE_TIMEOUT_S,
    progress: bool = False,
    methods: Mapping[str, MethodRef] | None = None,
) -> list[Failure]:
    """Runs the ``pending`` episodes of user methods of ``ev`` (its ``external`` methods) in
    ``workers`` worker processes and records each finished one, its rows naming the SHA-256 of
    the method's source; returns the failures (the rest are recorded either way). A method is
    its ``py:`` name, or ``methods[name]`` (a class or function, for the Python API). A worker
    that dies or runs past ``timeout_s`` is replaced.

        ev = _core.Evaluation("runs/mine", ["nearest", "mine"], external=["mine"], generate=5)
        ev.run_pending()
        run_rows(ev, ev.pending(), workers=2, methods={"mine": MyPlanner})
        print(ev.finish())
    """
    refs = {m: (methods or {}).get(m, m) for _, m in pending}
    digests = {name: source_sha256(ref) for name, ref in refs.items()}
    for ref in refs.values():
        make(ref)  # refuse a broken method before any episode runs
    failures: list[Failure] = []
    for map_index, method, outcome in _pool_results(ev, pending, refs, workers, timeout_s, progress):
        if isinstance(outcome, Failure):
            failures.append(outcome)
            print(f"pcdp-eval: {outcome.message}", file=sys.stderr)
        else:
            ev.record(map_index, method, outcome, spec="python", model_sha256=digests[method])
    return failures


def _pool_results(
    ev: _core.Evaluation,
    pending: Sequence[tuple[int, str]],
    refs: Mapping[str, MethodRef],
    workers: int,
    timeout_s: float,
    progress: bool,
) -> Iterator[tuple[int, str, str | Failure]]:
    from pebble import ProcessPool
    from tqdm import tqdm

    context = multiprocessing.get_context("spawn")
    with ProcessPool(max_workers=max(1, workers), context=context) as pool:
        futures = [
            (
                m,
                method,
                pool.submit(
                    run_episode, timeout_s, ev.spec(m), refs[method], f"{method} on {ev.map_name(m)}"
                ),
            )
            for m, method in pending
        ]
        for m, method, future in tqdm(futures, desc="user methods", disable=not progress, unit="episode"):
            yield m, method, _outcome(future, m, method, f"{method} on {ev.map_name(m)}", timeout_s)


def _outcome(future: Any, m: int, method: str, where: str, timeout_s: float) -> str | Failure:
    """The metrics JSON of a finished episode's ``future``, or why there is none."""
    from pebble import ProcessExpired

    try:
        return future.result()
    except FutureTimeout:
        return Failure(m, method, f"{where}: no result after the time limit of {timeout_s:g} s")
    except ProcessExpired as e:
        return Failure(m, method, f"{where}: the worker process died (exit code {e.exitcode})")
    except UserError as e:
        return Failure(m, method, str(e))
    except Exception as e:
        return Failure(m, method, f"{where}: {e!r}")
