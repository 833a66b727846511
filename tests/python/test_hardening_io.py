"""Hardening of the Python-facing tools: closed stdout ends a tool quietly, damaged finished
demonstration files are refused (or skipped when asked), and one writer per output folder."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from pcdp import _core as core


def _into_closed_pipe(args: list[str]) -> subprocess.CompletedProcess:
    """Runs ``python args`` with stdout a pipe whose reading end is already closed."""
    r, w = os.pipe()
    os.close(r)
    try:
        return subprocess.run(
            [sys.executable, *args], stdout=w, stderr=subprocess.PIPE, text=True, timeout=600
        )
    finally:
        os.close(w)


def _demos(tmp_path: Path, name: str = "demos") -> Path:
    out = tmp_path / name
    core.generate_demos(out, generate=1, size_m=40.0, planners="nearest", episodes_per_planner=3, max_steps=6)
    return out


def test_console_scripts_exit_quietly_into_a_closed_pipe(tmp_path, tiny_models):
    demos = tmp_path / "demos"
    cases = [
        ["-m", "pcdp", "run", "--generate", "1", "--size-m", "40", "--json"],
        ["-m", "pcdp.cli.demos", "--generate", "1", "--size-m", "40", "--planners", "nearest"]
        + ["--episodes-per-planner", "1", "--out", str(demos)],
        ["-m", "pcdp.cli.explore", "--checkpoint", str(tiny_models["pcdp"]), "--generate", "1"]
        + ["--size-m", "40", "--agents", "1", "--max-steps", "2", "--sampler", "ddim:2"],
    ]
    for args in cases:
        done = _into_closed_pipe(args)
        assert done.returncode == 141, (args, done.stderr)
        assert "Traceback" not in done.stderr and "BrokenPipe" not in done.stderr, (args, done.stderr)
        assert "panicked" not in done.stderr, (args, done.stderr)


def test_a_damaged_finished_file_is_refused_and_skip_damaged_reads_up_to_it(tmp_path):
    demos = _demos(tmp_path)
    [path] = core.demo_files(demos)
    whole = core.Dataset(demos, include_failed=True)
    data = bytearray(Path(path).read_bytes())
    data[len(data) // 2] ^= 0xFF
    Path(path).write_bytes(bytes(data))
    with pytest.raises(core.DatasetError, match=r"damaged at byte \d+") as e:
        core.Dataset(demos, include_failed=True)
    assert Path(path).name in str(e.value)
    part = core.Dataset(demos, include_failed=True, skip_damaged=True)
    assert part.episodes < whole.episodes and part.skipped_bytes > 0


def test_a_second_writer_of_an_eval_folder_is_refused_with_the_holders_pid(tmp_path):
    from pcdp.cli.eval import main

    out = tmp_path / "eval"
    out.mkdir()
    argv = ["--generate", "1", "--size-m", "40", "--methods", "nearest", "--agents", "1"]
    argv += ["--max-steps", "3", "--out", str(out)]
    with core.OutputLock(out):
        done = subprocess.run([sys.executable, "-m", "pcdp.cli.eval", *argv], capture_output=True, text=True)
        assert done.returncode == 2, done.stderr
        assert str(out) in done.stderr and f"process {os.getpid()}" in done.stderr, done.stderr
        assert not (out / "results.csv").exists()
    assert main(argv) == 0  # released: the same run goes ahead
    # A lock taken by Rust (the evaluation) refuses a Python holder too.
    ev = core.Evaluation(str(out), ["nearest"], [], generate=1, size_m=40.0, agents=1, max_steps=3)
    with pytest.raises(core.OutputLocked, match=f"process {os.getpid()}"):
        core.OutputLock(out)
    del ev


def test_a_second_trainer_of_a_model_is_refused_with_the_holders_pid(tmp_path, capsys):
    import pcdp.cli.train as tr

    demos = _demos(tmp_path)
    model = tmp_path / "m.safetensors"
    argv = ["--demos", str(demos), "--preset", "cpu", "--planners", "ground_truth", "--out", str(model)]
    with core.OutputLock(tmp_path, ".m.safetensors.lock"):
        assert tr.main([*argv, "--steps", "2"]) == 2
    err = capsys.readouterr().err
    assert str(tmp_path) in err and f"process {os.getpid()}" in err, err
    assert not model.exists()


def test_the_python_lock_names_the_holder_and_lets_go():
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        held = core.OutputLock(d)
        with pytest.raises(core.OutputLocked, match=rf"{d}: .*process {os.getpid()}"):
            core.OutputLock(d)
        held.release()
        core.OutputLock(d).release()
        assert json.loads(Path(d, core.LOCK_FILE).read_text()) == os.getpid()


def test_a_removing_lock_deletes_its_file_when_released_and_refuses_a_second_holder(tmp_path):
    """The checkpoint lock of pcdp-train (``remove=True``): the file is there while held, names
    the holder, and is gone once released (also as a context manager)."""
    held = core.OutputLock(tmp_path, ".m.safetensors.lock", remove=True)
    lock = tmp_path / ".m.safetensors.lock"
    assert held.path == lock and lock.read_text().strip() == str(os.getpid())
    with pytest.raises(core.OutputLocked, match=rf"{tmp_path}: .*process {os.getpid()}"):
        core.OutputLock(tmp_path, ".m.safetensors.lock", remove=True)
    held.release()
    held.release()  # a second release does nothing
    assert not lock.exists()
    with core.OutputLock(tmp_path, ".m.safetensors.lock", remove=True):
        assert lock.exists()
    assert not lock.exists()
    with pytest.raises(FileNotFoundError, match="cannot take the lock"):
        core.OutputLock(tmp_path / "missing")


def _trainable_demos(tmp_path: Path) -> Path:
    out = tmp_path / "gt"
    core.generate_demos(out, generate=2, size_m=40.0, planners="ground_truth", episodes_per_planner=6)
    return out


def test_training_refuses_a_damaged_file_unless_skip_damaged(tmp_path, capsys):
    import pcdp.cli.train as tr

    demos = _trainable_demos(tmp_path)
    [path] = core.demo_files(demos)
    data = bytearray(Path(path).read_bytes())
    data[len(data) * 3 // 4] ^= 0xFF
    Path(path).write_bytes(bytes(data))
    argv = ["--demos", str(demos), "--planners", "ground_truth", "--out", str(tmp_path / "m.safetensors")]
    argv += ["--batch-size", "4", "--holdout-every", "3", "--steps", "2"]
    assert tr.main(argv) == 2
    err = capsys.readouterr().err
    assert "damaged at byte" in err and Path(path).name in err
    assert tr.main([*argv, "--skip-damaged"]) == 0
    assert "skipped" in capsys.readouterr().err


def test_training_exits_quietly_into_a_closed_pipe(tmp_path):
    demos = _trainable_demos(tmp_path)
    args = ["-m", "pcdp.cli.train", "--demos", str(demos), "--planners", "ground_truth"]
    args += [
        "--out",
        str(tmp_path / "m.safetensors"),
        "--batch-size",
        "4",
        "--holdout-every",
        "3",
        "--steps",
        "2",
    ]
    done = _into_closed_pipe(args)
    assert done.returncode == 141, done.stderr
    assert "Traceback" not in done.stderr and "BrokenPipe" not in done.stderr, done.stderr


def test_evaluation_and_dataset_errors_are_mapped_by_variant(tmp_path):
    # I/O failures are Python's own classes (naming the path); the rest stay the library's.
    not_a_folder = tmp_path / "maps.txt"
    not_a_folder.write_text("not maps")
    with pytest.raises(NotADirectoryError, match="maps.txt"):
        core.Evaluation(str(tmp_path / "a"), ["nearest"], [], maps_dir=str(not_a_folder))
    with pytest.raises(FileNotFoundError, match="no_such_maps"):
        core.Evaluation(str(tmp_path / "d"), ["nearest"], [], maps_dir=str(tmp_path / "no_such_maps"))
    with pytest.raises(core.EvalError, match="no \\*.png map files"):
        core.Evaluation(str(tmp_path / "b"), ["nearest"], [], maps_dir=str(tmp_path))
    with pytest.raises(core.ModelError, match="nope"):
        core.Evaluation(str(tmp_path / "c"), ["nope"], [], generate=1, size_m=40.0)
    with pytest.raises(FileNotFoundError, match="missing"):
        core.Dataset(tmp_path / "missing")
