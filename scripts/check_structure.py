#!/usr/bin/env python3
"""The structure check of `make lint` and CI (issue 39): fails, naming what it found, on

- an import circle between the files of one Rust crate (edges from `use crate::…`,
  `use super::…`, `use self::…` and such paths in code, resolved through the `mod` tree to
  the file of the module that holds the item) or of the Python package `python/pcdp` (edges from
  `import` and `from … import`, relative ones included);
- a tracked `.rs` or `.py` file of more than 500 lines;
- the lints that keep functions short missing from the configuration: clippy's
  `too_many_lines` in the workspace `Cargo.toml`, ruff's `PLR0915` in `pyproject.toml`.

Only files tracked by git count (what a clean clone holds). No file is exempt today: the tree
holds no generated or vendored `.rs` or `.py` file (`EXEMPT` names any that may come, with the
reason). Re-exports (`pub use`, any visibility) are no edge: a module that only gathers its
children's items for its users depends on nothing they use. Python imports under
`if TYPE_CHECKING:` are no edge either (they never run).

Plain Python 3.11, standard library only: `python3 scripts/check_structure.py [REPO]`.
"""

from __future__ import annotations

import ast
import re
import subprocess
import sys
import tomllib
from collections.abc import Iterable
from pathlib import Path

#: Most lines of one source file.
MAX_LINES = 500

#: Tracked files the line limit skips, with the reason (generated or vendored code only).
EXEMPT: dict[str, str] = {}

#: The Python package whose modules are checked for circles.
PYTHON_PACKAGE = Path("python/pcdp")

Graph = dict[str, set[str]]


def tracked_files(root: Path) -> list[Path]:
    """The files git tracks under `root`, relative to it."""
    out = subprocess.run(
        ["git", "ls-files", "-z"], cwd=root, check=True, capture_output=True, text=True
    ).stdout
    return [Path(p) for p in out.split("\0") if p]


# ---------------------------------------------------------------------------------------------
# Circles


def circles(graph: Graph) -> list[list[str]]:
    """The strongly connected components of more than one file (each one or more circles),
    each sorted, in sorted order (Tarjan's algorithm, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    on_stack: set[str] = set()
    stack: list[str] = []
    found: list[list[str]] = []
    counter = 0
    nodes = sorted(set(graph) | {t for ts in graph.values() for t in ts})
    for start in nodes:
        if start in index:
            continue
        work = [(start, iter(sorted(graph.get(start, ()))))]
        index[start] = low[start] = counter
        counter += 1
        stack.append(start)
        on_stack.add(start)
        while work:
            node, children = work[-1]
            child = next(children, None)
            if child is not None:
                if child not in index:
                    index[child] = low[child] = counter
                    counter += 1
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(sorted(graph.get(child, ())))))
                elif child in on_stack:
                    low[node] = min(low[node], index[child])
                continue
            work.pop()
            if work:
                parent = work[-1][0]
                low[parent] = min(low[parent], low[node])
            if low[node] == index[node]:
                component = []
                while True:
                    member = stack.pop()
                    on_stack.discard(member)
                    component.append(member)
                    if member == node:
                        break
                if len(component) > 1:
                    found.append(sorted(component))
    return sorted(found)


def _add_edge(graph: Graph, source: str, target: str | None) -> None:
    graph.setdefault(source, set())
    if target is not None and target != source:
        graph[source].add(target)


# ---------------------------------------------------------------------------------------------
# Rust

_RUST_TOKENS = re.compile(
    r"//[^\n]*"  # line comment
    r"|/\*.*?\*/"  # block comment (not nested; the workspace nests none)
    r'|b?r(?P<hashes>#*)".*?"(?P=hashes)'  # raw string
    r'|b?"(?:\\.|[^"\\])*"'  # string
    r"|b?'(?:\\.|[^'\\])'",  # char literal (a lifetime has no closing quote)
    re.S,
)
_USE = re.compile(r"\b(pub(?:\s*\([^)]*\))?\s+)?use\s+([^;]+);")
_INLINE_MOD = re.compile(r"\bmod\s+(\w+)\s*\{")
_MOD_DECL = re.compile(r"\bmod\s+(\w+)\s*;")
_PATH = re.compile(r"(?<![\w:])((?:crate|super|self)(?:::\w+)+)")


def strip_rust(text: str) -> str:
    """`text` with its comments, strings and char literals blanked (newlines kept)."""

    def blank(m: re.Match[str]) -> str:
        return re.sub(r"[^\n]", " ", m.group(0))

    return _RUST_TOKENS.sub(blank, text)


def _use_paths(tree: str) -> list[list[str]]:
    """The paths of a `use` tree, aliases dropped (`a::{b, c::d as e}` gives `a::b` and
    `a::c::d`)."""
    tree = re.sub(r"\s*(::|\{|\}|,)\s*", r"\1", " ".join(tree.split()))
    if "{" not in tree:
        path = re.sub(r" as \w+$", "", tree)
        return [[s for s in path.split("::") if s]] if path else []
    head, _, rest = tree.partition("{")
    inner = rest[: rest.rfind("}")]
    parts, depth, cur = [], 0, ""
    for ch in inner:
        if ch == "," and depth == 0:
            parts.append(cur)
            cur = ""
            continue
        depth += ch == "{"
        depth -= ch == "}"
        cur += ch
    parts.append(cur)
    prefix = [s for s in head.split("::") if s]
    return [prefix + [s for s in sub if s != "self"] for part in parts for sub in _use_paths(part)]


class RustCrate:
    """One crate root's module tree: module path -> file, and each file's module path."""

    def __init__(self, root_file: Path, files: set[Path]) -> None:
        self.modules: dict[tuple[str, ...], Path] = {}
        self.module_of: dict[Path, tuple[str, ...]] = {}
        self._walk(root_file, (), root_file.parent, files)

    def _walk(self, file: Path, path: tuple[str, ...], child_dir: Path, files: set[Path]) -> None:
        if file in self.module_of or file not in files:
            return
        self.modules[path] = file
        self.module_of[file] = path
        text = strip_rust(file.read_text(encoding="utf-8"))
        for name in _MOD_DECL.findall(text):
            for candidate in (child_dir / f"{name}.rs", child_dir / name / "mod.rs"):
                if candidate in files:
                    self._walk(
                        candidate,
                        (*path, name),
                        candidate.parent / name if candidate.name != "mod.rs" else candidate.parent,
                        files,
                    )
                    break

    def resolve(self, base: tuple[str, ...], segments: list[str]) -> Path | None:
        """The file of the module that holds the item `segments` names, seen from module
        `base` (`crate`, `super` and `self` resolved); `None` if it is outside the crate."""
        segs = [s for s in segments if s]
        if not segs or segs[0] not in ("crate", "super", "self"):
            return None
        path: list[str] = []
        if segs[0] == "crate":
            segs = segs[1:]
        else:
            path = list(base)
            while segs and segs[0] in ("super", "self"):
                if segs.pop(0) == "super" and path:
                    path.pop()
        path += [s for s in segs if s != "*"]
        for cut in range(len(path), -1, -1):
            if tuple(path[:cut]) in self.modules:
                return self.modules[tuple(path[:cut])]
        return None


def _inline_modules(text: str) -> list[tuple[int, int, str]]:
    """The spans `(start, end, name)` of the inline modules of stripped `text`."""
    spans = []
    for m in _INLINE_MOD.finditer(text):
        depth, i = 1, m.end()
        while i < len(text) and depth:
            depth += {"{": 1, "}": -1}.get(text[i], 0)
            i += 1
        spans.append((m.start(), i, m.group(1)))
    return spans


def rust_file_graph(crate: RustCrate) -> Graph:
    """file -> the files of the crate it takes items from."""
    graph: Graph = {}
    for file, module in crate.module_of.items():
        text = strip_rust(file.read_text(encoding="utf-8"))
        inline = _inline_modules(text)

        def base_at(
            pos: int, module: tuple[str, ...] = module, inline: list[tuple[int, int, str]] = inline
        ) -> tuple[str, ...]:
            """The module at byte `pos`: the file's, inside the inline modules around `pos`."""
            return (*module, *(n for (s, e, n) in inline if s <= pos < e))

        src = str(file)
        for m in _USE.finditer(text):
            if m.group(1):  # a re-export
                continue
            for segments in _use_paths(m.group(2)):
                _add_edge(graph, src, _str(crate.resolve(base_at(m.start()), segments)))
        code = _USE.sub(lambda m: " " * len(m.group(0)), text)
        for m in _PATH.finditer(code):
            _add_edge(graph, src, _str(crate.resolve(base_at(m.start()), m.group(1).split("::"))))
    return graph


def _str(p: Path | None) -> str | None:
    return None if p is None else str(p)


def rust_roots(files: Iterable[Path]) -> list[Path]:
    """The crate roots among `files`: `src/lib.rs`, `src/main.rs`, `src/bin/*.rs` and the files
    directly in `tests/`, `benches/` and `examples/` of a folder with a `Cargo.toml`."""
    files = set(files)
    roots = []
    for f in sorted(files):
        if f.suffix != ".rs":
            continue
        parent = f.parent
        if parent.name == "src" and f.name in ("lib.rs", "main.rs"):
            crate_dir = parent.parent
        elif parent.name == "bin" and parent.parent.name == "src":
            crate_dir = parent.parent.parent
        elif parent.name in ("tests", "benches", "examples", "fuzz_targets"):
            crate_dir = parent.parent
        else:
            continue
        if crate_dir / "Cargo.toml" in files:
            roots.append(f)
    return roots


def rust_circles(root: Path, files: Iterable[Path]) -> list[list[str]]:
    """The import circles between the files of each Rust crate among `files` (paths relative
    to `root`), as lists of paths relative to `root`."""
    every = {root / f for f in files}
    sources = {f for f in every if f.suffix == ".rs"}
    graph: Graph = {}
    for crate_root in rust_roots(every):
        for src, targets in rust_file_graph(RustCrate(crate_root, sources)).items():
            graph.setdefault(src, set()).update(targets)
    return [[str(Path(p).relative_to(root)) for p in c] for c in circles(graph)]


# ---------------------------------------------------------------------------------------------
# Python


def _type_checking_lines(tree: ast.Module) -> set[int]:
    lines: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If):
            test = node.test
            name = test.id if isinstance(test, ast.Name) else getattr(test, "attr", None)
            if name == "TYPE_CHECKING":
                for child in node.body:
                    for sub in ast.walk(child):
                        if hasattr(sub, "lineno"):
                            lines.add(sub.lineno)
    return lines


def python_circles(root: Path, files: Iterable[Path], package: Path = PYTHON_PACKAGE) -> list[list[str]]:
    """The import circles between the modules of the package `package` (a folder relative to
    `root`) among `files`, as lists of paths relative to `root`."""
    files = list(files)
    pkg_files = sorted(f for f in files if f.suffix == ".py" and package in (f, *f.parents))
    # Compiled modules (their stubs stand for them) import nothing of the package.
    stubs = {
        ".".join(f.relative_to(package.parent).with_suffix("").parts)
        for f in files
        if f.suffix == ".pyi" and package in f.parents
    }
    name_of: dict[Path, str] = {}
    file_of: dict[str, Path] = {}
    for f in pkg_files:
        parts = list(f.relative_to(package.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        name = ".".join(parts)
        name_of[f] = name
        file_of[name] = f

    def target(module: str) -> str | None:
        while module:
            if module in file_of:
                return str(file_of[module])
            module = module.rpartition(".")[0]
        return None

    graph: Graph = {}
    for f in pkg_files:
        tree = ast.parse((root / f).read_text(encoding="utf-8"), str(f))
        skip = _type_checking_lines(tree)
        me = name_of[f]
        here = me if f.name == "__init__.py" else me.rpartition(".")[0]
        src = str(f)
        graph.setdefault(src, set())
        for node in ast.walk(tree):
            if getattr(node, "lineno", None) in skip:
                continue
            if isinstance(node, ast.Import):
                for alias in node.names:
                    if alias.name not in stubs:
                        _add_edge(graph, src, target(alias.name))
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = here.split(".")
                    base = base[: len(base) - (node.level - 1)] if node.level > 1 else base
                    module = ".".join(base + ([node.module] if node.module else []))
                else:
                    module = node.module or ""
                for alias in node.names:
                    full = f"{module}.{alias.name}"
                    if full in stubs:
                        continue
                    _add_edge(graph, src, target(full) if full in file_of else target(module))
    return circles(graph)


# ---------------------------------------------------------------------------------------------
# Sizes and lint settings


def long_files(root: Path, files: Iterable[Path], limit: int = MAX_LINES) -> list[tuple[str, int]]:
    """The `.rs` and `.py` files among `files` of more than `limit` lines (not `EXEMPT`), with
    their line counts."""
    out = []
    for f in sorted(files):
        if f.suffix not in (".rs", ".py") or str(f) in EXEMPT:
            continue
        path = root / f
        if not path.is_file():
            continue
        n = len(path.read_text(encoding="utf-8", errors="replace").splitlines())
        if n > limit:
            out.append((str(f), n))
    return out


def _covers(codes: Iterable[str], code: str) -> bool:
    return any(code.startswith(c) for c in codes if c) or "ALL" in codes


def lint_settings(root: Path) -> list[str]:
    """What is missing of the short-function lints: clippy's `too_many_lines` (on in the
    workspace `Cargo.toml`) and ruff's `PLR0915` (selected in `pyproject.toml`, not ignored)."""
    problems = []
    cargo = tomllib.loads((root / "Cargo.toml").read_text(encoding="utf-8"))
    clippy = cargo.get("workspace", {}).get("lints", {}).get("clippy", {})
    level = clippy.get("too_many_lines")
    level = level.get("level") if isinstance(level, dict) else level
    if level not in ("warn", "deny", "forbid"):
        problems.append("Cargo.toml: [workspace.lints.clippy] does not turn too_many_lines on")
    py = tomllib.loads((root / "pyproject.toml").read_text(encoding="utf-8"))
    ruff = py.get("tool", {}).get("ruff", {})
    lint = ruff.get("lint", {})
    select = lint.get("select", ruff.get("select", [])) + lint.get("extend-select", [])
    ignore = lint.get("ignore", ruff.get("ignore", []))
    if not _covers(select, "PLR0915") or any("PLR0915".startswith(c) for c in ignore):
        problems.append("pyproject.toml: ruff does not select PLR0915 (too many statements)")
    return problems


# ---------------------------------------------------------------------------------------------


def check(root: Path, files: list[Path] | None = None) -> list[str]:
    """Every problem of the tree at `root` (its tracked files, or `files`), one line each."""
    files = tracked_files(root) if files is None else files
    problems = []
    for kind, found in (("Rust", rust_circles(root, files)), ("Python", python_circles(root, files))):
        for c in found:
            problems.append(f"{kind} import circle between {len(c)} files: {', '.join(c)}")
    for f, n in long_files(root, files):
        problems.append(f"{f}: {n} lines, more than {MAX_LINES}; split it by concept")
    problems += lint_settings(root)
    return problems


def main(argv: list[str] | None = None) -> int:
    """Checks the repository (the first argument, else the one this script is in); prints the
    problems and returns 1 if there are any."""
    argv = sys.argv[1:] if argv is None else argv
    root = Path(argv[0]) if argv else Path(__file__).resolve().parents[1]
    problems = check(root)
    for p in problems:
        print(p)
    if problems:
        print(f"structure check: {len(problems)} problem(s)", file=sys.stderr)
        return 1
    print("structure check: no import circle, no file over 500 lines, the lints configured")
    return 0


if __name__ == "__main__":
    sys.exit(main())
