"""Integer arguments of the Python commands: out-of-range seeds, counts, step limits and agent
counts are argparse errors (exit status 2, one line naming the option), never a traceback."""

import importlib

import pytest

pytest.importorskip("pcdp._core")

TOO_BIG = str(2**64)
BAD = [
    ("demos", ["--generate", "1", "--seed", "-1"], "--seed"),
    ("demos", ["--generate", "1", "--seed", TOO_BIG], "--seed"),
    ("demos", ["--generate", "0"], "--generate"),
    ("demos", ["--generate", "2", "--seed", str(2**64 - 1)], "--seed"),
    ("demos", ["--generate", "1", "--agents", "0"], "--agents"),
    ("demos", ["--generate", "1", "--agents", "65"], "--agents"),
    ("demos", ["--generate", "1", "--max-steps", "0"], "--max-steps"),
    ("demos", ["--generate", "1", "--episodes-per-planner", "-3"], "--episodes-per-planner"),
    ("demos", ["--generate", "1", "--map-count", "0"], "--map-count"),
    ("demos", ["--generate", "1", "--rotate-mb", "0"], "--rotate-mb"),
    ("demos", ["--generate", "1", "--threads", "0"], "--threads"),
    ("demos", ["--generate", "1", "--retries", "-1"], "--retries"),
    ("demos", ["--generate", "1", "--seed", "1.5"], "--seed"),
    ("explore", ["--seed", "-1"], "--seed"),
    ("explore", ["--generate", TOO_BIG], "--generate"),
    ("explore", ["--agents", "0"], "--agents"),
    ("explore", ["--max-steps", "-5"], "--max-steps"),
    ("explore", ["--recovery", "0"], "--recovery"),
    ("dagger", ["--generate", "1", "--seed", "-1"], "--seed"),
    ("dagger", ["--generate", "3", "--seed", str(2**64 - 2)], "--seed"),
    ("dagger", ["--generate", "1", "--agents", "0"], "--agents"),
    ("dagger", ["--generate", "1", "--every", "0"], "--every"),
    ("dagger", ["--generate", "1", "--max-take-overs", "0"], "--max-take-overs"),
    ("dagger", ["--generate", "1", "--first", "-1"], "--first"),
    ("dagger", ["--generate", "1", "--shard", "3/2"], "--shard"),
    ("figure", ["diversity", "--seed", TOO_BIG], "--seed"),
    ("figure", ["diversity", "--warmup", "-1"], "--warmup"),
    ("figure", ["diversity", "--scale", "0"], "--scale"),
    ("train", ["--seed", "-1"], "--seed"),
    ("train", ["--steps", "0"], "--steps"),
    ("train", ["--batch-size", "-8"], "--batch-size"),
    ("train", ["--chunk-files", "0"], "--chunk-files"),
    ("train", ["--holdout-every", "0"], "--holdout-every"),
    ("train", ["--threads", "0"], "--threads"),
]
REQUIRED = {
    "demos": ["--out", "{tmp}/out"],
    "explore": ["--compare", ""],
    "dagger": ["--method", "pcdp-gain", "--out", "{tmp}/out"],
    "figure": ["--out", "{tmp}/fig.png"],
    "train": ["--demos", "{tmp}", "--out", "{tmp}/model.safetensors"],
}


@pytest.mark.parametrize(("command", "argv", "option"), BAD, ids=[" ".join(b[1]) for b in BAD])
def test_an_out_of_range_integer_is_an_argparse_error(command, argv, option, tmp_path, capsys):
    main = importlib.import_module(f"pcdp.cli.{command}").main
    argv = [a.format(tmp=tmp_path) for a in REQUIRED[command]] + argv
    with pytest.raises(SystemExit) as e:
        main(argv)
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert f"pcdp-{command}: error:" in err and option in err
    assert "Traceback" not in err
    assert list(tmp_path.iterdir()) == []  # nothing written


def test_the_shared_type_names_the_range():
    import argparse

    from pcdp.cli import SEED, int_range

    assert SEED("0") == 0 and SEED(str(2**64 - 1)) == 2**64 - 1
    with pytest.raises(argparse.ArgumentTypeError, match=r"0\.\.=18446744073709551615, got -1"):
        SEED("-1")
    with pytest.raises(argparse.ArgumentTypeError, match="expected an integer, got '2.0'"):
        int_range(1, 3)("2.0")
