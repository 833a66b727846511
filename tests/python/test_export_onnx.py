"""``pcdp-export-onnx``: the shipped PCDP model's two ONNX graphs (encoder, cached denoiser step)
pass onnx.checker's full check and compute what the torch modules compute, run by onnx's own
reference evaluator on a real episode's observations (4 agents x 8 candidates, 1e-4); a bad
model path is an error naming the file."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

torch = pytest.importorskip("torch")  # the export needs torch: the `train` extra

import onnx  # noqa: E402  (the `export` extra, installed with the test extras)
from onnx.reference import ReferenceEvaluator  # noqa: E402

from pcdp import _core  # noqa: E402
from pcdp.checkpoint import load_checkpoint  # noqa: E402
from pcdp.export_onnx import (  # noqa: E402
    DENOISER_FILE,
    DENOISER_INPUTS,
    ENCODER_FILE,
    ENCODER_INPUTS,
    ExportError,
    export,
    main,
)

MODEL = Path(__file__).resolve().parents[2] / "models" / "pcdp-cpu.safetensors"
AGENTS, K = 4, 8
TOL = 1e-4


@pytest.fixture(scope="module")
def exported(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:
    out = tmp_path_factory.mktemp("onnx")
    return out, export(MODEL, out)


def _candidates(network) -> tuple[dict[str, np.ndarray], torch.Tensor]:
    """Encoder inputs of a real episode's observation, each agent's frames once per planner id."""
    ep = _core.Episode(_core.Map.generate(60.0, 3), agents=AGENTS, seed=5)
    for _ in range(3):
        ep.step_planner("nearest")
    obs = ep.observe()
    ids = np.arange(K) % (network.config.num_planners + 1)
    arrays = {
        "features": np.asarray(obs["features"], dtype=np.float32),
        "node_mask": np.asarray(obs["node_mask"], dtype=bool),
        "neighbours": np.asarray(obs["neighbours"], dtype=np.int64),
        "current": np.asarray(obs["current"], dtype=np.int64),
    }
    inputs = {k: np.repeat(v, K, axis=0) for k, v in arrays.items()}
    inputs["planner"] = np.tile(ids, AGENTS).astype(np.int64)
    return inputs, torch.from_numpy(inputs["planner"])


def _merged(heads: list[torch.Tensor]) -> np.ndarray:
    """A ``MemoryCache`` side ([B, H, S-1, hd] per layer) as the graphs' [B, L, S-1, D]."""
    return torch.stack([h.transpose(1, 2).flatten(2) for h in heads], 1).numpy()


def test_graphs_pass_the_full_check_with_the_documented_io(exported):
    out, summary = exported
    for name, inputs in ((ENCODER_FILE, ENCODER_INPUTS), (DENOISER_FILE, DENOISER_INPUTS)):
        graph = onnx.load(str(out / name))
        onnx.checker.check_model(graph, full_check=True)
        assert [i.name for i in graph.graph.input] == inputs
        assert graph.opset_import[0].version == summary["opset"]
    den = summary["graphs"][DENOISER_FILE]
    assert den["inputs"]["sample"] == "float32[candidates, 8, 10]"
    assert den["inputs"]["memory_keys"] == "float32[candidates, 3, 3, 64]"
    assert den["outputs"] == {"prediction": "float32[candidates, 8, 10]"}
    enc = summary["graphs"][ENCODER_FILE]
    assert enc["inputs"]["features"] == "float32[candidates, 2, nodes, 5]"
    assert enc["outputs"]["memory_values"] == "float32[candidates, 3, 3, 64]"


def test_graphs_match_torch_on_a_real_observation(exported):
    out, _ = exported
    network, _ = load_checkpoint(MODEL)
    network.eval()
    inputs, planner = _candidates(network)
    obs = SimpleNamespace(**{k: torch.from_numpy(v) for k, v in inputs.items() if k != "planner"})
    den = network.denoiser
    with torch.no_grad():
        cache = den.cache(network.memory(network.encode(obs, planner), planner))
    keys, values = ReferenceEvaluator(str(out / ENCODER_FILE)).run(None, inputs)
    assert keys.shape == (AGENTS * K, 3, 3, 64)
    assert float(np.abs(keys - _merged(cache.keys)).max()) < TOL
    assert float(np.abs(values - _merged(cache.values)).max()) < TOL

    step = ReferenceEvaluator(str(out / DENOISER_FILE))
    gen = torch.Generator().manual_seed(0)
    for t in (999, 500, 0):  # DDIM-10's first and last steps and one between
        sample = torch.randn(AGENTS * K, 8, 10, generator=gen)
        timestep = torch.tensor([t])
        with torch.no_grad():
            expected = den.forward_cached(sample, timestep, cache).numpy()
        feed = {
            "sample": sample.numpy(),
            "timestep": timestep.numpy(),
            "memory_keys": _merged(cache.keys),
            "memory_values": _merged(cache.values),
        }
        (got,) = step.run(None, feed)
        assert got.shape == expected.shape
        assert float(np.abs(got - expected).max()) < TOL, f"timestep {t}"


def test_a_bad_model_path_is_an_error_naming_the_file(tmp_path, capsys):
    missing = tmp_path / "no-such-model.safetensors"
    with pytest.raises((ExportError, FileNotFoundError), match="no-such-model.safetensors"):
        export(missing, tmp_path / "out")
    garbage = tmp_path / "garbage.safetensors"
    garbage.write_bytes(b"\x10\x00\x00\x00\x00\x00\x00\x00not a header")
    with pytest.raises(ValueError, match="garbage.safetensors"):
        export(garbage, tmp_path / "out")
    with pytest.raises(SystemExit) as stop:
        main([str(missing), "--out", str(tmp_path / "out")])
    assert "no-such-model.safetensors" in str(stop.value)
    assert not (tmp_path / "out" / ENCODER_FILE).exists()


@pytest.mark.parametrize("mixing", ["attention", "mean"])
def test_other_architectures_export_too(tmp_path, mixing):
    """Neighbour attention (no shipped model uses it) on a fresh network, and a model without
    planner conditioning (DARE's): the encoder graph against torch."""
    from pcdp.checkpoint import save_checkpoint
    from pcdp.config import ModelConfig
    from pcdp.model import PolicyNetwork

    torch.manual_seed(0)
    conditioned = mixing == "attention"
    config = ModelConfig.preset(
        "cpu", encoder_mixing=mixing, condition_on_planner=conditioned, planner_pooling=conditioned
    )
    network = PolicyNetwork(config).eval()
    path = tmp_path / "fresh.safetensors"
    save_checkpoint(path, network)
    export(path, tmp_path / "onnx")
    inputs, planner = _candidates(network)
    obs = SimpleNamespace(**{k: torch.from_numpy(v) for k, v in inputs.items() if k != "planner"})
    ids = planner if config.condition_on_planner else None
    with torch.no_grad():
        cache = network.denoiser.cache(network.memory(network.encode(obs, ids), ids))
    graph = ReferenceEvaluator(str(tmp_path / "onnx" / ENCODER_FILE))
    assert ("planner" in graph.input_names) == conditioned  # an unconditioned model has no ids
    keys, values = graph.run(None, {k: inputs[k] for k in graph.input_names})
    assert float(np.abs(keys - _merged(cache.keys)).max()) < TOL
    assert float(np.abs(values - _merged(cache.values)).max()) < TOL


def test_a_missing_package_names_the_extra(tmp_path, monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "onnx", None)  # import onnx now raises ImportError
    with pytest.raises(ExportError, match=r"needs onnx.*pcdp\[train,export\]"):
        export(MODEL, tmp_path / "out")
