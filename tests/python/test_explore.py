"""The policy-driven exploration loop of every diffusion method, the GIF of a run and pcdp-explore."""

import json

import numpy as np
import pytest
from PIL import Image

from pcdp.checkpoint import save_checkpoint
from pcdp.gif import PANEL_PX, GifRecorder, panel_height
from pcdp.methods import DIFFUSION_METHODS, DiffusionMethod, run_diffusion_episode
from pcdp.model import PolicyNetwork
from pcdp.policy import Policy

core = pytest.importorskip("pcdp._core")


@pytest.mark.parametrize("name", sorted(DIFFUSION_METHODS))
def test_every_method_runs_an_episode_without_shared_nodes(tiny_config, name):
    policy = Policy(PolicyNetwork(tiny_config), method="ddim", steps=2)
    episode = core.Episode(core.Map.generate(45.0, 1), agents=2, seed=0, max_steps=4)
    m = run_diffusion_episode(policy, DIFFUSION_METHODS[name], episode, seed=0)
    assert episode.steps == 4 or m["success"]
    assert len(m["travel_m"]) == 2 and m["d_sum"] >= 0.0
    assert 0.0 <= m["stand_still_rate"] <= 1.0 and 0.0 <= m["return_rate"] <= 1.0
    assert m["plan_ms_per_step"] > 0.0  # sampling time is counted
    assert len(set(episode.agent_cells)) == 2  # never two agents on one node


def test_k_candidates_reach_the_selector(tiny_config):
    policy = Policy(PolicyNetwork(tiny_config), method="ddim", steps=2)
    episode = core.Episode(core.Map.generate(45.0, 1), agents=3, seed=0, max_steps=3)
    seen = []
    method = DiffusionMethod("dare", "null", "exhaustive", "frontier_gain", k=5)
    run_diffusion_episode(policy, method, episode, on_step=lambda e, c, cand, ch: seen.append((cand, ch)))
    assert len(seen) == episode.steps
    for cand, chosen in seen:
        assert cand.shape == (3, 5, 7, 2) and all(0 <= k < 5 for k in chosen)


def test_planner_candidates_come_in_whole_rounds_of_ids(tiny_config):
    policy = Policy(PolicyNetwork(tiny_config), method="ddim", steps=2)
    seen = []
    episode = core.Episode(core.Map.generate(45.0, 1), agents=2, seed=0, max_steps=2)
    two_rounds = DiffusionMethod("pcdp", "planner", "independent", "team_tour", k=16, extra="tare")
    run_diffusion_episode(policy, two_rounds, episode, on_step=lambda e, c, cand, ch: seen.append(cand))
    assert [c.shape for c in seen] == [(2, 17, 7, 2)] * episode.steps  # 16 + TARE's plan
    episode = core.Episode(core.Map.generate(45.0, 1), agents=2, seed=0, max_steps=2)
    twelve = DiffusionMethod("pcdp", "planner", "exhaustive", "paper", k=12)
    with pytest.raises(ValueError, match="multiple of the model's 8 planner ids"):
        run_diffusion_episode(policy, twelve, episode)


def test_a_planner_plan_is_its_moves_on_a_copy_and_the_extra_candidate(tiny_config):
    from pcdp.methods import planner_plan

    for planner in ("nearest", "tare"):  # tare: its kept state travels with the copy
        episode = core.Episode(core.Map.generate(45.0, 1), agents=2, seed=0, max_steps=12)
        for _ in range(3):  # later decisions too, where TARE has a tour to carry
            episode.step_planner(planner)
        cells = episode.agent_cells
        plan = planner_plan(episode, planner, 4)
        assert episode.agent_cells == cells and episode.steps == 3  # the episode did not move
        assert plan.shape == (2, 4, 2)
        for t in range(4):  # stepping the real episode with the planner follows the plan
            assert np.array_equal(episode.planner_moves(planner), plan[:, t]), (planner, t)
            episode.step_planner(planner)
    policy = Policy(PolicyNetwork(tiny_config), method="ddim", steps=2)
    episode = core.Episode(core.Map.generate(45.0, 1), agents=2, seed=0, max_steps=3)
    seen = []
    method = DiffusionMethod("dare", "null", "exhaustive", "frontier_gain", k=3, extra="nearest")
    run_diffusion_episode(policy, method, episode, on_step=lambda e, c, cand, ch: seen.append(cand))
    assert seen and all(cand.shape == (2, 4, 7, 2) for cand in seen)


def test_each_kept_planner_keeps_its_state_and_solo_plans_each_agent_alone():
    from pcdp.methods import planner_plan

    # Asking another planner, or TARE of another seed, in between does not reset TARE: its
    # moves follow its own row's; the episode's seed is the default instance.
    own = core.Episode(core.Map.generate(45.0, 1), agents=2, seed=0, max_steps=8)
    mixed = own.copy()
    while not own.finished:
        mixed.planner_moves("nearest")
        mixed.planner_moves("tare", seed=99)
        moves = mixed.planner_moves("tare", seed=0 if own.steps % 2 else None)
        expected = own.planner_moves("tare")
        assert np.array_equal(moves, expected), own.steps
        mixed.step_actions(moves)
        own.step_actions(expected)
    # One agent: planned alone is the planner's own move; a solo plan rolls out solo moves.
    one = core.Episode(core.Map.generate(45.0, 1), agents=1, seed=0, max_steps=8)
    for name in ("nearest", "ground_truth"):
        assert np.array_equal(one.planner_moves(name, solo=True), one.planner_moves(name)), name
    two = core.Episode(core.Map.generate(45.0, 1), agents=2, seed=0, max_steps=8)
    plan = planner_plan(two, "nearest", 3, solo=True)
    for t in range(3):
        assert np.array_equal(two.planner_moves("nearest", solo=True), plan[:, t]), t
        two.step_actions(plan[:, t])
    with pytest.raises(ValueError, match='unknown planner "nope"'):
        two.planner_moves("nope", solo=True)


def test_a_copy_without_sensing_rolls_out_on_the_belief_as_it_stands():
    from pcdp.methods import planner_plan

    ep = core.Episode(core.Map.generate(60.0, 3), agents=2, seed=0, max_steps=30)
    belief, frontiers = ep.belief(), ep.frontier_cells()
    blind, sensing = ep.copy(sensing=False), ep.copy()
    for _ in range(4):
        moves = blind.planner_moves("nearest")
        blind.step_actions(moves)
        sensing.step_actions(moves)
    assert np.array_equal(blind.belief(), belief) and blind.frontier_cells() == frontiers
    assert blind.known_free_cells == ep.known_free_cells < sensing.known_free_cells
    # A belief-only plan is rolled out on a copy: the episode itself neither moves nor senses.
    cells = ep.agent_cells
    plan = planner_plan(ep, "nearest", 7, sensing=False)
    assert plan.shape == (2, 7, 2) and np.abs(plan).sum() > 0
    assert ep.agent_cells == cells and np.array_equal(ep.belief(), belief)


def test_each_planner_id_conditions_the_candidate_of_its_index(tiny_config):
    import torch

    from pcdp.training.data import Batch

    policy = Policy(PolicyNetwork(tiny_config), method="ddim", steps=2)
    episode = core.Episode(core.Map.generate(45.0, 1), agents=2, seed=0)
    obs = Batch.from_numpy(episode.observe()).observation()
    cands = policy.sample_actions(
        obs, torch.arange(tiny_config.num_planners).expand(2, -1), torch.Generator().manual_seed(0)
    )
    for p in range(tiny_config.num_planners):
        # Every column under id p, from the same noise: column p is PCDP's candidate p.
        same = policy.sample_actions(
            obs, torch.full((2, tiny_config.num_planners), p), torch.Generator().manual_seed(0)
        )
        assert torch.allclose(same[:, p], cands[:, p], atol=1e-5)
        q = (p + 1) % tiny_config.num_planners
        assert not torch.allclose(same[:, q], cands[:, q], atol=1e-5)


def test_gif_has_one_frame_per_step(tiny_config, tmp_path):
    policy = Policy(PolicyNetwork(tiny_config), method="ddim", steps=2)
    episode = core.Episode(core.Map.generate(45.0, 1), agents=2, seed=0, max_steps=5)
    rec = GifRecorder(scale=2)
    run_diffusion_episode(policy, DIFFUSION_METHODS["pcdp-gain"], episode, on_step=rec.add)
    path = rec.save(tmp_path / "run.gif")
    with Image.open(path) as im:
        assert im.format == "GIF" and im.n_frames == episode.steps
        h, w = episode.belief().shape
        assert im.size == (2 * w + PANEL_PX, max(2 * h, panel_height(2)))  # the map and its panel
    assert not list(tmp_path.glob("*.partial"))


def test_explore_cli_writes_metrics_beside_nearest_and_a_gif(tiny_config, tmp_path, capsys):
    from pcdp.cli.explore import main

    ckpt = tmp_path / "m.safetensors"
    save_checkpoint(ckpt, PolicyNetwork(tiny_config))
    gif = tmp_path / "run.gif"
    argv = ["--checkpoint", str(ckpt), "--generate", "1", "--size-m", "45", "--agents", "2"]
    assert main(argv + ["--max-steps", "3", "--sampler", "ddim:2", "--gif", str(gif), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) >= {"pcdp-gain", "nearest", "gif"} and out["pcdp-gain"]["steps"] == 3
    with Image.open(gif) as im:
        assert im.n_frames == 3
    # Without --json: a short table of both rows and one line that compares them.
    assert main(argv + ["--max-steps", "3", "--sampler", "ddim:2"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[1].split() == ["method", "success", "steps", "D_max", "D_sum", "explored"]
    assert [line.split()[:3] for line in lines[2:4]] == [["pcdp-gain", "no", "3"], ["nearest", "no", "3"]]
    assert "pcdp-gain's makespan (D_max) is" in lines[4] and "nearest's" in lines[4] and len(lines) == 5


def test_explore_recovery_is_off_unless_asked_and_counts_its_moves(tiny_config, tmp_path, capsys):
    from pcdp.cli.explore import main

    ckpt = tmp_path / "m.safetensors"
    save_checkpoint(ckpt, PolicyNetwork(tiny_config))
    argv = ["--checkpoint", str(ckpt), "--generate", "1", "--size-m", "45", "--agents", "2"]
    argv += ["--max-steps", "6", "--sampler", "ddim:2", "--compare", "", "--json"]
    assert main(argv) == 0
    assert "recovery_steps" not in json.loads(capsys.readouterr().out)["pcdp-gain"]
    assert main(argv + ["--recovery", "1"]) == 0
    metrics = json.loads(capsys.readouterr().out)["pcdp-gain"]
    assert 0 <= metrics["recovery_steps"] <= metrics["steps"]
    with pytest.raises(SystemExit) as e:  # an argparse error
        main(argv + ["--recovery", "0"])
    assert e.value.code == 2 and "--recovery: must be in 1..=" in capsys.readouterr().err


def test_explore_names_a_missing_checkpoint(tmp_path, capsys):
    from pcdp.cli.explore import main

    missing = tmp_path / "nope.safetensors"
    assert main(["--checkpoint", str(missing), "--generate", "1", "--size-m", "45"]) == 2
    assert str(missing) in capsys.readouterr().err


def test_offsets_outside_the_neighbourhood_are_an_error():
    episode = core.Episode(core.Map.generate(45.0, 1), agents=1, seed=0)
    bad = np.zeros((1, 2, 8, 2), dtype=np.int64)
    bad[0, 1, 3, 0] = 2**32 + 1
    with pytest.raises(core.RerankError, match="agent 0, candidate 1, step 3"):
        episode.step_candidates(bad)


def test_the_shipped_models_load_with_their_conditioning():
    from pathlib import Path

    from pcdp.checkpoint import load_checkpoint

    models = Path(__file__).resolve().parents[2] / "models"
    pcdp, extra = load_checkpoint(models / "pcdp-cpu.safetensors")
    assert pcdp.config.condition_on_planner and extra["run"]["planners"] == "all"
    dare, extra = load_checkpoint(models / "dare-cpu.safetensors")
    assert not dare.config.condition_on_planner and extra["run"]["episodes"] == 4000


def test_explore_writes_a_foxglove_log_with_every_step_and_the_same_bytes_again(tiny_models, tmp_path):
    from pcdp.cli.explore import main

    def run(name):
        log = tmp_path / name
        argv = ["--method", "pcdp-rerank", "--checkpoint", str(tiny_models["pcdp"]), "--generate", "1"]
        argv += [
            "--size-m",
            "40",
            "--agents",
            "2",
            "--max-steps",
            "3",
            "--sampler",
            "ddim:2",
            "--compare",
            "",
        ]
        assert main([*argv, "--log", str(log), "--log-start", "1800000000"]) == 0
        return log.read_bytes()

    first = run("a.mcap")
    assert first.startswith(b"\x89MCAP0\r\n") and first.endswith(b"\x89MCAP0\r\n")
    assert run("b.mcap") == first  # same seed and start, same log


def test_a_log_refuses_candidates_it_cannot_draw(tmp_path):
    episode = core.Episode(core.Map.generate(40.0, 1), agents=2, seed=0)
    log = core.EpisodeLog(tmp_path / "x.mcap", 2)
    cells = list(episode.agent_cells)
    bad = np.full((2, 3, 8, 2), 7, dtype=np.int64)
    with pytest.raises(ValueError, match="outside -2..=2"):
        log.record(episode, candidates=bad, chosen=[0, 0], cells_before=cells)
    with pytest.raises(ValueError, match="chose candidate 3"):
        log.record(episode, candidates=np.zeros((2, 3, 8, 2), np.int64), chosen=[3, 0], cells_before=cells)
    with pytest.raises(ValueError, match="together"):
        log.record(episode, candidates=np.zeros((2, 3, 8, 2), np.int64))
    log.finish(episode)
    with pytest.raises(ValueError, match="finished"):
        log.record(episode)


def test_outputs_naming_an_input_are_refused_and_the_input_kept(tmp_path, capsys):
    from pcdp.cli.explore import main

    m = tmp_path / "map.png"
    core.Map.generate(40.0, 1).save(str(m))
    before = m.read_bytes()
    for flag in ("--gif", "--log"):
        argv = ["--map", str(m), "--agents", "1", "--max-steps", "2", "--compare", "", flag, str(m)]
        assert main(argv) == 2
        assert "is an input of this run" in capsys.readouterr().err
        assert m.read_bytes() == before


def test_a_bad_compare_planner_is_refused_before_the_episode(tmp_path, capsys):
    from pcdp.cli.explore import main

    argv = ["--generate", "1", "--size-m", "40", "--agents", "1", "--max-steps", "2", "--compare", "bogus"]
    argv += ["--gif", str(tmp_path / "run.gif")]
    assert main(argv) == 2
    assert "--compare 'bogus'" in capsys.readouterr().err
    assert not (tmp_path / "run.gif").exists()  # nothing ran
