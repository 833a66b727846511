"""The examples in the package's docstrings run and give what they show."""

import doctest
import importlib
import pkgutil

import pytest

import pcdp

MODULES = sorted(m.name for m in pkgutil.walk_packages(pcdp.__path__, "pcdp.") if m.name != "pcdp.__main__")


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0, f"{name}: {result.failed} of {result.attempted} examples failed"


def test_the_package_has_examples():
    attempted = 0
    for name in ("pcdp", "pcdp.checkpoint", "pcdp.training.optim", "pcdp.training.sources"):
        attempted += doctest.testmod(importlib.import_module(name)).attempted
    assert attempted >= 6
