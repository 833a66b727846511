"""pcdp-figure diversity: a PNG of eight planner-conditioned trajectories beside eight DARE samples."""

import json

import pytest
from PIL import Image

pytest.importorskip("pcdp._core")


def _argv(tiny_models, out, **extra):
    argv = ["diversity", "--generate", "1", "--size-m", "40", "--warmup", "2", "--sampler", "ddim:2"]
    argv += ["--pcdp-model", str(tiny_models["pcdp"]), "--dare-model", str(tiny_models["dare"])]
    argv += ["--out", str(out), "--scale", "2", "--window-m", "30"]
    for k, v in extra.items():
        argv += [f"--{k.replace('_', '-')}", str(v)]
    return argv


def test_the_diversity_figure_is_two_panels_with_eight_trajectories_each(tiny_models, tmp_path, capsys):
    from pcdp.cli.figure import PLANNER_COLOURS, main

    out = tmp_path / "diversity.png"
    assert main(_argv(tiny_models, out)) == 0
    result = json.loads(capsys.readouterr().out)
    img = Image.open(out)
    img.verify()
    img = Image.open(out).convert("RGB")
    panel = 75 * 2  # 30 m / 0.4 m cells at scale 2
    assert img.width == 2 * panel + 12 and img.height > panel
    colours = {c for _, c in img.getcolors(maxcolors=1 << 20)}
    assert set(PLANNER_COLOURS) <= colours  # the legend names every planner
    # Above the legends, over the belief, both panels draw trajectories in planner colours.
    for x0 in (0, panel + 12):
        area = img.crop((x0, 18, x0 + panel, 18 + panel))
        drawn = {c for _, c in area.getcolors(maxcolors=1 << 20)}
        assert drawn & set(PLANNER_COLOURS), f"no trajectory in the panel at x={x0}"
    for name in ("pcdp", "dare"):
        assert 1 <= result[name]["distinct"] <= 8 and result[name]["mean_end_distance_m"] >= 0
    assert result["step"] == 2
    assert not list(tmp_path.glob("*.partial"))


def test_an_unconditioned_or_missing_pcdp_model_is_a_one_line_error(tiny_models, tmp_path, capsys):
    from pcdp.cli.figure import main

    argv = _argv(tiny_models, tmp_path / "f.png")
    argv[argv.index(str(tiny_models["pcdp"]))] = str(tiny_models["dare"])
    assert main(argv) == 2
    assert "not planner-conditioned" in capsys.readouterr().err
    argv = _argv(tiny_models, tmp_path / "f.png")
    argv[argv.index(str(tiny_models["pcdp"]))] = str(tmp_path / "missing.safetensors")
    assert main(argv) == 2
    assert "missing.safetensors" in capsys.readouterr().err
    assert not (tmp_path / "f.png").exists()


def test_the_figure_needs_no_torch(tiny_models, tmp_path, no_torch_env):
    # The wheel alone draws it: the models are sampled by the Rust runtime.
    import subprocess
    import sys

    out = tmp_path / "diversity.png"
    code = "import sys; from pcdp.cli.figure import main; sys.exit(main(sys.argv[1:]))"
    ran = subprocess.run(
        [sys.executable, "-c", code, *_argv(tiny_models, out)],
        env=no_torch_env,
        capture_output=True,
        text=True,
    )
    assert ran.returncode == 0, ran.stderr
    assert json.loads(ran.stdout)["pcdp"]["distinct"] >= 1 and out.exists()
