"""pcdp-eval end to end (the Rust evaluation): every method on one small map with tiny models,
resume, model and spec identity, bad models."""

import csv
import json
from dataclasses import replace

import pytest

from pcdp.checkpoint import save_checkpoint
from pcdp.cli.eval import DEFAULT_METHODS
from pcdp.model import PolicyNetwork

core = pytest.importorskip("pcdp._core")


def _config(tiny_models):
    from pcdp.checkpoint import read_metadata

    return read_metadata(tiny_models["dare"])[0]


def _presets() -> list[str]:
    """Every learned preset of ``pcdp methods``."""
    import subprocess
    import sys

    text = subprocess.run(
        [sys.executable, "-m", "pcdp", "methods"], capture_output=True, text=True, check=True
    ).stdout
    return [line.split()[0] for line in text.splitlines() if line.startswith("  ")]


def _argv(models_dir, out, methods):
    argv = ["--generate", "1", "--size-m", "45", "--agents", "2", "--max-steps", "4", "--out", str(out)]
    argv += ["--methods", ",".join(methods), "--sampler", "ddim:2", "--threads", "1", "--quiet"]
    return argv + ["--models", str(models_dir)]


def test_every_method_on_one_map_writes_a_table_and_resume_skips_finished_episodes(
    tiny_models, tiny_models_dir, tmp_path, capsys
):
    from pcdp.cli.eval import main

    methods = list(dict.fromkeys(list(DEFAULT_METHODS) + _presets()))
    assert "pcdpteam3-teamtour-tare" in methods
    out = tmp_path / "eval"
    assert main(_argv(tiny_models_dir, out, methods)) == 0
    table = (out / "table.md").read_text()
    for m in methods:
        assert f"| {m}" in table
    assert "Stand-still rate" in table and "Planning per step (ms)" in table
    with open(out / "results.csv") as f:
        rows = list(csv.DictReader(f))
    assert sorted(r["method"] for r in rows) == sorted(methods)
    assert len({r["seed"] for r in rows}) == 1  # the same episode for every method
    learned = json.loads((out / "eval.json").read_text())["learned"]
    assert learned["pcdp-rerank"]["spec"] == "pcdp/per-planner:1/joint/paper"
    assert len(learned["pcdp-rerank"]["model_sha256"]) == 64
    sha = learned["pcdp-rerank"]["model_sha256"][:12]
    assert f"| pcdp-rerank | `pcdp/per-planner:1/joint/paper` | {sha} | ddim:2 | 0 |" in table
    before = (out / "results.csv").read_bytes()
    capsys.readouterr()
    # Everything is finished: a rerun runs nothing and leaves the results as they were.
    assert main(_argv(tiny_models_dir, out, methods)) == 0
    assert (out / "results.csv").read_bytes() == before
    # Another sampler, or a changed model file, cannot extend these results.
    other = [a if a != "ddim:2" else "ddpm:3" for a in _argv(tiny_models_dir, out, methods)]
    assert main(other) == 2 and "ddpm:3" in capsys.readouterr().err
    save_checkpoint(tiny_models["dare"], PolicyNetwork(replace(_config(tiny_models), model_dim=64)))
    assert main(_argv(tiny_models_dir, out, methods)) == 2
    assert "model sha256" in capsys.readouterr().err


def test_a_spec_is_a_row_and_the_same_name_with_another_spec_cannot_extend_it(
    tiny_models_dir, tmp_path, capsys
):
    from pcdp.cli.eval import main

    out = tmp_path / "spec"
    spec = "dare/samples:3/joint/frontier_gain"
    assert main(_argv(tiny_models_dir, out, ["nearest", spec])) == 0
    assert f"| {spec}" in (out / "table.md").read_text()
    capsys.readouterr()
    assert main(_argv(tiny_models_dir, out, ["pcdp-rerenk"])) == 2
    assert "closest: pcdp-rerank" in capsys.readouterr().err


def test_rerun_replaces_the_rows_of_a_changed_model_and_keeps_the_others(
    tiny_models, tiny_models_dir, tmp_path, capsys
):
    from pcdp.cli.eval import main

    methods = ["nearest", "dare-independent", "dare-rerank", "pcdp-rerank"]
    out = tmp_path / "rerun"
    assert main(_argv(tiny_models_dir, out, methods)) == 0
    with open(out / "results.csv") as f:
        before = {r["method"]: r for r in csv.DictReader(f)}
    save_checkpoint(tiny_models["dare"], PolicyNetwork(replace(_config(tiny_models), model_dim=64)))
    capsys.readouterr()
    # Re-running one of the two dare rows would leave the other on the old model: refused.
    assert main(_argv(tiny_models_dir, out, methods) + ["--rerun", "dare-rerank"]) == 2
    assert "dare-independent was" in capsys.readouterr().err
    assert not (out / "results.rerun-1.csv").exists()
    assert main(_argv(tiny_models_dir, out, methods) + ["--rerun", "nearest,oracle"]) == 2
    assert "not in --methods" in capsys.readouterr().err
    assert main(_argv(tiny_models_dir, out, methods) + ["--rerun", "dare-independent,dare-rerank"]) == 0
    with open(out / "results.csv") as f:
        after = {r["method"]: r for r in csv.DictReader(f)}
    assert sorted(after) == sorted(methods)
    for m in ("nearest", "pcdp-rerank"):  # kept as they were, timing included
        assert after[m] == before[m]
    with open(out / "results.rerun-1.csv") as f:
        assert {r["method"]: r for r in csv.DictReader(f)} == before
    # The folder now records the new model: a plain resume runs nothing and is accepted.
    assert main(_argv(tiny_models_dir, out, methods)) == 0


def test_a_missing_or_mismatched_checkpoint_is_a_clear_error(tiny_models, tiny_models_dir, tmp_path, capsys):
    from pcdp.cli.eval import main

    index = tiny_models_dir / "index.json"
    entries = json.loads(index.read_text())
    for e in entries:
        if e["name"] == "pcdp":
            e["file"] = "nope.safetensors"
    index.write_text(json.dumps(entries))
    assert main(_argv(tiny_models_dir, tmp_path / "a", ["pcdp-rerank"])) == 2
    assert "nope.safetensors" in capsys.readouterr().err
    for e in entries:
        if e["name"] == "pcdp":
            e["file"] = tiny_models["dare"].name
    index.write_text(json.dumps(entries))
    assert main(_argv(tiny_models_dir, tmp_path / "b", ["pcdp-rerank"])) == 2
    err = capsys.readouterr().err
    assert "dare.safetensors" in err and "not planner-conditioned" in err


def test_unknown_methods_are_refused(tiny_models_dir, tmp_path, capsys):
    from pcdp.cli.eval import main

    assert main(_argv(tiny_models_dir, tmp_path / "c", ["nearest", "oracle"])) == 2
    assert "oracle" in capsys.readouterr().err


def test_physics_evaluation_drives_every_row_and_adds_its_columns(tiny_models_dir, tmp_path, capsys):
    from pcdp.cli.eval import main

    out = tmp_path / "physics"
    assert main(_argv(tiny_models_dir, out, ["nearest", "dare-independent"]) + ["--physics"]) == 0
    with open(out / "results.csv") as f:
        rows = list(csv.DictReader(f))
    assert sorted(r["method"] for r in rows) == ["dare-independent", "nearest"]
    for r in rows:
        assert float(r["makespan_s"]) > 0 and r["collisions"].isdigit() and "driven_m_1" in r
    assert "## Physics" in (out / "table.md").read_text()
    capsys.readouterr()
    # The same folder without --physics is another evaluation.
    assert main(_argv(tiny_models_dir, out, ["nearest"])) == 2
    assert "physics" in capsys.readouterr().err


def test_sampling_seed_resamples_the_diffusion_rows_only_and_is_part_of_the_folder(
    tiny_models_dir, tmp_path, capsys
):
    from pcdp.cli.eval import main

    methods = ["nearest", "dare-rerank"]
    rows = {}
    for seed in (0, 1):
        out = tmp_path / f"s{seed}"
        assert main(_argv(tiny_models_dir, out, methods) + ["--sampling-seed", str(seed)]) == 0
        with open(out / "results.csv") as f:
            rows[seed] = {r["method"]: r for r in csv.DictReader(f)}
    assert rows[0]["nearest"]["seed"] == rows[1]["nearest"]["seed"]  # same maps and starts
    assert rows[0]["nearest"]["d_sum"] == rows[1]["nearest"]["d_sum"]
    assert rows[0]["dare-rerank"]["d_sum"] != rows[1]["dare-rerank"]["d_sum"]
    capsys.readouterr()
    other = _argv(tiny_models_dir, tmp_path / "s1", methods) + ["--sampling-seed", "2"]
    assert main(other) == 2 and "sampling seed 2" in capsys.readouterr().err


def test_stall_recovery_adds_its_column_and_section_and_is_part_of_the_folder(
    tiny_models_dir, tmp_path, capsys
):
    from pcdp.cli.eval import main

    out = tmp_path / "recovery"
    argv = [a if a != "4" else "12" for a in _argv(tiny_models_dir, out, ["nearest", "dare-independent"])]
    assert main(argv + ["--recovery", "1"]) == 0
    with open(out / "results.csv") as f:
        rows = {r["method"]: r for r in csv.DictReader(f)}
    assert list(rows["nearest"])[-1] == "recovery_steps"
    assert rows["nearest"]["recovery_steps"] == "0"  # classical planners never use it
    assert 0 <= int(rows["dare-independent"]["recovery_steps"]) <= int(rows["dare-independent"]["steps"])
    table = (out / "table.md").read_text()
    assert "## Stall recovery" in table and "after 1 decisions in which no useful node was used up" in table
    capsys.readouterr()
    # The same folder without it, or with another window, is another evaluation.
    assert main(argv) == 2 and "stall recovery" in capsys.readouterr().err
    assert main(argv + ["--recovery", "2"]) == 2 and "stall recovery" in capsys.readouterr().err
    with pytest.raises(SystemExit) as e:
        main(argv + ["--recovery", "0"])
    assert e.value.code == 2 and "--recovery" in capsys.readouterr().err


def test_the_recovery_moves_a_team_whose_candidates_all_stay():
    import numpy as np

    m = core.Map.generate(45.0, 0)
    stay = np.zeros((2, 3, 7, 2), dtype=np.int64)
    plain = core.Episode(m, agents=2, seed=0, max_steps=10)
    rescued = core.Episode(m, agents=2, seed=0, max_steps=10, recovery=2)
    while not plain.finished:
        plain.step_candidates(stay)
    while not rescued.finished:
        rescued.step_candidates(stay)
    assert plain.metrics()["d_max"] == 0.0 and "recovery_steps" not in plain.metrics()
    assert rescued.metrics()["d_max"] > 0.0 and rescued.metrics()["recovery_steps"] > 0


def test_it_prints_a_short_table_and_a_line_that_reads_it_or_with_json_the_summary(
    tiny_models_dir, tmp_path, capsys
):
    from pcdp.cli.eval import main

    out = tmp_path / "brief"
    assert main(_argv(tiny_models_dir, out, ["nearest", "tare", "dare-rerank"])) == 0
    text = capsys.readouterr().out
    lines = text.splitlines()
    assert lines[2].split() == ["method", "success", "D_max", "D_sum", "imbalance", "ms/decision"]
    assert [line.split()[0] for line in lines[3:6]] == ["nearest", "tare", "dare-rerank"]
    assert "finishes fastest here" in lines[-2] and "## Diagnostics" not in text
    assert str(out / "table.md") in lines[-1] and (out / "table.md").is_file()  # written either way
    # --json: the machine output, summary.json as written (the finished run prints at once).
    assert main(_argv(tiny_models_dir, out, ["nearest", "tare", "dare-rerank"]) + ["--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed == json.loads((out / "summary.json").read_text())
    assert [r["method"] for r in printed["methods"]] == ["nearest", "tare", "dare-rerank"]


def test_a_task_elsewhere_refuses_a_model_of_another_hash(tiny_models_dir, tmp_path):
    ev = core.Evaluation(
        str(tmp_path / "h"), ["nearest", "pcdp-rerank"], generate=1, size_m=45.0, agents=2,
        max_steps=3, models=str(tiny_models_dir),
    )  # fmt: skip
    spec, digest = ev.learned["pcdp-rerank"]
    assert spec == "pcdp/per-planner:1/joint/paper" and len(digest) == 64
    ok = core.run_episode(ev.spec(0), "pcdp-rerank", models=str(tiny_models_dir), model_sha256=digest)
    assert json.loads(ok)["steps"] == 3
    with pytest.raises(core.ModelError, match="the run's model is 0000"):
        core.run_episode(ev.spec(0), "pcdp-rerank", models=str(tiny_models_dir), model_sha256="0000")
