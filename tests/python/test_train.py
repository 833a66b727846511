import numpy as np
import pytest
import torch

from pcdp.checkpoint import load_checkpoint
from pcdp.config import TrainConfig
from pcdp.training.data import synthetic_batch
from pcdp.training.loop import train
from pcdp.training.sources import ArraySource, BatchListSource, split_by_episode
from pcdp.training.state import state_path


def small_train_config(**kw) -> TrainConfig:
    base = dict(
        steps=6, warmup_steps=2, lr=1e-3, batch_size=8, val_every=3, checkpoint_every=3, val_batches=1, seed=3
    )
    return TrainConfig(**{**base, **kw})


def test_split_keeps_episodes_whole():
    episodes = np.repeat(np.arange(20), 5)
    tr, va = split_by_episode(episodes, 0.2, seed=0)
    assert len(tr) + len(va) == 100 and len(va) == 20
    assert not set(episodes[tr]) & set(episodes[va])
    tr2, va2 = split_by_episode(episodes, 0.2, seed=0)
    assert np.array_equal(va, va2)


def test_array_source_trims_padding():
    b = synthetic_batch(6, num_nodes=30, seed=0)
    arrays = {
        k: getattr(b, k).numpy()
        for k in ("features", "node_mask", "neighbours", "current", "actions", "planner")
    }
    src = ArraySource(arrays, index=np.array([0, 2, 4]))
    got = src.sample(4, torch.Generator().manual_seed(0))
    assert len(got) == 4 and got.neighbours.dtype == torch.int64
    assert got.node_mask[:, :, -1].any()  # trimmed to the largest graph in the batch


def test_train_writes_checkpoint_and_resumes_identically(tiny_config, tmp_path):
    batches = [synthetic_batch(8, num_nodes=16, seed=s) for s in range(3)]
    cfg = small_train_config()
    straight = train(
        tiny_config,
        cfg,
        BatchListSource(batches),
        tmp_path / "a.safetensors",
        val_source=BatchListSource(batches[:1]),
        progress=False,
    )
    assert straight["step"] == 6 and "val_loss" in straight
    assert state_path(tmp_path / "a.safetensors").exists()
    net, extra = load_checkpoint(tmp_path / "a.safetensors")
    assert extra["step"] == 6

    # Interrupted after 3 steps (checkpoint_every=3), then resumed: the same final weights.
    with pytest.raises(_Interrupt):
        train(
            tiny_config,
            cfg,
            BatchListSource(batches),
            tmp_path / "b.safetensors",
            progress=False,
            log=_interrupt_at(3),
        )
    assert load_checkpoint(tmp_path / "b.safetensors")[1]["step"] == 3
    resumed = train(tiny_config, cfg, _Continue(batches, 3), tmp_path / "b.safetensors", progress=False)
    assert resumed["step"] == 6
    net_b, _ = load_checkpoint(tmp_path / "b.safetensors")
    for (k, v), (_, w) in zip(net.state_dict().items(), net_b.state_dict().items(), strict=True):
        torch.testing.assert_close(v, w, msg=k)


class _Interrupt(Exception):
    pass


def _interrupt_at(step):
    def log(metrics):
        if metrics["step"] == step:
            raise _Interrupt

    return log


class _Continue(BatchListSource):
    """The batch list continuing where an interrupted run stopped."""

    def __init__(self, batches, done):
        super().__init__(batches)
        self._next = done


def test_resume_refuses_other_model(tiny_config, tmp_path):
    from dataclasses import replace

    batches = [synthetic_batch(8, num_nodes=16, seed=0)]
    train(
        tiny_config,
        small_train_config(steps=3, checkpoint_every=3),
        BatchListSource(batches),
        tmp_path / "c.safetensors",
        progress=False,
    )
    with pytest.raises(ValueError, match="model_dim"):
        train(
            replace(tiny_config, model_dim=64),
            small_train_config(),
            BatchListSource(batches),
            tmp_path / "c.safetensors",
            progress=False,
        )


def test_training_on_native_demonstrations(tiny_config, tmp_path):
    core = pytest.importorskip("pcdp._core")
    from pcdp.training.sources import DatasetSource, load_demonstrations

    demos = tmp_path / "demos"
    core.generate_demos(
        demos, generate=2, size_m=40.0, planners="nearest,directional_+x", episodes_per_planner=1
    )
    dataset, episodes = load_demonstrations(demos, None)
    assert len(episodes) == len(dataset) > 0
    src = DatasetSource(dataset)
    batch = src.sample(4, torch.Generator().manual_seed(0))
    assert batch.actions.shape == (4, 8, 2) and batch.neighbours.shape[-1] == 25
    metrics = train(
        tiny_config,
        small_train_config(steps=2, warmup_steps=1, batch_size=4),
        src,
        tmp_path / "c.safetensors",
        progress=False,
    )
    assert metrics["step"] == 2


def _native_demos(core, path, planners="nearest,directional_+x", episodes=3):
    core.generate_demos(path, generate=2, size_m=40.0, planners=planners, episodes_per_planner=episodes)
    return path


def _dare_argv(demos, out):
    """A small streamed ground-truth run of ``demos`` into ``out`` (no ``--steps``)."""
    argv = ["--demos", str(demos), "--preset", "cpu", "--planners", "ground_truth", "--out", str(out)]
    return argv + ["--batch-size", "4", "--holdout-every", "3", "--chunk-files", "1", "--chunk-batches", "2"]


def test_cli_streams_windows_from_the_reader_and_resumes(tmp_path, capsys):
    core = pytest.importorskip("pcdp._core")
    import pcdp.cli.train as tr

    demos = _native_demos(core, tmp_path / "demos", planners="ground_truth", episodes=6)
    out = tmp_path / "dare.safetensors"
    argv = _dare_argv(demos, out)
    assert tr.main(argv + ["--steps", "2"]) == 0
    net, extra = load_checkpoint(out)
    assert not net.config.condition_on_planner
    assert extra["step"] == 2 and "val_loss" in extra["metrics"]
    assert extra["run"]["planners"] == "ground_truth" and extra["run"]["holdout_every"] == 3
    # Resumed with more steps: continues from step 2; another run configuration is refused.
    assert tr.main(argv + ["--steps", "3"]) == 0
    assert load_checkpoint(out)[1]["step"] == 3
    assert tr.main([a if a != "4" else "8" for a in argv] + ["--steps", "4"]) == 2
    err = capsys.readouterr().err
    assert "the run differs" in err and "batch_size" in err and "--fresh" in err


def test_cli_refuses_to_resume_on_rebuilt_demonstration_files(tmp_path, capsys):
    core = pytest.importorskip("pcdp._core")
    import pcdp.cli.train as tr
    from pcdp.training.state import TrainState, state_path

    demos = _native_demos(core, tmp_path / "demos", planners="ground_truth", episodes=4)
    out = tmp_path / "dare.safetensors"
    argv = _dare_argv(demos, out)
    assert tr.main(argv + ["--steps", "2"]) == 0
    # A state written before the fingerprint existed still resumes (and then records it).
    state = TrainState.load(state_path(out))
    del state.run["files_fingerprint"]
    state.save(state_path(out))
    assert tr.main(argv + ["--steps", "3"]) == 0
    assert "files_fingerprint" in TrainState.load(state_path(out)).run
    # The same folder rebuilt with other files (same count): the resume is refused, the state kept.
    victim = sorted(demos.glob("*.mcap"))[0]
    victim.write_bytes(victim.read_bytes() + b"\0")
    capsys.readouterr()
    assert tr.main(argv + ["--steps", "4"]) == 2
    err = capsys.readouterr().err
    assert "names or sizes changed" in err and "--fresh" in err and str(state_path(out)) in err
    assert TrainState.load(state_path(out)).step == 3


def test_streaming_source_visits_every_file_and_resumes_at_its_position(tmp_path):
    core = pytest.importorskip("pcdp._core")
    from pcdp.training.stream import StreamingSource

    demos = _native_demos(core, tmp_path / "demos")
    files = [str(f) for f in core.demo_files(demos)]
    assert files
    loads = []

    def load(chunk):
        loads.append(list(chunk))
        return core.Dataset(str(demos), files=list(chunk))

    src = StreamingSource(files, load, files_per_chunk=1, batches_per_chunk=2, seed=0)
    batches = [src.sample(3) for _ in range(2 * len(files) + 1)]
    assert {f for chunk in loads for f in chunk} == set(files)
    position = src.position
    # A fresh source at the saved position yields the same next batch as the running one.
    resumed = StreamingSource(files, load, files_per_chunk=1, batches_per_chunk=2, seed=0, position=position)
    a, b = src.sample(3), resumed.sample(3)
    assert torch.equal(a.actions, b.actions) and torch.equal(a.features, b.features)
    assert all(batch.actions.shape == (3, 8, 2) for batch in batches)


def test_holdout_splits_episodes_by_index_and_below_index_keeps_a_prefix(tmp_path):
    core = pytest.importorskip("pcdp._core")
    demos = _native_demos(core, tmp_path / "demos", episodes=6)
    every = core.Dataset(str(demos))
    train = core.Dataset(str(demos), holdout_every=3, holdout=False)
    val = core.Dataset(str(demos), holdout_every=3, holdout=True)
    tr_eps, va_eps = set(train.episode_index()), set(val.episode_index())
    assert tr_eps and va_eps and not tr_eps & va_eps
    assert tr_eps | va_eps == set(every.episode_index())
    prefix = core.Dataset(str(demos), below_index=4)
    assert set(prefix.episode_index()) == {i for i in every.episode_index() if i < 4}


def test_cli_refuses_to_replace_a_model_it_is_not_resuming(tmp_path, capsys):
    core = pytest.importorskip("pcdp._core")
    import pcdp.cli.train as tr

    demos = _native_demos(core, tmp_path / "demos", planners="ground_truth", episodes=2)
    out = tmp_path / "model.safetensors"
    out.write_bytes(b"someone's model")
    argv = ["--demos", str(demos), "--planners", "ground_truth", "--out", str(out)]
    argv += ["--batch-size", "4", "--holdout-every", "3", "--steps", "2"]
    assert tr.main(argv) == 2
    assert "exists" in capsys.readouterr().err and out.read_bytes() == b"someone's model"
    assert tr.main([*argv, "--force"]) == 0
    assert load_checkpoint(out)[1]["step"] == 2
    assert tr.main([*argv, "--steps", "3"]) == 0  # a resume replaces it without --force
    assert tr.main([*argv, "--fresh"]) == 2  # starting over does not


def test_cli_init_starts_a_new_run_from_a_checkpoints_weights(tmp_path, capsys):
    core = pytest.importorskip("pcdp._core")
    import pcdp.cli.train as tr

    demos = _native_demos(core, tmp_path / "demos", planners="ground_truth", episodes=4)
    base = ["--demos", str(demos), "--preset", "cpu", "--batch-size", "4", "--holdout-every", "3"]
    base += ["--chunk-files", "1", "--chunk-batches", "2", "--steps", "2"]
    gt = [*base, "--planners", "ground_truth"]
    first = tmp_path / "first.safetensors"
    assert tr.main([*gt, "--out", str(first)]) == 0
    start = load_checkpoint(first)[0].state_dict()

    def same(path):
        got = load_checkpoint(path)[0].state_dict()
        return all(torch.allclose(v, start[k], atol=1e-7) for k, v in got.items())

    # From first's weights with a vanishing learning rate the weights stay first's; without
    # --init the same run starts from a fresh network.
    tuned = tmp_path / "tuned.safetensors"
    assert tr.main([*gt, "--out", str(tuned), "--init", str(first), "--lr", "1e-12"]) == 0
    assert same(tuned)
    run = load_checkpoint(tuned)[1]["run"]
    assert run["init"]["path"] == str(first.resolve()) and run["lr"] == 1e-12
    scratch = tmp_path / "scratch.safetensors"
    assert tr.main([*gt, "--out", str(scratch), "--lr", "1e-12"]) == 0
    assert not same(scratch)
    # A checkpoint of another model (here: unconditioned for a planner-conditioned run) is refused.
    capsys.readouterr()
    pcdp = [*base, "--planners", "all", "--out", str(tmp_path / "p.safetensors")]
    assert tr.main([*pcdp, "--init", str(first)]) == 2
    err = capsys.readouterr().err
    assert "first.safetensors" in err and "condition_on_planner" in err
