"""Bring your own planner (pcdp.user) as a demonstrator: pcdp-demos records it under its own class
id and name, the data's metadata carries the vocabulary, pcdp-train conditions on the nine
classes and the Rust runtime samples under the ninth id."""

from pathlib import Path

import numpy as np
import pytest

core = pytest.importorskip("pcdp._core")

ROOT = Path(__file__).resolve().parents[2]
UTILITY_PER_METRE = f"py:{ROOT / 'examples/planners/utility_per_metre.py'}:Planner"
BUILT_IN = list(core.DEMONSTRATOR_CLASSES)


def _demos(out, planners, *extra):
    from pcdp.cli.demos import main

    argv = ["--generate", "3", "--size-m", "40", "--episodes-per-planner", "4", "--max-steps", "40"]
    return main([*argv, "--planners", planners, "--out", str(out), *extra])


@pytest.fixture(scope="module")
def user_demos(tmp_path_factory):
    out = tmp_path_factory.mktemp("demos") / "d"
    assert _demos(out, f"nearest,info_gain,{UTILITY_PER_METRE}") == 0
    return out


def test_a_user_planner_is_recorded_under_its_own_class(user_demos):
    files = core.demo_files(user_demos)
    assert core.demo_planner_classes(files) == [*BUILT_IN, "utility_per_metre"]
    ds = core.Dataset(str(user_demos), include_failed=True)
    assert ds.planner_classes == [*BUILT_IN, "utility_per_metre"]
    assert ds.episodes == 12
    ids, counts = np.unique(ds.planner_index(), return_counts=True)
    assert ids.tolist() == [0, 1, 8] and counts.min() > 0
    # The user's episodes are its own: another rule than the built-in classes on the same maps.
    batch = ds.batch(np.flatnonzero(ds.planner_index() == 8)[:4])
    assert batch["planner"].tolist() == [8, 8, 8, 8]


def test_resume_runs_nothing_again_and_another_user_class_set_is_refused(user_demos, capsys, tmp_path):
    assert _demos(user_demos, f"nearest,info_gain,{UTILITY_PER_METRE}", "--resume") == 0
    assert "0 episodes" in capsys.readouterr().out
    # Files that give id 8 to another class do not mix with these.
    other = tmp_path / "other.py"
    source = (ROOT / "examples/planners/utility_per_metre.py").read_text()
    other.write_text(source.replace('"utility_per_metre"', '"other"'))
    mixed = tmp_path / "mixed"
    assert _demos(mixed, f"nearest,py:{other}:Planner") == 0
    files = core.demo_files(user_demos) + core.demo_files(mixed)
    with pytest.raises(core.DatasetError, match="name different planner classes"):
        core.demo_planner_classes(files)


@pytest.mark.parametrize(
    ("body", "message"),
    [
        ("raise RuntimeError('boom')", "plan() raised RuntimeError('boom')"),
        ("return [[-1]] * len(view.agents)", "path [-1] names a node outside"),
    ],
)
def test_a_failing_user_planner_stops_the_run_naming_it(tmp_path, capsys, body, message):
    bad = tmp_path / "bad.py"
    bad.write_text(f"class Planner:\n    name = 'bad'\n\n    def plan(self, view):\n        {body}\n")
    assert _demos(tmp_path / "d", f"nearest,py:{bad}:Planner") == 2
    err = capsys.readouterr().err
    assert message in err and "planner bad, step 0" in err and "episode " in err, err


def test_a_bad_planner_reference_is_refused_before_any_episode(tmp_path, capsys):
    assert _demos(tmp_path / "d", "nearest,py:no/such.py:Planner") == 2
    assert "is not a file" in capsys.readouterr().err
    assert not (tmp_path / "d").exists()


def test_a_model_trained_on_nine_classes_samples_under_the_ninth_id(user_demos, tmp_path):
    import pcdp.cli.train as tr
    from pcdp.checkpoint import load_checkpoint

    out = tmp_path / "nine.safetensors"
    argv = ["--demos", str(user_demos), "--preset", "cpu", "--planners", "all", "--out", str(out)]
    argv += ["--batch-size", "4", "--holdout-every", "3", "--chunk-files", "1", "--chunk-batches", "2"]
    assert tr.main([*argv, "--steps", "2"]) == 0
    net, _ = load_checkpoint(out)
    assert net.config.planners == (*BUILT_IN, "utility_per_metre")
    policy = core.Policy(out, sampler="ddim:2")
    ep = core.Episode(core.Map.generate(40.0, 1), agents=2, seed=3)
    obs = ep.observe()
    ninth = policy.sample_actions(obs, np.array([[8, 9], [8, 8]]), seed=1)
    first = policy.sample_actions(obs, np.array([[0, 9], [0, 8]]), seed=1)
    assert ninth.shape[:3] == (2, 2, 8) and np.isfinite(ninth).all()
    assert not np.array_equal(ninth[0, 0], first[0, 0])  # the ninth id is its own condition
    assert np.array_equal(ninth[1, 1], first[1, 1])  # the same id, the same noise: the same candidate
    with pytest.raises(core.ModelError, match="9"):
        policy.sample_actions(obs, np.array([[10], [8]]), seed=1)
