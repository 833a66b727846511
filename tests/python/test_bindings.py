"""The native module ``pcdp._core``: conversions, shapes, and Rust errors as Python exceptions."""

import numpy as np
import pytest

core = pytest.importorskip("pcdp._core")


@pytest.fixture(scope="module")
def small_map():
    return core.Map.generate(45.0, 3)


def test_map_generate_info_and_round_trip(small_map, tmp_path):
    info = small_map.info()
    assert info["width_cells"] == small_map.width and info["lattice_nodes"] > 5
    assert info["free_cells"] == info["connected_free_cells"]
    truth = small_map.truth()
    assert truth.shape == (small_map.height, small_map.width) and set(np.unique(truth)) <= {1, 2}
    path = tmp_path / "m.png"
    small_map.save(path)
    back = core.Map.load(path)
    assert back.start == small_map.start and np.array_equal(back.truth(), truth)


def test_bad_map_files_raise_python_exceptions(tmp_path):
    with pytest.raises(FileNotFoundError, match="nope.png"):
        core.Map.load(tmp_path / "nope.png")
    bad = tmp_path / "corrupt.png"
    bad.write_bytes(b"\x89PNG\r\n\x1a\n garbage")
    with pytest.raises(core.MapError, match="corrupt.png"):
        core.Map.load(bad)
    assert issubclass(core.MapError, ValueError)
    with pytest.raises(core.MapError, match="size"):
        core.Map.generate(7.0, 0)


def test_observations_are_one_padded_batch(small_map):
    ep = core.Episode(small_map, agents=3, seed=2)
    obs = ep.observe()
    a, t, n, f = obs["features"].shape
    assert (a, t, f) == (3, 2, 5)
    assert obs["node_mask"].shape == (3, 2, n) and obs["neighbours"].shape == (3, 2, n, 25)
    assert obs["current"].shape == (3, 2)
    # Each agent sees itself at its current node (occupancy -1) and the others at +1.
    for i in range(3):
        cur = obs["current"][i, 1]
        assert obs["features"][i, 1, cur, 4] == -1.0
        assert (obs["features"][i, 1, :, 4] == 1.0).sum() == 2
        # Every real node lists itself among its neighbours; padding has none.
        real = obs["node_mask"][i, 1]
        nb = obs["neighbours"][i, 1]
        assert all(k in nb[k] for k in np.flatnonzero(real))
        assert (nb[~real] == -1).all()


def test_candidate_steps_and_shape_errors(small_map):
    ep = core.Episode(small_map, agents=2, seed=0)
    cand = np.zeros((2, 8, 8, 2), dtype=np.int64)
    cand[:, :, :, 0] = np.arange(-2, 6).clip(-2, 2)[None, :, None]
    chosen = ep.step_candidates(cand, selector="exhaustive")
    assert len(chosen) == 2 and all(0 <= c < 8 for c in chosen) and ep.steps == 1
    with pytest.raises(core.RerankError, match="shape"):
        ep.step_candidates(np.zeros((3, 8, 8, 2), dtype=np.int64))
    with pytest.raises(core.RerankError, match="unknown selector"):
        ep.step_candidates(cand, selector="psychic")
    with pytest.raises(core.EpisodeError, match="shape"):
        ep.step_actions(np.zeros((5, 2), dtype=np.int64))
    with pytest.raises(core.EpisodeError, match="unknown planner"):
        ep.run_planner("psychic")
    with pytest.raises(core.EpisodeError, match="at least 1 agent"):
        core.Episode(small_map, agents=0)


def test_classical_planner_episode_metrics(small_map):
    m = core.Episode(small_map, agents=2, seed=1).run_planner("nearest")
    assert m["success"] and len(m["travel_m"]) == 2
    assert m["d_max"] == max(m["travel_m"]) and m["d_sum"] == pytest.approx(sum(m["travel_m"]))


def test_demonstrations_to_training_windows(tmp_path):
    out = tmp_path / "demos"
    report = core.generate_demos(
        out, generate=3, size_m=40.0, planners="nearest,directional_+x", episodes_per_planner=2
    )
    assert report["generated"] == 4 and report["already_done"] == 0 and report["files"]
    ds = core.Dataset(out)
    assert ds.episodes == 4 and len(ds) > 4
    planners = ds.planner_index()
    assert set(planners) == {0, 2}
    idx = np.arange(min(len(ds), 16))
    b = ds.batch(idx)
    assert b["actions"].shape == (len(idx), 8, 2) and b["features"].shape[:2] == (len(idx), 2)
    assert ((b["actions"] >= -2) & (b["actions"] <= 2)).all()
    assert np.array_equal(b["planner"], planners[idx])
    # The first window of an episode pads its past: both frames equal, previous action a stay.
    assert np.array_equal(b["features"][0, 0], b["features"][0, 1]) and (b["actions"][0, 0] == 0).all()
    with pytest.raises(core.DatasetError, match="out of range"):
        ds.batch(np.array([len(ds)]))
    # Errors by variant: a missing folder is Python's own FileNotFoundError, naming it.
    with pytest.raises(FileNotFoundError, match="missing"):
        core.Dataset(tmp_path / "missing")
    only = core.Dataset(out, planners=["directional_+x"])
    assert set(only.planner_index()) == {2}


def test_physics_episodes_report_their_robots():
    from pcdp import _core

    ep = _core.Episode(_core.Map.generate(40.0, 1), agents=2, seed=0, physics=True)
    m = ep.run_planner("nearest")
    ph = m["physics"]
    assert m["success"] and ph["makespan_s"] > 0 and len(ph["driven_m"]) == 2
    assert set(ph) == {"makespan_s", "driven_m", "collisions", "wall_contacts", "near_misses", "blocked_hops"}
    plain = _core.Episode(_core.Map.generate(40.0, 1), agents=2, seed=0).run_planner("nearest")
    assert "physics" not in plain
