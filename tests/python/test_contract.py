"""The Rust-Python data contract: Python's constants (importable without the extension) equal
the ones ``pcdp._core`` exports from the Rust crates."""

import numpy as np
import pytest

from pcdp import _core, constants
from pcdp.config import PLANNERS, ModelConfig


def test_planner_vocabulary_is_rusts_in_id_order():
    assert PLANNERS == tuple(_core.DEMONSTRATOR_CLASSES)
    assert set(PLANNERS) <= set(_core.PLANNER_NAMES)
    assert ModelConfig.preset("cpu").null_planner_id == len(_core.DEMONSTRATOR_CLASSES)


def test_observation_constants_match():
    assert constants.FEATURE_SCALE_M == _core.POSITION_SCALE_M
    assert constants.UTILITY_SCALE == _core.UTILITY_SCALE
    assert constants.NODE_FEATURES == _core.NODE_FEATURES
    assert constants.LATTICE_M == pytest.approx(_core.NODE_SPACING_M)
    assert constants.LATTICE_M == pytest.approx(_core.NODE_SPACING_CELLS * _core.CELL_SIZE_M)
    assert constants.OBS_HORIZON == _core.OBS_HORIZON
    assert constants.PRED_HORIZON == _core.PRED_HORIZON
    cfg = ModelConfig.preset("cpu")
    assert (cfg.obs_horizon, cfg.pred_horizon) == (_core.OBS_HORIZON, _core.PRED_HORIZON)


def test_offset_order_is_the_edge_bit_order():
    assert constants.NUM_OFFSETS == _core.NEIGHBOURHOOD
    assert constants.SELF_OFFSET == _core.SELF_BIT
    python_order = [
        (k % constants.NUM_BINS - constants.MAX_OFFSET, k // constants.NUM_BINS - constants.MAX_OFFSET)
        for k in range(constants.NUM_OFFSETS)
    ]
    assert python_order == [tuple(o) for o in _core.OFFSET_OF_BIT]


def test_selector_and_score_names_are_the_ones_the_episode_accepts():
    assert constants.SELECTORS == tuple(_core.SELECTOR_NAMES)
    assert constants.SCORES == tuple(_core.SCORE_NAMES)
    stay = np.zeros((2, 1, constants.PRED_HORIZON, 2), dtype=np.int64)
    for selector in constants.SELECTORS:
        for score in constants.SCORES:
            episode = _core.Episode(_core.Map.generate(40.0, 0), agents=2, seed=0)
            assert len(episode.step_candidates(stay, selector=selector, score=score)) == 2
    episode = _core.Episode(_core.Map.generate(40.0, 0), agents=2, seed=0)
    with pytest.raises(Exception, match="unknown selector"):
        episode.step_candidates(stay, selector="nope")
