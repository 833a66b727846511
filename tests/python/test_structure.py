"""``scripts/check_structure.py`` (``make lint``, CI): it finds import circles in Rust crates and
in the Python package, files over 500 lines and missing short-function lints, and the
repository has none of them."""

import importlib.util
import subprocess
import sys
import textwrap
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

_spec = importlib.util.spec_from_file_location("check_structure", ROOT / "scripts/check_structure.py")
assert _spec is not None and _spec.loader is not None
check_structure = importlib.util.module_from_spec(_spec)
sys.modules["check_structure"] = check_structure
_spec.loader.exec_module(check_structure)

CARGO_OK = """
[workspace]
members = ["crates/*"]

[workspace.lints.clippy]
all = { level = "warn", priority = -1 }
too_many_lines = "warn"
"""

PYPROJECT_OK = """
[tool.ruff.lint]
select = ["E", "F", "PLR0915"]
"""


def _write(root: Path, files: dict[str, str]) -> list[Path]:
    for name, text in files.items():
        path = root / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(textwrap.dedent(text))
    return [Path(name) for name in files]


def _rust_crate(extra: dict[str, str]) -> dict[str, str]:
    """A crate `demo`: lib.rs declares a, b and the folder module c (c/mod.rs, c/d.rs)."""
    return {
        "crates/demo/Cargo.toml": '[package]\nname = "demo"\n',
        "crates/demo/src/lib.rs": "pub mod a;\npub mod b;\npub mod c;\npub use a::A;\n",
        "crates/demo/src/c/mod.rs": "mod d;\npub use d::D;\n",
        **extra,
    }


def test_a_rust_circle_is_found_through_use_super_and_paths_in_code(tmp_path):
    files = _write(
        tmp_path,
        _rust_crate(
            {
                "crates/demo/src/a.rs": "use crate::b::B;\npub struct A;\n",
                # b takes from the folder module's child through a path in code, d from a
                # through super:: (from c, then the crate root's a): a -> b -> c/d -> a.
                "crates/demo/src/b.rs": "pub struct B;\nfn f() { let _ = crate::c::d::D; }\n",
                "crates/demo/src/c/d.rs": "use super::super::a::A;\npub struct D;\n",
            }
        ),
    )
    assert check_structure.rust_circles(tmp_path, files) == [
        ["crates/demo/src/a.rs", "crates/demo/src/b.rs", "crates/demo/src/c/d.rs"]
    ]


def test_no_rust_circle_through_re_exports_tests_modules_comments_or_strings(tmp_path):
    files = _write(
        tmp_path,
        _rust_crate(
            {
                "crates/demo/src/a.rs": textwrap.dedent(
                    """
                    use crate::b::B;
                    // use crate::c::d::D;  (a comment)
                    pub struct A;
                    const S: &str = "crate::c::d::D";
                    #[cfg(test)]
                    mod tests {
                        use super::*;
                    }
                    """
                ),
                "crates/demo/src/b.rs": "pub struct B;\n",
                # c/mod.rs only re-exports d; d takes from the crate root's re-export of a.
                "crates/demo/src/c/d.rs": "use crate::A;\npub struct D;\n",
            }
        ),
    )
    assert check_structure.rust_circles(tmp_path, files) == []


def test_a_python_circle_is_found_through_relative_and_absolute_imports(tmp_path):
    files = _write(
        tmp_path,
        {
            "python/pcdp/__init__.py": "from pcdp.alpha import run\n",
            "python/pcdp/_core.pyi": "x: int\n",
            "python/pcdp/alpha.py": "from pcdp import _core\nfrom .beta import helper\n",
            "python/pcdp/beta.py": "from . import gamma\n",
            "python/pcdp/gamma.py": "import pcdp.alpha\n",
            "python/pcdp/typed.py": (
                "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from pcdp.delta import D\n"
            ),
            "python/pcdp/delta.py": "from pcdp.typed import T\n",
        },
    )
    assert check_structure.python_circles(tmp_path, files) == [
        ["python/pcdp/alpha.py", "python/pcdp/beta.py", "python/pcdp/gamma.py"]
    ]


def test_a_file_over_500_lines_is_found_and_one_of_500_is_not(tmp_path):
    files = _write(
        tmp_path,
        {
            "crates/demo/src/long.rs": "// line\n" * 501,
            "crates/demo/src/ok.rs": "// line\n" * 500,
            "python/pcdp/long.py": "x = 1\n" * 600,
            "docs/long.md": "text\n" * 900,
        },
    )
    assert check_structure.long_files(tmp_path, files) == [
        ("crates/demo/src/long.rs", 501),
        ("python/pcdp/long.py", 600),
    ]


def test_missing_short_function_lints_are_named(tmp_path):
    _write(tmp_path, {"Cargo.toml": CARGO_OK, "pyproject.toml": PYPROJECT_OK})
    assert check_structure.lint_settings(tmp_path) == []
    _write(
        tmp_path,
        {
            "Cargo.toml": CARGO_OK.replace('too_many_lines = "warn"', 'too_many_lines = "allow"'),
            "pyproject.toml": PYPROJECT_OK.replace(', "PLR0915"', ""),
        },
    )
    problems = check_structure.lint_settings(tmp_path)
    assert len(problems) == 2
    assert "too_many_lines" in problems[0] and "PLR0915" in problems[1]


def test_main_fails_on_a_tree_with_problems(tmp_path, capsys):
    _write(
        tmp_path,
        {
            "Cargo.toml": CARGO_OK,
            "pyproject.toml": PYPROJECT_OK,
            "python/pcdp/__init__.py": "",
            "python/pcdp/one.py": "from pcdp import two\n",
            "python/pcdp/two.py": "from pcdp import one\n" + "x = 1\n" * 500,
        },
    )
    subprocess.run(["git", "init", "-q"], cwd=tmp_path, check=True)
    subprocess.run(["git", "add", "."], cwd=tmp_path, check=True)
    assert check_structure.main([str(tmp_path)]) == 1
    out = capsys.readouterr().out
    assert "Python import circle between 2 files: python/pcdp/one.py, python/pcdp/two.py" in out
    assert "python/pcdp/two.py: 501 lines" in out


def test_the_repository_passes():
    assert check_structure.check(ROOT) == []
