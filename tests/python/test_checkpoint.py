from dataclasses import replace

import pytest
import torch

from pcdp.checkpoint import CheckpointError, load_checkpoint, load_weights, read_metadata, save_checkpoint
from pcdp.model import PolicyNetwork
from pcdp.training.data import synthetic_batch


def test_round_trip_gives_same_outputs(tiny_config, tmp_path):
    net = PolicyNetwork(tiny_config).eval()
    path = tmp_path / "policy.safetensors"
    save_checkpoint(path, net, extra={"step": 7})
    loaded, extra = load_checkpoint(path)
    loaded.eval()
    assert extra == {"step": 7} and loaded.config == tiny_config
    b = synthetic_batch(3, num_nodes=20, seed=0)
    x, t = torch.randn(3, 8, 10), torch.tensor([1, 2, 3])
    torch.testing.assert_close(net(b, x, t, b.planner), loaded(b, x, t, b.planner), rtol=0, atol=0)
    assert read_metadata(path)[0].planners == tiny_config.planners
    assert not (tmp_path / "policy.safetensors.tmp").exists()


def test_file_is_plain_safetensors(tiny_config, tmp_path):
    path = tmp_path / "policy.safetensors"
    save_checkpoint(path, PolicyNetwork(tiny_config))
    from safetensors import safe_open

    with safe_open(str(path), framework="pt") as f:
        meta = f.metadata()
    assert set(meta) >= {"pcdp_format", "model_config"}
    assert '"planners"' in meta["model_config"]


def test_shape_mismatch_names_file_and_tensor(tiny_config, tmp_path):
    path = tmp_path / "small.safetensors"
    save_checkpoint(path, PolicyNetwork(tiny_config))
    bigger = PolicyNetwork(replace(tiny_config, model_dim=64))
    with pytest.raises(CheckpointError, match=r"small\.safetensors.*shape mismatch"):
        load_weights(path, bigger)
    with pytest.raises(CheckpointError, match=r"small\.safetensors.*model_dim: file has 32, expected 64"):
        load_checkpoint(path, expected=bigger.config)


def test_vocabulary_mismatch_is_an_error(tiny_config, tmp_path):
    path = tmp_path / "p.safetensors"
    save_checkpoint(path, PolicyNetwork(tiny_config))
    other = list(tiny_config.planners[::-1])
    with pytest.raises(CheckpointError, match=r"p\.safetensors: planner vocabulary"):
        load_checkpoint(path, planners=other)
    load_checkpoint(path, planners=list(tiny_config.planners))


def test_unconditioned_checkpoint_does_not_fit_conditioned_model(tiny_config, tmp_path):
    path = tmp_path / "dare.safetensors"
    dare = replace(tiny_config, condition_on_planner=False, planner_pooling=False)
    save_checkpoint(path, PolicyNetwork(dare))
    with pytest.raises(CheckpointError, match="unexpected|missing|shape"):
        load_weights(path, PolicyNetwork(tiny_config))


def test_corrupt_file_is_a_clear_error(tmp_path):
    path = tmp_path / "junk.safetensors"
    path.write_bytes(b"not a checkpoint at all")
    with pytest.raises(CheckpointError, match="junk.safetensors"):
        load_checkpoint(path)
    with pytest.raises(FileNotFoundError):
        load_checkpoint(tmp_path / "missing.safetensors")


def test_non_finite_weights_and_a_folder_are_refused_naming_the_file(tiny_config, tmp_path):
    import torch

    net = PolicyNetwork(tiny_config)
    with torch.no_grad():
        next(iter(net.parameters())).view(-1)[0] = float("nan")
    path = tmp_path / "nan.safetensors"
    save_checkpoint(path, net)
    with pytest.raises(CheckpointError, match=r"nan\.safetensors.*NaN or infinite values"):
        load_checkpoint(path)
    with pytest.raises(CheckpointError, match="is a directory"):
        load_checkpoint(tmp_path)


def _rewrite_metadata(path, **changes):
    from safetensors import safe_open
    from safetensors.torch import save_file

    with safe_open(str(path), framework="pt") as f:
        meta = f.metadata()
        tensors = {k: f.get_tensor(k) for k in f.keys()}
    meta.update(changes)
    meta = {k: v for k, v in meta.items() if v is not None}
    save_file(tensors, str(path), metadata=meta)


def test_the_contract_is_stored_and_a_different_one_refused(tiny_config, tmp_path):
    import json

    from pcdp import constants
    from pcdp.checkpoint import CONTRACT

    path = tmp_path / "policy.safetensors"
    save_checkpoint(path, PolicyNetwork(tiny_config))
    from safetensors import safe_open

    with safe_open(str(path), framework="pt") as f:
        assert json.loads(f.metadata()["contract"])["feature_scale_m"] == constants.FEATURE_SCALE_M
    _rewrite_metadata(path, contract=json.dumps({**CONTRACT, "utility_scale": 40.0}))
    expected = r"policy.safetensors: .*utility_scale: file has 40.0, this build 39.0"
    with pytest.raises(CheckpointError, match=expected):
        load_checkpoint(path)
    _rewrite_metadata(path, contract=None)  # a file written before the contract was stored
    assert load_checkpoint(path)[0].config == tiny_config


@pytest.mark.parametrize("dtype", [torch.float64, torch.float16, torch.int64])
def test_tensors_of_another_dtype_are_refused_naming_the_file_and_tensor(tiny_config, tmp_path, dtype):
    net = PolicyNetwork(tiny_config)
    path = tmp_path / "cast.safetensors"
    state = net.state_dict()
    name = sorted(state)[0]
    save_checkpoint(path, net, state_dict={**state, name: state[name].to(dtype)})
    with pytest.raises(
        CheckpointError, match=rf"cast\.safetensors.*dtype mismatch {name}: file \w+, model F32"
    ):
        load_checkpoint(path)
    with pytest.raises(CheckpointError, match="dtype mismatch"):
        load_weights(path, PolicyNetwork(tiny_config))
