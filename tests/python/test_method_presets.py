"""The method presets have one definition, in Rust (``pcdp methods``, ``_core.METHOD_PRESETS``);
the torch mirror that the analyses still use (:data:`pcdp.methods.DIFFUSION_METHODS`) must name
the same rows with the same specs."""

import pytest

core = pytest.importorskip("pcdp._core")


def _spec(m) -> str:
    proposer = {
        "planner": f"per-planner:{m.k // 8}",
        "null": f"null:{m.k}",
        "sample": f"samples:{m.k}",
    }[m.proposer]
    selection = {"exhaustive": "joint", "independent": "independent"}[m.selector]
    spec = f"{m.model}/{proposer}/{selection}/{m.score}"
    if m.extra:
        spec += f"/extra:{m.extra}"
    if m.guidance is not None:
        spec += f"/guidance:{m.guidance:g}"
    if m.travel is not None:
        spec += f"/travel:{m.travel:g}"
    return spec


def test_the_torch_mirror_names_every_preset_with_its_spec():
    pytest.importorskip("torch")
    from pcdp.methods import DIFFUSION_METHODS

    presets = {name: spec for name, spec, _ in core.METHOD_PRESETS}
    assert set(presets) == set(DIFFUSION_METHODS)
    for name, method in DIFFUSION_METHODS.items():
        assert presets[name] == _spec(method), name


def test_every_preset_runs_with_the_shipped_models():
    """Each preset resolves against models/index.json (its model exists and fits its proposer)
    and takes one decision."""
    from pathlib import Path

    models = Path(__file__).resolve().parents[2] / "models"
    for name, spec, about in core.METHOD_PRESETS:
        assert about and "/" in spec, name
        ep = core.Episode(core.Map.generate(40.0, 0), agents=2, seed=0)
        candidates, chosen = core.Driver(name, 2, "ddim:2", 0, str(models)).step(ep)
        assert candidates.shape[:2][0] == 2 and len(chosen) == 2 and ep.steps == 1, name


def test_models_are_found_in_the_package_and_a_missing_index_names_every_place(tmp_path, monkeypatch):
    from pcdp import runtime

    assert (runtime.models_dir() / "index.json").is_file()
    assert runtime.model_file("pcdp").name == "pcdp-cpu.safetensors"
    monkeypatch.setenv("PCDP_MODELS", str(tmp_path))
    assert runtime.model_dirs()[0] == tmp_path
    # A setting is never passed over: its folder has no index, and the error says so.
    with pytest.raises(FileNotFoundError, match=r"\$PCDP_MODELS=.*no models index"):
        runtime.model_file("pcdp")
    monkeypatch.delenv("PCDP_MODELS")
    monkeypatch.setattr(runtime, "model_dirs", lambda: [tmp_path / "a", tmp_path / "b"])
    monkeypatch.setattr(runtime.Path, "cwd", lambda: tmp_path)
    with pytest.raises(FileNotFoundError, match="a, .*b"):
        runtime.model_file("pcdp")
