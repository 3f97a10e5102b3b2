"""The examples in the docstrings of every module (dep_core with its subpackages, and app/)
run and give what they show."""
from __future__ import annotations

import doctest
import importlib
import pkgutil

import pytest

import app
import dep_core

#: Modules that run a program when imported.
ENTRY_POINTS = {"dep_core.__main__"}


def _modules(package) -> list[str]:
    names = [package.__name__]
    names += [m.name for m in pkgutil.walk_packages(package.__path__, f"{package.__name__}.")]
    return sorted(n for n in names if n not in ENTRY_POINTS)


MODULES = _modules(dep_core) + _modules(app)


def test_every_subpackage_is_walked():
    assert {"dep_core.core.dep", "dep_core.io.meshes", "dep_core.correspondence.fmaps",
            "dep_core.batch.run", "app.window"} <= set(MODULES)


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # examples that write files write here
    monkeypatch.setenv("DEP_CACHE_DIR", str(tmp_path / "cache"))
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0
