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
    with pytest.raises(ValueError, match="agents must be in 1..=64, got 0"):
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


# ---- seeding, checkers and conventions (issue 40) ---------------------------------------------


def _episode_key(obs, info):
    """What tells two episodes apart: the episode's first features and its seed."""
    first = obs if "features" in obs else obs["agent_0"]
    return first["features"].tobytes(), first["current"].tobytes()


@pytest.mark.parametrize("kind", ["parallel", "gymnasium"])
def test_seedless_resets_continue_from_the_seeded_np_random(kind):
    def make():
        return (
            ExplorationParallelEnv(agents=2, size_m=40.0)
            if kind == "parallel"
            else ExplorationEnv(size_m=40.0)
        )

    def episodes():
        env = make()
        keys = [_episode_key(*env.reset(seed=3))]
        keys += [_episode_key(*env.reset()) for _ in range(2)]
        return keys

    first, again = episodes(), episodes()
    assert len(set(first)) == 3, "two seedless resets after a seeded one give other episodes"
    assert first == again, "and the same ones for the same seed"
    env = make()
    env.reset(seed=3)
    _, info = env.reset()
    seed = info["agent_0"]["seed"] if kind == "parallel" else info["seed"]
    assert _episode_key(*env.reset(seed=seed)) == first[1]  # info["seed"] replays it


def test_parallel_seed_test_passes_and_no_wall_clock_is_in_the_info():
    from pettingzoo.test import parallel_seed_test

    parallel_seed_test(lambda: ExplorationParallelEnv(agents=2, size_m=40.0), num_cycles=200)
    env = ExplorationParallelEnv(agents=1, size_m=40.0)
    env.reset(seed=0)
    while env.agents:
        *_, infos = env.step(env.planner_actions("nearest"))
    metrics = infos["agent_0"]["metrics"]
    assert "d_max" in metrics and not [k for k in metrics if k == "wall_s" or "_ms" in k]


def test_the_checkers_pass_without_warnings_of_unbounded_spaces():
    import warnings

    from pettingzoo.test import api_test, state_test

    from pcdp.env import env, parallel_env

    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        check_env(gymnasium.make("pcdp/Exploration-v0", size_m=40.0).unwrapped)
        state_test(env(agents=2, size_m=40.0), parallel_env(agents=2, size_m=40.0))
        api_test(env(agents=2, size_m=40.0), num_cycles=20)
    text = [str(w.message) for w in seen]
    assert not [t for t in text if "infinity" in t or "inf" in t.split()], text
    space = ExplorationEnv(size_m=40.0).observation_space["features"]
    assert np.isfinite(space.low).all() and np.isfinite(space.high).all()


def test_a_reset_to_a_map_the_spaces_cannot_hold_fails_at_reset():
    env = ExplorationParallelEnv(agents=2, size_m=40.0)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"350 x 350 cells but the spaces hold 100 x 100"):
        env.reset(seed=0, options={"size_m": 140})
    assert env.agents == []
    with pytest.raises(RuntimeError, match="no episode: call reset"):
        env.step({"agent_0": 12, "agent_1": 12})
    big = ExplorationParallelEnv(agents=2, size_m=140.0, max_nodes=100)
    with pytest.raises(ValueError, match=r"graph can have \d+ nodes .* max_nodes=100"):
        big.reset(seed=0)
    small = ExplorationParallelEnv(agents=2, size_m=40.0)
    small.reset(seed=0, options={"size_m": 30})  # a smaller map fits; its state is padded
    state = small.state()
    assert small.state_space.contains(state) and (state[75:, :] == 2).all() and (state[:, 75:] == 2).all()


def test_state_and_action_masks():
    env = ExplorationParallelEnv(agents=3, size_m=60.0)
    obs, _ = env.reset(seed=1)
    assert env.state_space.shape == (150, 150) and env.state_space.dtype == np.uint8
    for _ in range(5):
        state = env.state()
        assert env.state_space.contains(state)
        assert set(np.unique(state)) <= {0, 1, 2} and (state == 1).any()
        masks = env.action_masks()
        assert sorted(masks) == env.agents
        for a in env.agents:
            assert masks[a].dtype == bool and (masks[a] == obs[a]["action_mask"].astype(bool)).all()
        obs, *_ = env.step(env.planner_actions("nearest"))
    gym_env = ExplorationEnv(size_m=40.0)
    obs, _ = gym_env.reset(seed=0)
    assert (gym_env.action_masks() == obs["action_mask"].astype(bool)).all()
    traj = ExplorationParallelEnv(agents=2, size_m=40.0, candidates=3)
    obs, _ = traj.reset(seed=0)
    mask = traj.action_masks()["agent_0"].reshape(3, 8, 25)
    assert (mask[:, 0] == obs["agent_0"]["action_mask"].astype(bool)).all() and mask[:, 1:].all()


def test_the_factories_and_registration_on_import_pcdp():
    import subprocess
    import sys

    from pcdp.env import env, parallel_env

    assert isinstance(parallel_env(agents=2, size_m=40.0), ExplorationParallelEnv)
    assert env(agents=2, size_m=40.0).unwrapped.possible_agents == ["agent_0", "agent_1"]
    code = (
        "import sys, gymnasium, pcdp\n"
        "assert 'torch' not in sys.modules\n"
        "e = gymnasium.make('pcdp/Exploration-v0', size_m=40.0)\n"
        "obs, _ = e.reset(seed=1)\n"
        "assert e.observation_space.contains(obs)\n"
        "assert 'torch' not in sys.modules, 'the environment imports no torch'\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr


def test_non_integer_actions_and_seeds_unknown_agents_and_a_failed_reset_are_refused(tmp_path):
    env = ExplorationParallelEnv(agents=2, size_m=40.0)
    env.reset(seed=0)
    for bad in (3.7, 12.0, np.float32(12), True, "12", None):
        with pytest.raises(TypeError, match="agent_1: the action must be an integer in 0..=24"):
            env.step({"agent_0": 12, "agent_1": bad})
    with pytest.raises(ValueError, match="agent_0: the action must be in 0..=24, got 25"):
        env.step({"agent_0": 25, "agent_1": 12})
    with pytest.raises(ValueError, match=r"unknown agents \['agent_7'\]"):
        env.step({"agent_0": 12, "agent_1": 12, "agent_7": 12})
    assert env.step({"agent_0": np.int64(12), "agent_1": np.array(12)})[4]["agent_0"]["step"] == 1
    for seed in (2.5, 3.0, "3", True):
        with pytest.raises(TypeError, match="seed must be an integer"):
            env.reset(seed=seed)
    with pytest.raises(ValueError, match="seed must be in 0..=18446744073709551615, got -1"):
        env.reset(seed=-1)
    with pytest.raises(RuntimeError, match="no episode"):  # the failed reset ended the old episode
        env.step({"agent_0": 12, "agent_1": 12})
    with pytest.raises(FileNotFoundError):
        env.reset(seed=0, options={"map_file": str(tmp_path / "none.png")})
    assert env.agents == []
    with pytest.raises(RuntimeError, match="no episode"):
        env.state()
    env.reset(seed=np.uint64(2**64 - 1))

    one = ExplorationEnv(size_m=40.0)
    one.reset(seed=0)
    with pytest.raises(TypeError, match="must be an integer"):
        one.step(1.5)
    with pytest.raises(TypeError, match="seed must be an integer"):
        one.reset(seed=1.5)
    with pytest.raises(RuntimeError, match="no episode"):
        one.step(12)
    traj = ExplorationParallelEnv(agents=1, size_m=40.0, candidates=2)
    traj.reset(seed=0)
    with pytest.raises(TypeError, match="16 integers"):
        traj.step({"agent_0": np.full(16, 12.5)})
    with pytest.raises(TypeError, match="16 integers"):
        traj.step({"agent_0": np.full(15, 12)})
