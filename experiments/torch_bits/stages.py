"""Where the Rust runtime and torch part: every stage of one decision of the parity test's episode
(encoder, pooling, static memory, time token, each decoder layer, the sampler's samples) as the
fraction of bit-equal values, in the order they are computed.

Needs the runtime's stage dumps (``pcdp_policy::stage!``):
``.venv/bin/maturin develop --release --features stage-dump``, then
``.venv/bin/python experiments/torch_bits/stages.py [model.safetensors]``. Environment:
``SAMPLER`` (default ``ddim:1``), ``OBS`` (the decision, default 0; the runtime takes the earlier
ones first, so its frame cache is as in the test), ``TORCH_THREADS`` (default 1).
"""

from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path

# torch's AVX2 kernels, the ones the runtime follows (as tests/python/conftest.py pins them).
os.environ.setdefault("ATEN_CPU_CAPABILITY", "avx2")
os.environ.setdefault("ONEDNN_MAX_CPU_ISA", "AVX2")

import numpy as np  # noqa: E402
import torch  # noqa: E402
import torch.nn.functional as F  # noqa: E402

from pcdp import _core  # noqa: E402
from pcdp.checkpoint import load_checkpoint  # noqa: E402
from pcdp.model import denoiser as D  # noqa: E402
from pcdp.policy import Policy  # noqa: E402
from pcdp.training.data import Batch  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "tests/python"))
import test_runtime_parity as T  # noqa: E402


class Recorder:
    """torch's tensors at the runtime's stages, by stage name, in the order first seen."""

    def __init__(self) -> None:
        self.values: dict[str, list[np.ndarray]] = {}

    def put(self, key: str, t: torch.Tensor) -> None:
        self.values.setdefault(key, []).append(t.detach().float().numpy().copy())

    def output(self, key: str):
        return lambda module, inputs, out: self.put(key, out)

    def input(self, key: str):
        return lambda module, inputs, out: self.put(key, inputs[0])

    def hook(self, network) -> None:
        """Forward hooks on the modules whose inputs or outputs are the runtime's stages."""
        enc, den = network.encoder, network.denoiser
        enc.embed.register_forward_hook(self.input("enc_x0"))
        enc.embed.register_forward_hook(self.output("enc_embed"))
        for i, layer in enumerate(enc.layers):
            layer.norm1.register_forward_hook(self.output(f"enc{i}_norm1"))
            layer.attn.register_forward_hook(self.output(f"enc{i}_mix"))
            layer.norm2.register_forward_hook(self.input(f"enc{i}_x1"))
            layer.norm2.register_forward_hook(self.output(f"enc{i}_norm2"))
            after = enc.layers[i + 1].norm1 if i + 1 < len(enc.layers) else enc.norm
            after.register_forward_hook(self.input(f"enc{i}_x2"))
        enc.norm.register_forward_hook(self.output("enc_norm"))
        enc.pool_attn.out_proj.register_forward_hook(self.input("pool_y"))
        enc.proj.register_forward_hook(self.output("pool_z"))
        calls = [0]

        def condition(module, inputs, out) -> None:  # static memory first, then time tokens
            if calls[0] == 0:
                self.put("static_memory", out)
            else:
                self.put("time_e", inputs[0])
                self.put("time_token", out)
            calls[0] += 1

        den.cond_encoder.register_forward_hook(condition)
        den.input_emb.register_forward_hook(self.input("sample"))
        cache = D.Denoiser.cache

        def recorded_cache(module, memory):
            c = cache(module, memory)
            for layer, (k, v) in enumerate(zip(c.keys, c.values, strict=True)):
                self.put(f"cache_k{layer}", k.transpose(1, 2).flatten(2))
                self.put(f"cache_v{layer}", v.transpose(1, 2).flatten(2))
            return c

        D.Denoiser.cache = recorded_cache
        for i, layer in enumerate(den.decoder.layers):
            sa, ca = layer.self_attn, layer.multihead_attn
            d = sa.embed_dim
            layer.norm1.register_forward_hook(self.input(f"dec{i}_x0"))
            layer.norm1.register_forward_hook(self.output(f"dec{i}_norm1"))
            layer.norm1.register_forward_hook(
                lambda m, x, o, i=i, sa=sa: self.put(
                    f"dec{i}_qkv", F.linear(o, sa.in_proj_weight, sa.in_proj_bias)
                )
            )
            sa.out_proj.register_forward_hook(self.input(f"dec{i}_sa_y"))
            layer.norm2.register_forward_hook(self.input(f"dec{i}_x1"))
            layer.norm2.register_forward_hook(self.output(f"dec{i}_norm2"))
            layer.norm2.register_forward_hook(
                lambda m, x, o, i=i, ca=ca, d=d: self.put(
                    f"dec{i}_ca_q", F.linear(o, ca.in_proj_weight[:d], ca.in_proj_bias[:d])
                )
            )
            ca.out_proj.register_forward_hook(self.input(f"dec{i}_ca_y"))
            layer.norm3.register_forward_hook(self.input(f"dec{i}_x2"))
            layer.norm3.register_forward_hook(self.output(f"dec{i}_norm3"))
            layer.linear2.register_forward_hook(self.input(f"dec{i}_hidden"))
        den.ln_f.register_forward_hook(self.input("dec_x"))
        den.ln_f.register_forward_hook(self.output("dec_lnf"))
        den.head.register_forward_hook(self.output("dec_out"))


def torch_layout(key: str, values: list[np.ndarray], rust: np.ndarray, obs: dict, agents: int) -> np.ndarray:
    """torch's values of a stage in the runtime's layout: the runtime pools per agent and frame
    (torch per agent and candidate), and encodes a frame once where the two frames are equal."""
    arr = values[0] if len(values) == 1 else np.concatenate([v.reshape(-1) for v in values])
    if key.startswith("pool") and arr.ndim == 3 and arr.shape[0] % agents == 0:
        arr = arr.reshape(agents, arr.shape[0] // agents, arr.shape[1], -1).transpose(0, 2, 1, 3)
        if rust.size * 2 == arr.size:
            arr = arr[:, 1]
    arr = np.ascontiguousarray(arr, dtype=np.float32).reshape(-1)
    if rust.size * 2 == arr.size and key.startswith("enc"):
        mask = np.asarray(obs["node_mask"])
        counts = mask.reshape(agents, -1, mask.shape[-1]).sum(-1).reshape(-1)
        rows = arr.reshape(counts.sum(), -1)
        starts = np.concatenate([[0], np.cumsum(counts)])
        arr = np.concatenate([rows[starts[2 * a + 1] : starts[2 * a + 2]] for a in range(agents)]).reshape(-1)
    return arr


def main() -> None:
    # Read by the runtime at its first dump and its first parallel loop.
    dump = Path(tempfile.mkdtemp(prefix="pcdp-dump-"))
    os.environ["PCDP_DUMP"] = str(dump)
    os.environ["RAYON_NUM_THREADS"] = "1"
    torch.set_num_threads(int(os.environ.get("TORCH_THREADS", "1")))
    name = sys.argv[1] if len(sys.argv) > 1 else "pcdp-cpu.safetensors"
    sampler = os.environ.get("SAMPLER", "ddim:1")
    kind, steps = sampler.split(":")
    index = int(os.environ.get("OBS", "0"))
    network, _ = load_checkpoint(T.MODELS / name)
    recorder = Recorder()
    recorder.hook(network)
    observations = T._observations()
    rust_policy = _core.Policy(str(T.MODELS / name), sampler)
    for i in range(index):
        ids = T._ids(network.config, len(observations[i]["current"]))
        rust_policy.sample_actions(observations[i], ids, noise=T._noise((kind, int(steps)), ids.size, seed=i))
    for f in dump.glob("*.f32"):
        f.unlink()
    obs = observations[index]
    ids = T._ids(network.config, len(obs["current"]))
    noise = T._noise((kind, int(steps)), ids.size, seed=index)
    with torch.no_grad():
        batch = Batch.from_numpy(obs).observation()
        expected = Policy(network, method=kind, steps=int(steps)).sample_actions(
            batch, torch.from_numpy(ids), noise=torch.from_numpy(noise)
        )
    got = rust_policy.sample_actions(obs, ids, noise=noise)
    equal = (expected.numpy().view(np.uint32) == got.view(np.uint32)).mean() * 100
    print(f"{'candidates':16s} {equal:6.2f}% bit-equal  max abs {np.abs(expected.numpy() - got).max():.3g}")
    for key, values in recorder.values.items():
        path = dump / f"{key}.f32"
        if not path.exists():
            print(f"{key:16s} (no stage dump: was the runtime built with --features stage-dump?)")
            continue
        rust = np.fromfile(path, dtype=np.float32)
        want = torch_layout(key, values, rust, obs, ids.shape[0])
        if rust.size != want.size:
            print(f"{key:16s} sizes differ: runtime {rust.size}, torch {want.size}")
            continue
        equal = (rust.view(np.uint32) == want.view(np.uint32)).mean() * 100
        print(f"{key:16s} {equal:6.2f}% bit-equal  max abs {np.abs(rust - want).max():.3g}  ({rust.size})")


if __name__ == "__main__":
    main()
