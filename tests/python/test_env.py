"""The PettingZoo and Gymnasium environments over pcdp._core."""

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from pettingzoo.test import parallel_api_test

from pcdp import _core
from pcdp.env import OFFSETS, ExplorationEnv, ExplorationParallelEnv


def test_parallel_env_passes_the_pettingzoo_api_test():
    env = ExplorationParallelEnv(agents=3, size_m=60.0)
    parallel_api_test(env, num_cycles=200)


def test_gymnasium_env_passes_check_env_and_is_registered():
    check_env(ExplorationEnv(size_m=60.0), skip_render_check=False)
    env = gymnasium.make("pcdp/Exploration-v0", size_m=50.0)
    obs, _ = env.reset(seed=1)
    assert env.observation_space.contains(obs)


def test_random_masked_steps_of_a_4_agent_140m_team():
    env = ExplorationParallelEnv(agents=4, size_m=140.0)
    obs, _ = env.reset(seed=0)
    rng = np.random.default_rng(0)
    space = env.observation_space("agent_0")
    episodes = 0
    for step in range(1000):
        actions = {a: int(rng.choice(np.flatnonzero(obs[a]["action_mask"]))) for a in env.agents}
        obs, rewards, terminated, truncated, infos = env.step(actions)
        assert all(space.contains(o) for o in obs.values())
        assert all(np.isfinite(r) for r in rewards.values())
        if not env.agents:
            assert all(terminated.values()) or all(truncated.values())
            assert "metrics" in infos["agent_0"]
            episodes += 1
            obs, _ = env.reset(seed=step)
    assert episodes >= 1


def test_a_masked_move_is_executed_as_given():
    env = ExplorationEnv(size_m=60.0)
    obs, _ = env.reset(seed=2)
    moves = [k for k in np.flatnonzero(obs["action_mask"]) if k != 12]
    assert moves, "the start node has edges"
    before = env.unwrapped._task.episode.agent_cells[0]
    env.step(int(moves[0]))
    after = env.unwrapped._task.episode.agent_cells[0]
    di, dj = OFFSETS[moves[0]]
    cells = _core.NODE_SPACING_CELLS
    assert (after[0] - before[0], after[1] - before[1]) == (di * cells, dj * cells)


def test_rewards_are_new_area_minus_travel():
    env = ExplorationParallelEnv(agents=2, size_m=60.0, area_weight=0.0, travel_weight=1.0)
    env.reset(seed=4)
    total = np.zeros(2)
    while env.agents:
        _, rewards, _, _, infos = env.step(env.planner_actions("nearest"))
        total += [rewards["agent_0"], rewards["agent_1"]]
    np.testing.assert_allclose(-total, infos["agent_0"]["metrics"]["travel_m"], rtol=1e-9)

    env = ExplorationParallelEnv(agents=2, size_m=60.0, area_weight=1.0, travel_weight=0.0)
    env.reset(seed=4)
    area = 0.0
    episode = env._task.episode
    start = episode.known_free_cells
    while env.agents:
        _, rewards, *_ = env.step(env.planner_actions("nearest"))
        area += rewards["agent_0"]
    assert area == pytest.approx((episode.known_free_cells - start) * _core.CELL_SIZE_M**2)
    assert area > 0


def test_planner_actions_reproduce_the_classical_planner():
    env = ExplorationParallelEnv(agents=3, size_m=80.0)
    env.reset(seed=5)
    while env.agents:
        *_, infos = env.step(env.planner_actions("nearest"))
    through_env = infos["agent_0"]["metrics"]
    direct = _core.Episode(_core.Map.generate(80.0, 5), agents=3, seed=5).run_planner("nearest")
    assert through_env["d_max"] == direct["d_max"] and through_env["steps"] == direct["steps"]


def test_trajectory_actions_go_through_the_joint_selection():
    env = ExplorationParallelEnv(agents=2, size_m=60.0, candidates=3)
    assert env.action_space("agent_0").shape == (24,)
    obs, _ = env.reset(seed=0)
    actions = {a: np.full(24, 12 + 1) for a in env.agents}  # +x every step, 3 equal candidates
    obs, rewards, *_ = env.step(actions)
    assert set(obs) == {"agent_0", "agent_1"}
    with pytest.raises(ValueError, match="0..24"):
        env.step({a: np.full(24, 25) for a in env.agents})


def test_bad_arguments_are_clear_errors(tmp_path):
    with pytest.raises(ValueError, match="agents must be at least 1"):
        ExplorationParallelEnv(agents=0)
    env = ExplorationParallelEnv(agents=1, size_m=40.0)
    with pytest.warns(UserWarning, match="unknown reset options"):
        env.reset(options={"size": 3})
    env = ExplorationParallelEnv(agents=1, size_m=40.0)
    with pytest.raises(RuntimeError, match="reset"):
        env.step({"agent_0": 12})
    small = ExplorationParallelEnv(agents=1, size_m=40.0, max_nodes=4)
    with pytest.raises(ValueError, match="max_nodes=4"):
        small.reset(seed=0)
    missing = tmp_path / "none.png"
    with pytest.raises(FileNotFoundError, match="none.png"):
        ExplorationParallelEnv(agents=1, map_file=str(missing))


def test_render_shows_the_belief():
    env = ExplorationParallelEnv(agents=2, size_m=40.0, render_mode="rgb_array")
    env.reset(seed=0)
    env.step({a: 12 for a in env.agents})
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.shape == (100, 100, 3)
