"""docs/tutorial.md runs: its planner is the example file the page includes, and every command of
its ``sh`` blocks runs with smaller numbers (two maps, a few episodes and decisions, two training
steps) in a fresh folder, each exiting 0; the table has the tutorial's rows and the GIF is written."""

import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
BIN = Path(sys.executable).parent
PAGE = ROOT / "docs/tutorial.md"
#: Options given smaller values, per command.
SMALL = {
    "pcdp-demos": {"--generate": "2", "--size-m": "45", "--episodes-per-planner": "3"},
    "pcdp-train": {"--steps": "2"},
    "pcdp-eval": {"--generate": "2", "--size-m": "45", "--agents": "2"},
    "pcdp-explore": {"--agents": "2"},
}
#: Decision limits added (demonstrations: enough for a training window of T_o + T_p = 10).
STEPS = {"pcdp-demos": "12", "pcdp-eval": "4", "pcdp-explore": "4"}


def commands(text: str) -> list[str]:
    """The command lines of the ``sh`` blocks of ``text``."""
    blocks = re.findall(r"```sh\n(.*?)```", text, re.S)
    return [line.strip() for block in blocks for line in block.splitlines() if line.strip()]


def small(command: str) -> list[str]:
    argv = shlex.split(command)
    shrink = SMALL.get(argv[0], {})
    out = [str(BIN / argv[0])]
    out += [shrink.get(argv[i - 1], a) if i > 1 else a for i, a in enumerate(argv[1:], 1)]
    if argv[0] in STEPS:
        out += ["--max-steps", STEPS[argv[0]]]
    if argv[0] == "pcdp-explore":
        out += ["--size-m", "45"]
    return out


def test_the_page_shows_the_example_planner_it_runs():
    text = PAGE.read_text()
    assert '--8<-- "examples/planners/utility_per_metre.py"' in text
    assert all("py:examples/planners/utility_per_metre.py:Planner" in c for c in commands(text) if "py:" in c)


def test_every_tutorial_command_runs(tmp_path):
    pytest.importorskip("torch")
    (tmp_path / "examples").symlink_to(ROOT / "examples")
    ran = []
    for command in commands(PAGE.read_text()):
        argv = small(command)
        done = subprocess.run(argv, cwd=tmp_path, capture_output=True, text=True, timeout=600)
        assert done.returncode == 0, f"{shlex.join(argv)}:\n{done.stdout[-2000:]}\n{done.stderr[-2000:]}"
        ran.append(argv[0].rsplit("/", 1)[-1])
        if command.startswith("pcdp demos stats"):
            assert "utility_per_metre" in done.stdout
    assert ran == ["pcdp-demos", "pcdp", "pcdp-train", "pcdp-eval", "pcdp-explore"]
    table = (tmp_path / "tutorial/eval/table.md").read_text()
    for row in ("nearest", "pcdp-rerank", "tutorial/mine.safetensors/per-planner:1/joint/paper"):
        assert f"| {row}" in table, row
    assert "| py:examples/planners/utility_per_metre.py:Planner" in table
    assert (tmp_path / "tutorial/mine.gif").stat().st_size > 0
