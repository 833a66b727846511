"""The Rust-Python data contract: Python's constants (importable without the extension) equal
the ones ``pcdp._core`` exports from the Rust crates, and every constant of ``pcdp.constants`` is
either one of them or derived from them (a new one must be listed here)."""

import numpy as np
import pytest

from pcdp import _core, constants
from pcdp.config import PLANNERS, ModelConfig


def test_planner_vocabulary_is_rusts_in_id_order():
    assert PLANNERS == tuple(_core.DEMONSTRATOR_CLASSES)
    assert set(PLANNERS) <= set(_core.PLANNER_NAMES)
    assert ModelConfig.preset("cpu").null_planner_id == len(_core.DEMONSTRATOR_CLASSES)


#: Every constant Python shares with Rust: ``pcdp.constants`` name -> ``pcdp._core`` name.
SHARED = {
    "CELL_SIZE_M": "CELL_SIZE_M",
    "NODE_SPACING_CELLS": "NODE_SPACING_CELLS",
    "FEATURE_SCALE_M": "POSITION_SCALE_M",
    "UTILITY_SCALE": "UTILITY_SCALE",
    "MAX_VISIBLE_FRONTIERS": "MAX_VISIBLE_FRONTIERS",
    "MAX_PLANNERS": "MAX_PLANNERS",
    "NODE_FEATURES": "NODE_FEATURES",
    "NUM_OFFSETS": "NEIGHBOURHOOD",
    "SELF_OFFSET": "SELF_BIT",
    "OBS_HORIZON": "OBS_HORIZON",
    "PRED_HORIZON": "PRED_HORIZON",
    "DEFAULT_SIZE_M": "DEFAULT_SIZE_M",
    "COORDINATION_RADIUS_M": "COORDINATION_RADIUS_M",
    "MAX_MAPS": "MAX_MAPS",
    "MAX_AGENTS": "MAX_AGENTS",
    "MAX_STEPS": "MAX_STEPS",
    "MAX_EPISODES_PER_PLANNER": "MAX_EPISODES_PER_PLANNER",
    "MAX_CANDIDATES": "MAX_CANDIDATES",
    "MAX_ROTATE_MB": "MAX_ROTATE_MB",
    "MAX_THREADS": "MAX_THREADS",
    "DEMO_MAX_STEPS": "DEMO_MAX_STEPS",
    "DEMO_SIZE_M": "DEMO_SIZE_M",
    "DEFAULT_ROTATE_MB": "DEFAULT_ROTATE_MB",
}
#: Constants of ``pcdp.constants`` derived from shared ones (checked by the tests below).
DERIVED = {"MAX_OFFSET", "NUM_BINS", "ACTION_DIM", "LATTICE_M", "CURRENT_STEP", "SELECTORS", "SCORES"}
#: Names ``pcdp._core`` exports that are no Python constant (Python reads them from the extension).
RUST_ONLY = {
    "DEMONSTRATOR_CLASSES",  # pcdp.config.PLANNERS (below)
    "PLANNER_NAMES",
    "METHOD_PRESETS",
    "SELECTOR_NAMES",  # constants.SELECTORS (below)
    "SCORE_NAMES",  # constants.SCORES (below)
    "NODE_SPACING_M",  # constants.LATTICE_M (below)
    "OFFSET_OF_BIT",  # the offset order (below)
    "LOCK_FILE",  # the output lock's, used through _core.OutputLock
}


def _constants(module) -> set[str]:
    return {n for n, v in vars(module).items() if n.isupper() and isinstance(v, int | float | str | tuple)}


@pytest.mark.parametrize(("python", "rust"), sorted(SHARED.items()))
def test_shared_constant_equals_rusts(python, rust):
    value, expected = getattr(constants, python), getattr(_core, rust)
    assert type(value) is type(expected), (python, value, expected)
    assert value == expected, (python, value, expected)


def test_every_constant_is_shared_or_derived():
    """A constant of ``pcdp.constants`` that is neither in SHARED nor DERIVED is a fact restated
    without a test; an exported number of the extension that is in none of the lists is one the
    contract does not cover."""
    assert _constants(constants) == set(SHARED) | DERIVED
    exported = _constants(_core) | {n for n, v in vars(_core).items() if n.isupper() and isinstance(v, list)}
    assert exported == set(SHARED.values()) | RUST_ONLY


def test_derived_constants_follow_the_shared_ones():
    assert constants.NUM_BINS**2 == _core.NEIGHBOURHOOD
    assert constants.MAX_OFFSET == max(max(abs(d) for d in o) for o in _core.OFFSET_OF_BIT)
    assert constants.ACTION_DIM == 2 * constants.NUM_BINS
    assert constants.CURRENT_STEP == _core.OBS_HORIZON - 1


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
