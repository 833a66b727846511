"""Every public item of the Python package and of pcdp._core has a docstring; the version is the
crate's; the modules' examples (doctests) and the README's Python example run."""

import doctest
import importlib
import inspect
import pkgutil
import re
from pathlib import Path

import pytest

import pcdp
from pcdp import _core

README = Path(__file__).resolve().parents[2] / "README.md"


def public_modules() -> list[str]:
    names = {"pcdp", "pcdp._core"}
    names |= {m.name for m in pkgutil.walk_packages(pcdp.__path__, prefix="pcdp.")}
    return sorted(n for n in names if n == "pcdp._core" or not n.rsplit(".", 1)[-1].startswith("_"))


def undocumented(module_name: str) -> list[str]:
    mod = importlib.import_module(module_name)
    missing = [] if (mod.__doc__ or "").strip() else [module_name]
    for attr, obj in vars(mod).items():
        if attr.startswith("_") or not (inspect.isclass(obj) or inspect.isroutine(obj)):
            continue
        if getattr(obj, "__module__", None) != module_name:
            continue  # imported from elsewhere
        if not inspect.getdoc(obj):
            missing.append(f"{module_name}.{attr}")
        if inspect.isclass(obj):
            for name, member in vars(obj).items():
                if name.startswith("_"):
                    continue
                target = member.__func__ if isinstance(member, staticmethod | classmethod) else member
                if callable(target) or isinstance(target, property) or inspect.isdatadescriptor(target):
                    if not (getattr(target, "__doc__", None) or "").strip():
                        missing.append(f"{module_name}.{attr}.{name}")
    return missing


def test_the_walk_sees_the_whole_package():
    mods = public_modules()
    assert {"pcdp.env", "pcdp.model.denoiser", "pcdp._core", "pcdp.methods"} <= set(mods)


@pytest.mark.parametrize("module_name", public_modules())
def test_every_public_item_has_a_docstring(module_name):
    assert undocumented(module_name) == []


def test_version_is_the_crate_version():
    assert re.fullmatch(r"\d+\.\d+\.\d+.*", pcdp.__version__)
    assert pcdp.__version__ == _core.__version__


@pytest.mark.parametrize("module_name", [m for m in public_modules() if m != "pcdp._core"])
def test_module_examples_run(module_name):
    mod = importlib.import_module(module_name)
    result = doctest.testmod(mod, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0


def test_readme_python_example_runs():
    text = README.read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert blocks, "README.md has a ```python example"
    for block in blocks:
        parser = doctest.DocTestParser()
        test = parser.get_doctest(block, {}, "README.md", str(README), 0)
        runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
        runner.run(test)
        assert runner.failures == 0 and runner.tries > 0


def _stub_tree():
    import ast

    return ast.parse((Path(pcdp.__file__).parent / "_core.pyi").read_text())


_SKIPPED = ("self", "$self", "type", "$type", "args", "kwargs")


def _runtime_params(obj) -> list[str]:
    sig = inspect.signature(obj)
    return [p for p in sig.parameters if p not in _SKIPPED]


def _stub_params(args) -> list[tuple[str, str, object]]:
    """(name, kind, default) of a stub's parameters but ``self``: kind ``positional`` or
    ``keyword``; default ``inspect.Parameter.empty``, the literal, or ``...`` for an expression."""
    import ast

    out = []
    positional = args.posonlyargs + args.args
    defaults = [inspect.Parameter.empty] * (len(positional) - len(args.defaults)) + list(args.defaults)
    pairs = list(zip(positional, defaults, strict=True))
    keyword = zip(args.kwonlyargs, args.kw_defaults, strict=True)
    pairs += [(a, inspect.Parameter.empty if d is None else d) for a, d in keyword]
    for i, (arg, default) in enumerate(pairs):
        if arg.arg == "self":
            continue
        kind = "keyword" if i >= len(positional) else "positional"
        if default is not inspect.Parameter.empty:
            try:
                default = ast.literal_eval(default)
            except ValueError:
                default = ...
        out.append((arg.arg, kind, default))
    return out


def _runtime_signature(obj) -> list[tuple[str, str, object]]:
    out = []
    for p in inspect.signature(obj).parameters.values():
        if p.name in _SKIPPED or p.kind in (p.VAR_POSITIONAL, p.VAR_KEYWORD):
            continue
        kind = "keyword" if p.kind is p.KEYWORD_ONLY else "positional"
        out.append((p.name, kind, p.default))
    return out


def _assert_same_signature(stub_args, obj, what: str) -> None:
    """The stub's parameters are the extension's: the same names in order, keyword-only where
    the extension's are, a default exactly where it has one, and the same default where both are
    literals (the extension shows a default computed in Rust as ``...``)."""
    stub, runtime = _stub_params(stub_args), _runtime_signature(obj)
    assert [(n, k) for n, k, _ in stub] == [(n, k) for n, k, _ in runtime], what
    for (name, _, mine), (_, _, theirs) in zip(stub, runtime, strict=True):
        assert (mine is inspect.Parameter.empty) == (theirs is inspect.Parameter.empty), f"{what}({name})"
        if mine is not inspect.Parameter.empty and mine is not ... and theirs is not ...:
            assert mine == theirs, f"{what}({name}): stub {mine!r}, extension {theirs!r}"


def _decorators(node) -> set[str]:
    import ast

    return {d.id for d in node.decorator_list if isinstance(d, ast.Name)}


#: Types the stub may give a module constant, by the annotation's outer name.
_CONSTANT_TYPES = {"float": float, "int": int, "str": str, "list": list}


def test_type_stubs_match_the_extension():
    """Every class, method and function of _core is in _core.pyi with the same parameters
    (names, order, keyword-only, defaults), static methods and properties as such, exceptions
    with the same base, constants with their type; and the stub names nothing the extension lacks."""
    import ast

    tree = _stub_tree()
    assert (Path(pcdp.__file__).parent / "py.typed").exists()
    stub_names = set()
    for node in tree.body:
        if isinstance(node, ast.FunctionDef):
            stub_names.add(node.name)
            _assert_same_signature(node.args, getattr(_core, node.name), node.name)
        elif isinstance(node, ast.ClassDef):
            stub_names.add(node.name)
            cls = getattr(_core, node.name)
            if issubclass(cls, BaseException):
                assert [ast.unparse(b) for b in node.bases] == [b.__name__ for b in cls.__bases__], node.name
                continue
            stub_members = set()
            for item in node.body:
                if not isinstance(item, ast.FunctionDef):
                    continue
                stub_members.add(item.name)
                what = f"{node.name}.{item.name}"
                if item.name == "__init__":
                    _assert_same_signature(item.args, cls, node.name)
                elif item.name in ("__len__", "__enter__", "__exit__"):
                    assert hasattr(cls, item.name), what
                elif "property" in _decorators(item):
                    assert inspect.isdatadescriptor(vars(cls)[item.name]), f"{what} is no property"
                else:
                    member = vars(cls)[item.name]
                    assert isinstance(member, staticmethod) == ("staticmethod" in _decorators(item)), what
                    _assert_same_signature(item.args, getattr(cls, item.name), what)
            runtime = {m for m in vars(cls) if not m.startswith("_")}
            assert stub_members - {"__init__", "__len__", "__enter__", "__exit__"} == runtime, node.name
        elif isinstance(node, ast.AnnAssign):
            stub_names.add(node.target.id)
            outer = node.annotation.value if isinstance(node.annotation, ast.Subscript) else node.annotation
            if hasattr(_core, node.target.id) and ast.unparse(outer) in _CONSTANT_TYPES:
                value = getattr(_core, node.target.id)
                assert type(value) is _CONSTANT_TYPES[ast.unparse(outer)], (node.target.id, value)
    runtime = {n for n in vars(_core) if not n.startswith("_")}
    assert runtime <= stub_names, runtime - stub_names
    assert {n for n in stub_names if n not in ("Observation", "Metrics")} <= runtime | {"__version__"}


@pytest.mark.parametrize(
    ("alias", "names"),
    [("PlannerName", "PLANNER_NAMES"), ("SelectorName", "SELECTOR_NAMES"), ("ScoreName", "SCORE_NAMES")],
)
def test_stub_name_literals_match_the_extension(alias, names):
    """The stubs' ``Literal`` of planner, selector and score names (a misspelt name is a type
    error) holds exactly the extension's list, in its order, and types that list."""
    import ast

    tree = _stub_tree()
    aliases = {
        n.targets[0].id: n.value
        for n in tree.body
        if isinstance(n, ast.Assign) and isinstance(n.targets[0], ast.Name)
    }
    value = aliases[alias]
    assert isinstance(value, ast.Subscript) and ast.unparse(value.value) == "Literal", alias
    elements = value.slice.elts if isinstance(value.slice, ast.Tuple) else [value.slice]
    assert [ast.literal_eval(e) for e in elements] == getattr(_core, names)
    annotations = {n.target.id: ast.unparse(n.annotation) for n in tree.body if isinstance(n, ast.AnnAssign)}
    assert annotations[names] == f"list[{alias}]"
