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


def _runtime_params(obj) -> list[str]:
    sig = inspect.signature(obj)
    return [p for p in sig.parameters if p not in ("self", "$self", "type", "$type", "args", "kwargs")]


def test_type_stubs_match_the_extension():
    """Every class, method and function of _core is in _core.pyi with the same parameters, and
    the stub names nothing the extension lacks."""
    import ast

    tree = _stub_tree()
    assert (Path(pcdp.__file__).parent / "py.typed").exists()
    stub_names = set()
    for node in tree.body:
        if isinstance(node, ast.FunctionDef):
            stub_names.add(node.name)
            params = [a.arg for a in node.args.args]
            assert params == _runtime_params(getattr(_core, node.name)), node.name
        elif isinstance(node, ast.ClassDef):
            stub_names.add(node.name)
            cls = getattr(_core, node.name)
            if issubclass(cls, BaseException):
                continue
            stub_members = set()
            for item in node.body:
                if not isinstance(item, ast.FunctionDef):
                    continue
                stub_members.add(item.name)
                params = [a.arg for a in item.args.args + item.args.kwonlyargs if a.arg != "self"]
                if item.name == "__init__":
                    assert params == _runtime_params(cls), node.name
                elif item.name != "__len__" and not any(
                    isinstance(d, ast.Name) and d.id == "property" for d in item.decorator_list
                ):
                    assert params == _runtime_params(getattr(cls, item.name)), f"{node.name}.{item.name}"
            runtime = {m for m in vars(cls) if not m.startswith("_")}
            assert stub_members - {"__init__", "__len__"} == runtime, node.name
        elif isinstance(node, ast.AnnAssign):
            stub_names.add(node.target.id)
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
