"""Every console script's ``--help``: ends with an example, shows each default once and readably
(no ``(default: None)``, no Python repr of a tuple or list, no name split at a hyphen)."""

import importlib
import re
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SCRIPTS = {
    name: target.split(":")[0]
    for name, target in tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"].items()
    if target.startswith("pcdp.cli.")
}


def _help(module: str, capsys, monkeypatch) -> str:
    monkeypatch.setenv("COLUMNS", "100")
    with pytest.raises(SystemExit) as e:
        importlib.import_module(module).parse_args(["--help"])
    assert e.value.code == 0
    return capsys.readouterr().out


def test_every_python_command_is_checked():
    names = {"pcdp-eval", "pcdp-explore", "pcdp-demos", "pcdp-train", "pcdp-dagger", "pcdp-figure"}
    assert set(SCRIPTS) == names


@pytest.mark.parametrize("prog", sorted(SCRIPTS))
def test_help_ends_with_an_example_and_shows_defaults_once(prog, capsys, monkeypatch):
    text = _help(SCRIPTS[prog], capsys, monkeypatch)
    head, _, tail = text.partition("\nexamples:\n")
    assert tail, f"{prog} --help has no examples section"
    runs = [line.strip() for line in tail.splitlines() if line.strip()]
    assert runs and runs[0].startswith(prog + " "), runs
    assert "(default: None)" not in text and "(default: )" not in text
    assert not re.search(r"[(\[]'[^']*',", text), "a Python tuple or list repr in --help"
    # One entry per option: at most one default in each.
    entries = re.split(r"\n  (?=-)", head.split("\noptions:\n", 1)[1])
    for entry in entries:
        assert entry.count("default") <= 1, entry
        assert not re.search(r"\w-\n\s+\w", entry), f"a name split at a hyphen: {entry}"


def test_a_list_default_reads_as_names(capsys, monkeypatch):
    text = " ".join(_help("pcdp.cli.eval", capsys, monkeypatch).split())
    assert "(default: nearest, nbvp, tare, ground_truth," in text
