"""Every docstring example in lfmujoco and lfmujoco.controllers runs, so none can drift."""

import doctest
import importlib
import pkgutil

import pytest

import lfmujoco
import lfmujoco.controllers


def _modules():
    for pkg in (lfmujoco, lfmujoco.controllers):
        yield pkg.__name__
        for info in pkgutil.iter_modules(pkg.__path__, pkg.__name__ + "."):
            if not info.name.rsplit(".", 1)[-1].startswith("_"):
                yield info.name


@pytest.mark.parametrize("name", sorted(set(_modules())))
def test_docstring_examples(name):
    module = importlib.import_module(name)
    failures, _ = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert failures == 0, f"{failures} docstring example(s) failed in {name}"
