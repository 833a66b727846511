"""The README's command lines run: every command of its ``sh`` blocks (and the recipe of ``make
run``, the first of them) with small arguments (one 45 m map, three decisions, one episode per
planner, two training steps, outputs in a temporary folder), each exiting 0; ``make run``'s
output fits one terminal screen and it runs without torch (its venv has none). ``make test`` is
this suite, so it is not run again."""

import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
BIN = Path(sys.executable).parent
#: Commands that take ``--max-steps``, and the limit they get (demonstrations: enough decisions
#: for a training window of T_o + T_p = 10); ``--generate N`` counts maps in those of COUNTS
#: (elsewhere it is a map seed).
STEPPED = {"pcdp run": 3, "pcdp eval": 3, "pcdp-eval": 3, "pcdp-explore": 3}
STEPPED |= {"pcdp demos": 12, "pcdp-demos": 12}
COUNTS = {"pcdp eval", "pcdp demos", "pcdp-eval", "pcdp-demos"}
#: Options given a small value, and options dropped with the number of values they take.
SMALL = {"--size-m": "45", "--episodes-per-planner": "1", "--steps": "2"}
DROPPED = {"--map-count": 1, "--first": 1, "--count": 1, "--compile": 0, "--rotate-mb": 1}
OUTPUTS = {"--out", "--gif", "--log"}


def readme_commands(text: str) -> list[str]:
    """The command lines of the ``sh`` blocks of ``text``: continuations joined, comments cut."""
    commands = []
    for block in re.findall(r"```sh\n(.*?)```", text, re.S):
        for line in block.replace("\\\n", " ").splitlines():
            line = line.split(" #")[0].strip()
            if line and not line.startswith("#"):
                commands.append(line)
    return commands


def make_recipe(target: str) -> list[str]:
    """The command lines of Makefile ``target``, ``$(VENV)/bin/`` taken off."""
    lines = (ROOT / "Makefile").read_text().replace("\\\n", " ").splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith(f"{target}:"))
    recipe = []
    for line in lines[start + 1 :]:
        if not line.startswith("\t"):
            break
        recipe.append(line.strip().lstrip("@").replace("$(VENV)/bin/", ""))
    return recipe


def small(command: str, tmp: Path, renamed: dict[str, str]) -> list[str]:
    """``command`` as an argument list with small arguments; outputs go under ``tmp`` and later
    commands that read them (``--demos DIR``) read them there."""
    argv = shlex.split(command)
    name = " ".join(argv[:2]) if argv[0] == "pcdp" else argv[0]
    out, i = [str(BIN / argv[0])], 1
    while i < len(argv):
        arg = argv[i]
        if arg in DROPPED:
            i += 1 + DROPPED[arg]
            continue
        value = argv[i + 1] if i + 1 < len(argv) else None
        if arg == "--maps":  # a folder of maps that may not be here: one generated map
            out += ["--generate", "1"]
            i += 2
        elif arg in SMALL:
            out += [arg, SMALL[arg]]
            i += 2
        elif arg == "--generate" and name in COUNTS:
            out += [arg, "1"]
            i += 2
        elif arg in OUTPUTS and value is not None:
            renamed[value] = str(tmp / value.strip("/").replace("/", "_"))
            out += [arg, renamed[value]]
            i += 2
        else:
            out.append(renamed.get(arg, arg))
            i += 1
    if name in STEPPED and "--max-steps" not in out:
        out += ["--max-steps", str(STEPPED[name])]
    if name in COUNTS or name == "pcdp run" or name == "pcdp-explore":
        if "--size-m" not in out:
            out += ["--size-m", "45"]
    return out


def run(argv: list[str], cwd: Path, env: dict[str, str] | None = None) -> str:
    done = subprocess.run(argv, cwd=cwd, capture_output=True, text=True, timeout=600, env=env)
    assert done.returncode == 0, f"{shlex.join(argv)} failed:\n{done.stdout[-2000:]}\n{done.stderr[-2000:]}"
    return done.stdout


def test_the_readme_starts_with_make_run_and_make_test():
    assert readme_commands((ROOT / "README.md").read_text())[:2] == ["make run", "make test"]


def test_the_readme_is_a_user_guide_of_at_most_250_lines():
    # Results and experiments belong in docs/ (results.md, experiments.md), not the README.
    lines = (ROOT / "README.md").read_text().splitlines()
    assert len(lines) <= 250, f"README.md has {len(lines)} lines"


def test_every_readme_command_runs_with_small_arguments(tmp_path, no_torch_env):
    commands = readme_commands((ROOT / "README.md").read_text())
    assert len(commands) >= 6, commands
    renamed: dict[str, str] = {}
    ran = []
    no_torch = no_torch_env  # make run's venv has no torch
    for command in commands:
        if command == "make test":
            continue  # this suite
        if command == "make run":
            lines = 0
            for step in make_recipe("run"):
                if step.startswith(("pcdp", "pcdp-")):
                    lines += 1 + len(run(small(step, tmp_path, renamed), tmp_path, no_torch).splitlines())
            assert lines <= 40, f"make run prints {lines} lines, more than one screen"
            ran.append(command)
            continue
        if not command.startswith("pcdp"):
            pytest.fail(f"README command {command!r}: this test does not know how to run it small")
        run(small(command, tmp_path, renamed), tmp_path)
        ran.append(command)
    assert "make run" in ran and any(c.startswith("pcdp-train") for c in ran), ran
