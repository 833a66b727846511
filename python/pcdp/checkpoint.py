"""Self-describing checkpoints: one safetensors file with weights, config and planner vocabulary.

The safetensors metadata holds ``pcdp_format`` (this layout's version), ``model_config`` (JSON of
:class:`pcdp.config.ModelConfig`, which includes the planner vocabulary ``planners``),
``contract`` (the observation and action numbers the weights were trained with: feature scales,
lattice spacing, horizons; loading refuses a file whose numbers differ from this build's) and
any extra JSON given by the caller (training step, metrics, run configuration). No pickle is
involved. Files are written to a temporary name and renamed, so a crash never leaves a partial
file over a good one.

Example::

    >>> import tempfile, os
    >>> from pcdp.config import ModelConfig
    >>> from pcdp.model import PolicyNetwork
    >>> net = PolicyNetwork(ModelConfig.preset("cpu"))
    >>> path = os.path.join(tempfile.mkdtemp(), "policy.safetensors")
    >>> save_checkpoint(path, net, extra={"step": 3})
    >>> loaded, extra = load_checkpoint(path)
    >>> extra["step"], loaded.config == net.config
    (3, True)
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import torch
from safetensors import SafetensorError, safe_open
from safetensors.torch import save as safetensors_bytes

from . import constants
from .atomic import replacing
from .config import ConfigError, ModelConfig, planner_list
from .model import PolicyNetwork

FORMAT = "pcdp-policy/1"

#: The observation and action contract a checkpoint's weights depend on (:mod:`pcdp.constants`).
#: Files written before it was stored have no ``contract`` entry and were trained with these values.
CONTRACT = {
    "feature_scale_m": constants.FEATURE_SCALE_M,
    "utility_scale": constants.UTILITY_SCALE,
    "lattice_m": constants.LATTICE_M,
    "max_offset": constants.MAX_OFFSET,
    "node_features": constants.NODE_FEATURES,
    "obs_horizon": constants.OBS_HORIZON,
    "pred_horizon": constants.PRED_HORIZON,
}


#: The safetensors header's name of each torch dtype a network holds.
SAFETENSORS_DTYPES = {
    torch.float32: "F32",
    torch.float64: "F64",
    torch.float16: "F16",
    torch.bfloat16: "BF16",
    torch.int64: "I64",
    torch.int32: "I32",
    torch.int8: "I8",
    torch.uint8: "U8",
    torch.bool: "BOOL",
}


class CheckpointError(ValueError):
    """A checkpoint file is unreadable, or does not fit the expected model or vocabulary."""


def save_checkpoint(
    path: str | os.PathLike,
    network: PolicyNetwork,
    extra: dict[str, Any] | None = None,
    state_dict: dict[str, torch.Tensor] | None = None,
) -> None:
    """Write ``network``'s weights (or ``state_dict``, e.g. EMA weights) with its config."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with replacing(path) as (f,):
        f.write(checkpoint_bytes(network, extra, state_dict))


def checkpoint_bytes(
    network: PolicyNetwork,
    extra: dict[str, Any] | None = None,
    state_dict: dict[str, torch.Tensor] | None = None,
) -> bytes:
    """The checkpoint file :func:`save_checkpoint` writes, as bytes."""
    tensors = {k: v.detach().contiguous().cpu() for k, v in (state_dict or network.state_dict()).items()}
    metadata = {
        "pcdp_format": FORMAT,
        "model_config": json.dumps(network.config.to_dict()),
        "contract": json.dumps(CONTRACT),
        "extra": json.dumps(extra or {}),
    }
    return safetensors_bytes(tensors, metadata=metadata)


def read_metadata(path: str | os.PathLike) -> tuple[ModelConfig, dict[str, Any]]:
    """The model config and extra metadata of a checkpoint, without loading weights."""
    if os.path.isdir(path):
        raise CheckpointError(f"{path}: is a directory, not a checkpoint file")
    try:
        with safe_open(str(path), framework="pt") as f:
            meta = f.metadata() or {}
    except FileNotFoundError:
        raise
    except (SafetensorError, OSError, ValueError) as e:
        raise CheckpointError(f"{path}: not a readable safetensors checkpoint ({e})") from e
    if meta.get("pcdp_format") != FORMAT:
        raise CheckpointError(f"{path}: format {meta.get('pcdp_format')!r}, expected {FORMAT!r}")
    try:
        config = ModelConfig.from_dict(json.loads(meta["model_config"]))
        extra = json.loads(meta.get("extra", "{}"))
        contract = json.loads(meta["contract"]) if "contract" in meta else CONTRACT
    except (KeyError, json.JSONDecodeError, ConfigError, TypeError) as e:
        raise CheckpointError(f"{path}: bad model config in metadata ({e})") from e
    if contract != CONTRACT:
        saved = contract if isinstance(contract, dict) else {}
        diffs = {k: (saved.get(k), v) for k, v in CONTRACT.items() if saved.get(k) != v}
        text = ", ".join(f"{k}: file has {a!r}, this build {b!r}" for k, (a, b) in diffs.items())
        text = text or repr(contract)
        raise CheckpointError(f"{path}: trained with another observation/action contract ({text})")
    return config, extra


def load_checkpoint(
    path: str | os.PathLike,
    expected: ModelConfig | None = None,
    planners: Sequence[str] | None = None,
    map_location: str | torch.device = "cpu",
) -> tuple[PolicyNetwork, dict[str, Any]]:
    """Build the network a checkpoint describes and load its weights.

    ``expected``: the config the caller needs (a mismatch names the differing fields);
    ``planners``: the planner vocabulary the caller's ids refer to (a mismatch is an error).
    """
    if planners is not None:
        planners = planner_list(planners)
    config, extra = read_metadata(path)
    if planners is not None and planners != config.planners:
        raise CheckpointError(
            f"{path}: planner vocabulary {list(config.planners)} does not match the expected {list(planners)}"
        )
    if expected is not None and expected != config:
        diffs = ", ".join(
            f"{k}: file has {a!r}, expected {b!r}" for k, (a, b) in config.differences(expected).items()
        )
        raise CheckpointError(f"{path}: model config does not match ({diffs})")
    with torch.device("meta"):  # the shapes first: a bad config must not allocate its network
        _check_weights(path, PolicyNetwork(config).state_dict(), load=False)
    network = PolicyNetwork(config)
    load_weights(path, network, map_location=map_location)
    return network.to(map_location), extra


def load_weights(
    path: str | os.PathLike, network: PolicyNetwork, map_location: str | torch.device = "cpu"
) -> None:
    """Load a checkpoint's tensors into an existing network; shapes and names must match exactly."""
    network.load_state_dict(_check_weights(path, network.state_dict(), map_location=map_location))


def _check_weights(
    path: str | os.PathLike,
    own: dict[str, torch.Tensor],
    load: bool = True,
    map_location: str | torch.device = "cpu",
) -> dict[str, torch.Tensor]:
    """The file's tensors, checked against ``own`` (names, shapes, dtypes, finite values); with
    ``load=False`` only names, shapes and dtypes, read from the header without loading a tensor."""
    try:
        with safe_open(str(path), framework="pt", device=str(map_location)) as f:
            keys = set(f.keys())
            missing, unexpected = sorted(set(own) - keys), sorted(keys - set(own))
            wrong, dtypes, nonfinite = [], [], []
            tensors = {}
            for k in sorted(keys & set(own)):
                header = f.get_slice(k)
                shape = tuple(header.get_shape())
                if shape != tuple(own[k].shape):
                    wrong.append(f"{k}: file {shape}, model {tuple(own[k].shape)}")
                    continue
                want = SAFETENSORS_DTYPES.get(own[k].dtype, str(own[k].dtype))
                if header.get_dtype() != want:  # load_state_dict would cast it silently
                    dtypes.append(f"{k}: file {header.get_dtype()}, model {want}")
                    continue
                if not load:
                    continue
                t = f.get_tensor(k)
                if t.is_floating_point() and not bool(torch.isfinite(t).all()):
                    nonfinite.append(k)
                tensors[k] = t
    except (SafetensorError, OSError, ValueError) as e:
        raise CheckpointError(f"{path}: not a readable safetensors checkpoint ({e})") from e
    problems = []
    if wrong:
        problems.append("shape mismatch " + "; ".join(wrong[:5]) + (" ..." if len(wrong) > 5 else ""))
    if dtypes:
        problems.append("dtype mismatch " + "; ".join(dtypes[:5]) + (" ..." if len(dtypes) > 5 else ""))
    if nonfinite:
        problems.append(f"NaN or infinite values in {nonfinite[:5]}" + (" ..." if len(nonfinite) > 5 else ""))
    if missing:
        problems.append(f"missing {missing[:5]}" + (" ..." if len(missing) > 5 else ""))
    if unexpected:
        problems.append(f"unexpected {unexpected[:5]}" + (" ..." if len(unexpected) > 5 else ""))
    if problems:
        raise CheckpointError(f"{path}: weights do not fit the model ({'; '.join(problems)})")
    return tensors
