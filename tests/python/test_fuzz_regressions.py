"""Inputs that once made checkpoint loading allocate without bound or hang (fuzz/regressions/):
each is now a clear CheckpointError, fast and without building the network it describes."""

import importlib.util
import resource
import shutil
import time
from pathlib import Path

import pytest

from pcdp.checkpoint import CheckpointError

ROOT = Path(__file__).resolve().parents[2] / "fuzz"
CASES = sorted((ROOT / "regressions" / "checkpoint").iterdir())


@pytest.fixture
def harness():
    """The fuzz target (fuzz/python/fuzz_checkpoint.py) without atheris; its scratch folder is
    removed afterwards."""
    module = _load_harness()
    yield module
    shutil.rmtree(module.SCRATCH, ignore_errors=True)


def _load_harness():
    """The fuzz target's input decoding (fuzz/python/fuzz_checkpoint.py) without atheris."""
    import sys
    import types

    sys.modules.setdefault("atheris", types.SimpleNamespace(instrument_imports=_no_instrumentation))
    spec = importlib.util.spec_from_file_location("fuzz_checkpoint", ROOT / "python" / "fuzz_checkpoint.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    module.SEED_CHECKPOINT = (ROOT / "corpus" / "checkpoint" / "checkpoint").read_bytes()[1:]
    return module


class _no_instrumentation:
    def __init__(self, **_):
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False


def test_there_are_regression_inputs():
    assert len(CASES) >= 5


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_regression_input_is_a_clear_error(case, harness):
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    t0 = time.perf_counter()
    with pytest.raises(CheckpointError, match="input.safetensors"):
        harness.load(case.read_bytes())
    assert time.perf_counter() - t0 < 1.0
    assert resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before < 200_000  # KiB


def test_every_seed_loads(harness):
    seeds = sorted((ROOT / "corpus" / "checkpoint").iterdir())
    assert {s.name for s in seeds} >= {"checkpoint", "state", "model_config"}
    for seed in seeds:
        harness.load(seed.read_bytes())  # valid files: no error
