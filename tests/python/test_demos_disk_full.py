"""``pcdp-demos`` when a write fails: a real limit (bash's ``ulimit -f`` in the child, SIGXFSZ
ignored, so a write past it fails with EFBIG as a full disk fails with ENOSPC). It stops with
one line naming the file and the problem, keeps the complete episodes readable, and resumes."""

import shutil
import subprocess
import sys

import pytest

core = pytest.importorskip("pcdp._core")

ARGS = ["--generate", "3", "--size-m", "50", "--planners", "nearest,tare", "--episodes-per-planner", "6"]
ARGS += ["--seed", "3", "--agents", "1"]


def _demos(out, *extra, limit_kib=None):
    argv = [sys.executable, "-m", "pcdp.cli.demos", *ARGS, "--out", str(out), *extra]
    if limit_kib is None:
        return subprocess.run(argv, capture_output=True, text=True)
    quoted = " ".join(f"'{a}'" for a in argv)
    script = f"trap '' XFSZ; ulimit -f {limit_kib}; exec {quoted}"
    return subprocess.run(["bash", "-c", script], capture_output=True, text=True)


def _dataset(out):
    return core.Dataset(str(out), include_failed=True)


@pytest.mark.skipif(shutil.which("bash") is None, reason="needs bash for ulimit")
def test_a_failed_write_stops_with_the_file_and_the_reason_and_resumes(tmp_path):
    whole = tmp_path / "whole"
    assert _demos(whole).returncode == 0, "the uninterrupted run"
    total = sum(f.stat().st_size for f in whole.glob("*.mcap"))
    cut = tmp_path / "cut"
    r = _demos(cut, limit_kib=total // 2 // 1024)
    assert r.returncode == 2, r.stderr
    partial = cut / "shard1of1-part0000.mcap.partial"
    line = r.stderr.strip().splitlines()[-1]
    assert line.startswith(f"pcdp-demos: {partial}: cannot write episode"), r.stderr
    assert "File too large" in line and "complete episode(s)" in line, r.stderr
    assert "Traceback" not in r.stderr
    assert [p.name for p in core.demo_files(str(cut))] == [partial.name]
    kept, expected = _dataset(cut), _dataset(whole)
    assert 0 < kept.episodes < expected.episodes
    assert kept.skipped_bytes == 0, "nothing torn after the complete episodes"
    r = _demos(cut, "--resume")
    assert r.returncode == 0, r.stderr
    resumed = _dataset(cut)
    assert resumed.episodes == expected.episodes and len(resumed) == len(expected)
    assert (resumed.episode_index() == expected.episode_index()).all()
    assert not list(cut.glob("*.partial"))
