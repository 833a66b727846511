"""The public ``pcdp`` namespace: the simulator's types, their errors and the configs."""

import subprocess
import sys

import pytest

import pcdp
from pcdp import _core


def test_native_names_are_the_extensions():
    assert pcdp.Map is _core.Map and pcdp.Episode is _core.Episode and pcdp.Dataset is _core.Dataset
    for name in ("MapError", "EpisodeError", "RerankError", "DatasetError", "EvalError"):
        assert getattr(pcdp, name) is getattr(_core, name)
        assert issubclass(getattr(pcdp, name), ValueError)
    assert set(pcdp.__all__) >= {"Map", "Episode", "Dataset", "CheckpointError", "ModelConfig"}


def test_a_map_error_is_catchable_from_the_namespace(tmp_path):
    bad = tmp_path / "bad.png"
    bad.write_bytes(b"not a png")
    with pytest.raises(pcdp.MapError, match="bad.png"):
        pcdp.Map.load(bad)


def test_unknown_names_are_attribute_errors():
    with pytest.raises(AttributeError, match="no attribute 'Nope'"):
        pcdp.Nope  # noqa: B018


def test_import_pcdp_loads_neither_torch_nor_the_extension():
    code = "import sys, pcdp; print('torch' in sys.modules, 'pcdp._core' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.split() == ["False", "False"]
