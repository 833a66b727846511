"""Bring your own method (pcdp.user): a Python planner is a row of pcdp-eval on the same maps,
starts and seeds; nearest written in Python equals the built-in one episode by episode; a method
that raises, hangs or returns a bad path is reported and the other rows are kept."""

import csv
import textwrap
from pathlib import Path

import pytest

pytest.importorskip("pcdp._core")

ROOT = Path(__file__).resolve().parents[2]
NEAREST_PY = f"py:{ROOT / 'examples/methods/nearest_py.py'}:Method"
UTILITY_PER_METRE = f"py:{ROOT / 'examples/planners/utility_per_metre.py'}:Planner"


def _eval(out, methods, *extra):
    from pcdp.cli.eval import main

    argv = ["--generate", "3", "--size-m", "60", "--agents", "3", "--seed", "4", "--out", str(out)]
    return main([*argv, "--methods", ",".join(methods), "--threads", "2", "--quiet", *extra])


def _rows(out) -> dict[tuple[str, str], dict]:
    with open(out / "results.csv") as f:
        return {(r["map"], r["method"]): r for r in csv.DictReader(f)}


def test_nearest_in_python_equals_the_built_in_nearest_episode_by_episode(tmp_path):
    out = tmp_path / "eval"
    assert _eval(out, ["nearest", NEAREST_PY, UTILITY_PER_METRE]) == 0
    rows = _rows(out)
    maps = sorted({m for m, _ in rows})
    assert len(maps) == 3 and len(rows) == 9
    for m in maps:
        rust, py = rows[(m, "nearest")], rows[(m, NEAREST_PY)]
        for column in ("d_max", "d_sum", "steps", "explored_rate", "seed"):
            assert rust[column] == py[column], (m, column)
    # Another rule on the same episodes: the same seeds, other travel.
    own = [rows[(m, UTILITY_PER_METRE)] for m in maps]
    assert [r["seed"] for r in own] == [rows[(m, "nearest")]["seed"] for m in maps]
    assert [r["d_max"] for r in own] != [rows[(m, "nearest")]["d_max"] for m in maps]
    assert f"| {NEAREST_PY}" in (out / "table.md").read_text()


def _method_file(tmp_path, body: str) -> str:
    path = tmp_path / "broken.py"
    path.write_text(
        textwrap.dedent(
            """
            import time

            class Method:
                def plan(self, view):
            """
        )
        + textwrap.indent(textwrap.dedent(body), " " * 8)
    )
    return f"py:{path}:Method"


@pytest.mark.parametrize(
    ("body", "message"),
    [
        ("raise RuntimeError('boom')\n", "plan() raised RuntimeError('boom')"),
        ("return [[-5]] * len(view.agents)\n", "agent 0: path [-5] names a node outside"),
        ("return [[int(a)] for a in view.agents][:1]\n", "returned 1 paths for 3 agents"),
        (
            "a = int(view.agents[0])\n"
            "far = next(k for k in range(len(view.utility)) if k != a and k not in view.neighbours[a])\n"
            "return [[a, far]] + [[int(b)] for b in view.agents[1:]]\n",
            "agent 0: hop 0 of path",
        ),
        ("return 'north'\n", "plan() must return one list of node indices per agent"),
        ("time.sleep(60)\n", "no result after the time limit of 3 s"),
    ],
    ids=["raises", "outside", "too-few", "not-an-edge", "not-paths", "hangs"],
)
def test_a_failing_method_is_reported_with_map_and_step_and_other_rows_are_kept(
    tmp_path, capsys, body, message
):
    broken = _method_file(tmp_path, body)
    out = tmp_path / "eval"
    assert _eval(out, ["nearest", broken], "--method-timeout", "3") == 1
    err = capsys.readouterr().err
    assert message in err, err
    assert f"{broken} on gen60m_" in err
    if "sleep" not in body:
        assert ", step 0:" in err
    assert "3 episodes of py: methods failed" in err
    rows = _rows(out)
    assert sorted(k for _, k in rows) == ["nearest"] * 3
    assert "| nearest" in (out / "table.md").read_text()


def test_a_fixed_method_resumes_only_its_missing_episodes(tmp_path, capsys):
    out = tmp_path / "eval"
    broken = _method_file(tmp_path, "raise RuntimeError('boom')\n")
    assert _eval(out, ["nearest", broken]) == 1
    before = _rows(out)
    path = Path(broken.split(":")[1])
    path.write_text(Path(NEAREST_PY.split(":")[1]).read_text())
    assert _eval(out, ["nearest", broken]) == 0
    rows = _rows(out)
    assert len(rows) == 6
    for key, row in before.items():
        assert rows[key] == row  # the finished rows are kept, not run again
    for m in {m for m, _ in rows}:
        assert rows[(m, broken)]["d_max"] == rows[(m, "nearest")]["d_max"]


@pytest.mark.parametrize(
    ("ref", "message"),
    [
        ("py:no/such/file.py:Method", "is not a file"),
        ("py:examples/methods/nearest_py.py", "name the attribute"),
        (f"py:{ROOT / 'examples/methods/nearest_py.py'}:Missing", "has no attribute 'Missing'"),
        ("py:pcdp_no_such_module:Method", "importing pcdp_no_such_module raised"),
        ("py:math:pi", "is not a class or function"),
        ("py:builtins:object", "has no plan(view) or propose(view) method"),
    ],
)
def test_a_bad_reference_is_refused_before_any_episode(tmp_path, capsys, ref, message):
    out = tmp_path / "eval"
    assert _eval(out, ["nearest", ref]) == 2
    assert message in capsys.readouterr().err
    assert not (out / "results.csv").exists()


def test_a_changed_method_does_not_mix_its_rows_with_the_old_ones(tmp_path, capsys):
    method = tmp_path / "mine.py"
    method.write_text(Path(NEAREST_PY.split(":")[1]).read_text())
    ref = f"py:{method}:Method"
    out = tmp_path / "eval"
    assert _eval(out, ["nearest", ref], "--until-map", "1") == 0
    with open(out / "results.csv") as f:
        first = [r for r in csv.DictReader(f) if r["method"] == ref]
    assert len(first) == 1 and len(first[0]["model_sha256"]) == 64
    method.write_text(method.read_text() + "\n# changed\n")
    assert _eval(out, ["nearest", ref]) == 1
    err = capsys.readouterr().err
    assert first[0]["model_sha256"] in err, err
    assert len(_rows(out)) == 4  # nearest on three maps and the first row of the method


def test_the_python_api_takes_the_method_class_itself(tmp_path, monkeypatch):
    from pcdp import _core
    from pcdp.user import run_rows

    monkeypatch.syspath_prepend(str(ROOT / "examples/methods"))
    from nearest_py import Method

    ev = _core.Evaluation(
        str(tmp_path / "api"), ["nearest", "mine"], external=["mine"], generate=2, size_m=60.0
    )
    ev.run_pending(threads=1)
    assert run_rows(ev, ev.pending(), workers=2, methods={"mine": Method}) == []
    ev.finish()
    rows = _rows(tmp_path / "api")
    for m in {m for m, _ in rows}:
        assert rows[(m, "mine")]["d_max"] == rows[(m, "nearest")]["d_max"]


FRONTIER_CANDIDATES = f"py:{ROOT / 'examples/methods/frontier_candidates.py'}:Method"


def test_a_proposing_method_is_selected_by_the_team(tmp_path):
    independent = tmp_path / "alone.py"
    independent.write_text(
        f"import sys\nsys.path.insert(0, {str(ROOT / 'examples/methods')!r})\n"
        "from frontier_candidates import Method as Joint\n\n"
        "class Method(Joint):\n    selection = 'independent'\n"
    )
    alone = f"py:{independent}:Method"
    out = tmp_path / "eval"
    assert _eval(out, ["nearest", FRONTIER_CANDIDATES, alone]) == 0
    rows = _rows(out)
    maps = sorted({m for m, _ in rows})
    for m in maps:
        assert rows[(m, FRONTIER_CANDIDATES)]["success"] == "true", rows[(m, FRONTIER_CANDIDATES)]
    joint = [rows[(m, FRONTIER_CANDIDATES)]["d_max"] for m in maps]
    assert joint != [rows[(m, alone)]["d_max"] for m in maps]  # the selection matters


@pytest.mark.parametrize(
    ("body", "message"),
    [
        ("return [[[int(a)]] for a in view.agents][:1]", "propose() returned 1 lists for 3 agents"),
        ("return [[] for a in view.agents]", "agent 0: no candidate"),
        (
            "a = int(view.agents[0])\n"
            "far = max(range(len(view.ij)), key=lambda k: abs(view.ij[k] - view.ij[a]).max())\n"
            "return [[[a, far]]] + [[[int(b)]] for b in view.agents[1:]]",
            "a hop of (",
        ),
    ],
)
def test_bad_candidates_are_reported(tmp_path, capsys, body, message):
    path = tmp_path / "bad.py"
    path.write_text("class Method:\n    def propose(self, view):\n" + textwrap.indent(body, " " * 8) + "\n")
    assert _eval(tmp_path / "eval", ["nearest", f"py:{path}:Method"]) == 1
    err = capsys.readouterr().err
    assert message in err and ", step 0:" in err, err


def test_a_worker_killed_mid_episode_is_reported_and_the_run_goes_on(tmp_path, capsys):
    # As the OOM killer would: the worker process dies without a word.
    killed = _method_file(tmp_path, "import os, signal\nos.kill(os.getpid(), signal.SIGKILL)\n")
    out = tmp_path / "eval"
    assert _eval(out, ["nearest", killed]) == 1
    err = capsys.readouterr().err
    assert "the worker process died (exit code -9)" in err, err
    assert sorted(k for _, k in _rows(out)) == ["nearest"] * 3
