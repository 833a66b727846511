"""The policy-driven exploration loop (PCDP and DARE proposers) on a real episode."""

import pytest

from pcdp.explore import run_episode
from pcdp.model import PolicyNetwork
from pcdp.policy import Policy

core = pytest.importorskip("pcdp._core")


@pytest.mark.parametrize("proposer,selector", [("pcdp", "exhaustive"), ("dare", "independent")])
def test_policy_episode_runs_to_its_step_limit(tiny_config, proposer, selector):
    policy = Policy(PolicyNetwork(tiny_config), method="ddim", steps=2)
    episode = core.Episode(core.Map.generate(45.0, 1), agents=2, seed=0, max_steps=4)
    m = run_episode(policy, episode, proposer=proposer, selector=selector, seed=0)
    assert episode.steps == 4 or m["success"]
    assert len(m["travel_m"]) == 2 and m["d_sum"] >= 0.0
    cells = episode.agent_cells
    assert len(set(cells)) == 2  # never two agents on one node


def test_unknown_proposer_is_an_error(tiny_config):
    policy = Policy(PolicyNetwork(tiny_config), method="ddim", steps=2)
    episode = core.Episode(core.Map.generate(45.0, 1), agents=1, seed=0, max_steps=2)
    with pytest.raises(ValueError, match="proposer"):
        run_episode(policy, episode, proposer="oracle")
