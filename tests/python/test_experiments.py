"""``experiments/`` holds the analyses (each a script with a ``main()`` that does nothing at
import) and ``benches/python`` the benchmarks only."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SCRIPTS = sorted((ROOT / "experiments").glob("*.py"))


def test_benches_hold_benchmarks_only():
    assert sorted(p.name for p in (ROOT / "benches/python").glob("*.py")) == sorted(
        p.name for p in (ROOT / "benches/python").glob("bench_*.py")
    )
    assert SCRIPTS


def test_no_experiment_does_work_at_import(tmp_path):
    """Imported (not run), every script defines ``main`` and leaves nothing behind: no output and
    no temporary folder (torch's own compile cache aside). One process imports them all."""
    code = (
        "import importlib.util, sys\n"
        "sys.argv = ['experiment']\n"
        f"for path in {[str(p) for p in SCRIPTS]!r}:\n"
        "    spec = importlib.util.spec_from_file_location('experiment', path)\n"
        "    module = importlib.util.module_from_spec(spec)\n"
        "    spec.loader.exec_module(module)\n"
        "    assert callable(module.main), path\n"
    )
    env = {**os.environ, "TMPDIR": str(tmp_path)}
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert done.stdout == ""
    assert [p.name for p in tmp_path.iterdir() if not p.name.startswith("torchinductor")] == []


@pytest.mark.parametrize("path", SCRIPTS, ids=lambda p: p.name)
def test_an_experiment_runs_main_when_run(path):
    assert path.read_text().rstrip().endswith('if __name__ == "__main__":\n    main()'), path.name
