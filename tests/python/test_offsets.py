"""Lattice offsets from Python are checked on their int64 values before any narrowing: one
outside -2..=2 is an error naming the agent (and candidate and step), never a wrap-around or an
allocation the size of the offset."""

import numpy as np
import pytest

from pcdp import _core as core


@pytest.mark.parametrize("value", [10**6, 2**32 + 1, -(2**40)])
def test_candidate_offsets_outside_the_neighbourhood_name_agent_candidate_and_step(value):
    episode = core.Episode(core.Map.generate(45.0, 1), agents=2, seed=0)
    bad = np.zeros((2, 3, 8, 2), dtype=np.int64)
    bad[1, 2, 5, 1] = value
    before = episode.agent_cells
    with pytest.raises(core.RerankError, match=f"offset {value} of agent 1, candidate 2, step 5"):
        episode.step_candidates(bad)
    assert episode.steps == 0 and episode.agent_cells == before


@pytest.mark.parametrize("value", [10**6, 2**32 + 1, -3])
def test_action_offsets_outside_the_neighbourhood_name_the_agent(value):
    episode = core.Episode(core.Map.generate(45.0, 1), agents=2, seed=0)
    bad = np.zeros((2, 2), dtype=np.int64)
    bad[1, 0] = value
    with pytest.raises(core.EpisodeError, match=f"di = {value} of agent 1 is outside -2..=2"):
        episode.step_actions(bad)
    assert episode.steps == 0
    episode.step_actions(np.zeros((2, 2), dtype=np.int64))  # in range: still steps
    assert episode.steps == 1
