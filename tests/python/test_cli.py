"""``python -m pcdp`` runs the Rust command line inside the extension."""

import json
import subprocess
import sys

from pcdp.__main__ import main


def test_python_m_pcdp_runs_the_rust_commands(tmp_path, capfd):
    assert (
        main(["maps", "generate", "--size-m", "40", "--count", "2", "--seed", "7", "--out", str(tmp_path)])
        == 0
    )
    assert sorted(p.name for p in tmp_path.iterdir()) == ["7.png", "8.png"]
    capfd.readouterr()
    assert main(["run", "--map", str(tmp_path / "7.png"), "--agents", "2", "--json"]) == 0
    out = json.loads(capfd.readouterr().out)
    assert out["agents"] == 2 and out["map"].endswith("7.png") and out["success"] is True


def test_bad_command_lines_exit_2_and_failures_exit_1(tmp_path, capfd):
    assert main(["run", "--no-such-flag"]) == 2
    assert "--no-such-flag" in capfd.readouterr().err
    assert main(["run", "--map", str(tmp_path / "missing.png")]) == 1
    assert "missing.png" in capfd.readouterr().err
    assert main(["--version"]) == 0


def test_module_entry_point():
    done = subprocess.run([sys.executable, "-m", "pcdp", "--help"], capture_output=True, text=True)
    assert done.returncode == 0 and "maps" in done.stdout and "eval" in done.stdout


def test_help_screens_show_every_default(monkeypatch):
    """Every option of pcdp-eval, pcdp-explore and pcdp-train with a default has help text, so
    ``--help`` (ArgumentDefaultsHelpFormatter) shows the default."""
    import argparse
    import importlib

    parsers = []

    def grab(self, args=None, namespace=None):
        parsers.append(self)
        raise SystemExit(0)

    monkeypatch.setattr(argparse.ArgumentParser, "parse_args", grab)
    for name in ("pcdp.cli.eval", "pcdp.cli.explore", "pcdp.cli.train"):
        try:
            importlib.import_module(name).parse_args([])
        except SystemExit:
            pass
    assert len(parsers) == 3
    for p in parsers:
        assert issubclass(p.formatter_class, argparse.ArgumentDefaultsHelpFormatter), p.prog
        text = p.format_help()
        assert "(default: None)" not in text and "('ddim', 10)" not in text, p.prog
        quiet = [
            a.option_strings
            for a in p._actions
            if a.option_strings and a.default not in (None, False, argparse.SUPPRESS) and not a.help
        ]
        assert quiet == [], p.prog
