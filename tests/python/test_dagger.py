"""DAgger take-overs (`pcdp.dagger`, `pcdp-dagger`): what is recorded, read back and resumed."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from pcdp import _core
from pcdp.cli.dagger import main
from pcdp.dagger import INDEX_BASE


def argv(tiny_models, out, *extra):
    return [
        "--generate", "2", "--size-m", "45", "--seed", "1", "--agents", "2", "--max-steps", "12",
        "--method", "dare-independent", "--checkpoint", str(tiny_models["dare"]),
        "--experts", "nearest,tare", "--from-explored", "0", "--every", "3", "--max-take-overs", "3",
        "--out", str(out), *extra,
    ]  # fmt: skip


def test_take_overs_are_recorded_as_demonstrations_and_a_rerun_resumes(tiny_models, tmp_path, capsys):
    out = tmp_path / "dagger"
    assert main(argv(tiny_models, out)) == 0
    totals = json.loads(capsys.readouterr().out)
    records = [json.loads((out / f"dagger-{i:06d}.json").read_text()) for i in range(2)]
    assert totals["episodes"] == 2 and totals["take_overs"] == sum(len(r["take_overs"]) for r in records)
    for r in records:
        steps = [t["step"] for t in r["take_overs"]]
        # every third decision from the first one on, at most three, while the episode runs
        assert steps == [s for s in (1, 4, 7) if s < r["metrics"]["steps"]][:3] and steps
        assert [t["expert"] for t in r["take_overs"]] == ["nearest", "tare", "nearest"][: len(steps)]
        # a take-over drives at most the decisions left
        assert all(1 <= t["steps"] <= 12 - t["step"] for t in r["take_overs"])

    ds = _core.Dataset(str(out), planners=None, include_failed=True)
    want = {INDEX_BASE * (r["seed"] + 1) + k for r in records for k in range(len(r["take_overs"]))}
    assert set(np.unique(ds.episode_index()).tolist()) == want
    # one window per agent and recorded step, each with its demonstrator's class
    assert len(ds) == 2 * sum(t["steps"] for r in records for t in r["take_overs"])
    classes = list(_core.DEMONSTRATOR_CLASSES)
    planner_of = {
        INDEX_BASE * (r["seed"] + 1) + k: classes.index(t["expert"])
        for r in records
        for k, t in enumerate(r["take_overs"])
    }
    got = dict(zip(ds.episode_index().tolist(), ds.planner_index().tolist(), strict=True))
    assert got == planner_of

    # the same run again finds every episode done and writes nothing
    before = {p.name: p.stat().st_mtime_ns for p in out.iterdir()}
    assert main(argv(tiny_models, out)) == 0
    assert json.loads(capsys.readouterr().out) == totals
    assert {p.name: p.stat().st_mtime_ns for p in out.iterdir()} == before
    # a lost record re-runs its episode only, to the same file content
    demo = (out / "dagger-000001.mcap").read_bytes()
    (out / "dagger-000001.json").unlink()
    assert main(argv(tiny_models, out)) == 0
    capsys.readouterr()
    assert (out / "dagger-000001.mcap").read_bytes() == demo
    assert (out / "dagger-000000.mcap").stat().st_mtime_ns == before["dagger-000000.mcap"]


def test_other_settings_and_bad_experts_are_refused(tiny_models, tmp_path, capsys):
    out = tmp_path / "dagger"
    assert main(argv(tiny_models, out, "--shard", "2/2")) == 0
    assert sorted(p.name for p in out.glob("*.json") if p.name != "dagger.json") == ["dagger-000001.json"]
    capsys.readouterr()
    assert main(argv(tiny_models, out, "--every", "2")) == 2
    assert "other settings (every)" in capsys.readouterr().err
    assert main(argv(tiny_models, tmp_path / "b", "--experts", "nearest,astar")) == 2
    assert "not demonstrator classes: astar" in capsys.readouterr().err
    # a run from other seeds numbers its take-overs apart: one folder of links reads both
    other = tmp_path / "other"
    assert main(argv(tiny_models, other, "--shard", "2/2", "--seed", "5")) == 0
    capsys.readouterr()
    both = tmp_path / "both"
    both.mkdir()
    for run in (out, other):
        (both / f"{run.name}.mcap").symlink_to(run / "dagger-000001.mcap")
    counts = [_core.Dataset(str(d), planners=None, include_failed=True).episodes for d in (out, other, both)]
    assert counts[2] == counts[0] + counts[1] > 0


def test_the_settings_name_the_resolved_spec_and_the_model_hash_and_a_bad_method_writes_nothing(
    tiny_models, tmp_path, capsys
):
    import hashlib

    out = tmp_path / "dagger"
    assert main(argv(tiny_models, out, "--shard", "2/2")) == 0
    capsys.readouterr()
    settings = json.loads((out / "dagger.json").read_text())
    # --checkpoint takes the place of the preset's model
    assert settings["spec"] == f"{tiny_models['dare']}/samples:1/independent/paper"
    assert settings["model_sha256"] == hashlib.sha256(Path(tiny_models["dare"]).read_bytes()).hexdigest()
    for method, error in [("nearest", "is a planner"), ("dare-rerak", "closest: dare-rerank")]:
        bad = argv(tiny_models, tmp_path / method, "--shard", "2/2")
        bad[bad.index("dare-independent")] = method
        bad.remove("--checkpoint")
        bad.remove(str(tiny_models["dare"]))
        assert main(bad) == 2
        assert error in capsys.readouterr().err
        assert not (tmp_path / method).exists()


def test_the_learned_episodes_need_no_torch(tiny_models, tmp_path, no_torch_env):
    # The Rust runtime samples them.
    import subprocess
    import sys

    code = "import sys; from pcdp.cli.dagger import main; sys.exit(main(sys.argv[1:]))"
    out = tmp_path / "dagger"
    ran = subprocess.run(
        [sys.executable, "-c", code, *argv(tiny_models, out, "--shard", "2/2")],
        env=no_torch_env,
        capture_output=True,
        text=True,
    )
    assert ran.returncode == 0, ran.stderr
    assert json.loads(ran.stdout)["take_overs"] >= 1


def test_a_demo_file_needs_a_map_and_an_mcap_name(tmp_path):
    episode = _core.Episode(_core.Map.generate(45.0, 1), agents=1, seed=0, max_steps=3)
    with pytest.raises(_core.DatasetError, match="must end in .mcap"):
        _core.DemoFile(str(tmp_path / "x.bin"))
    demo = _core.DemoFile(str(tmp_path / "x.mcap"))
    with pytest.raises(_core.DatasetError, match="name the map"):
        demo.record(episode, "nearest", index=0, seed=0)
    with pytest.raises(_core.DatasetError, match="not a demonstrator class"):
        demo.record(episode, "astar", index=0, seed=0, generated=(1, 45.0))
    assert demo.close() is False and not (tmp_path / "x.mcap").exists()
    assert episode.steps == 0


def test_map_folders_are_picked_as_pcdp_eval_picks_them(tmp_path):
    from pcdp.cli.dagger import learned_episodes, parse_args

    for name in ("1.png", "2.png", "10.png", "a.png"):
        _core.Map.generate(45.0, 1).save(str(tmp_path / name))
    argv = ["--maps", str(tmp_path), "--first", "1", "--count", "2", "--seed", "7"]
    args = parse_args([*argv, "--method", "dare-independent", "--out", str(tmp_path / "out")])
    specs = learned_episodes(args)
    # positions 1..3 in numeric order (2.png, 10.png), in string order as DARE's episodes
    assert [Path(s.map_file).name for s in specs] == ["10.png", "2.png"]
    assert [(s.index, s.seed, s.generated) for s in specs] == [(0, 7, None), (1, 8, None)]
