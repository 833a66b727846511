"""A row of results.csv names its spec and its model's hash, through the binding as a Ray task
records it (``run_episode`` elsewhere, ``Evaluation.record`` here) and for an external method
whose caller gives them."""

import csv
import json

import pytest

core = pytest.importorskip("pcdp._core")


def _rows(out):
    with open(out / "results.csv", newline="") as f:
        return list(csv.DictReader(f))


def test_a_row_recorded_from_a_task_elsewhere_names_the_runs_spec_and_model(tiny_models_dir, tmp_path):
    out = tmp_path / "ray-like"
    ev = core.Evaluation(
        str(out), ["nearest", "pcdp-rerank"], generate=1, size_m=45.0, agents=2, max_steps=3,
        models=str(tiny_models_dir),
    )  # fmt: skip
    spec, digest = ev.learned["pcdp-rerank"]
    for method in ("nearest", "pcdp-rerank"):
        metrics = core.run_episode(ev.spec(0), method, models=str(tiny_models_dir), model_sha256=digest)
        ev.record(0, method, metrics)
    ev.finish()
    by_method = {r["method"]: r for r in _rows(out)}
    assert (by_method["pcdp-rerank"]["spec"], by_method["pcdp-rerank"]["model_sha256"]) == (spec, digest)
    assert (by_method["nearest"]["spec"], by_method["nearest"]["model_sha256"]) == ("", "")


def test_an_external_methods_identity_is_kept_and_a_second_one_refused(tmp_path):
    out = tmp_path / "external"
    ev = core.Evaluation(
        str(out), ["nearest", "policy"], external=["policy"], generate=2, size_m=45.0, agents=2,
        max_steps=3,
    )  # fmt: skip
    a, b = "a" * 64, "b" * 64

    def metrics(m):
        return json.dumps(ev.episode(m).metrics())

    ev.record(0, "policy", metrics(0), spec="my-policy/v1", model_sha256=a)
    with pytest.raises(core.EvalError, match=f"{a}.*{b}"):
        ev.record(1, "policy", metrics(1), spec="my-policy/v1", model_sha256=b)
    with pytest.raises(core.EvalError, match="64 lowercase hex"):
        ev.record(1, "policy", metrics(1), spec="my-policy/v1", model_sha256="xyz")
    # A caller that gives none, as before, records none (here: refused, the folder's has one).
    with pytest.raises(core.EvalError, match="no spec and no model hash"):
        ev.record(1, "policy", metrics(1))
    ev.record(1, "policy", metrics(1), spec="my-policy/v1", model_sha256=a)
    ev.finish()
    rows = [r for r in _rows(out) if r["method"] == "policy"]
    assert [(r["spec"], r["model_sha256"]) for r in rows] == [("my-policy/v1", a)] * 2
