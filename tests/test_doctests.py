"""The examples in dep_core's docstrings run and give what they show."""
from __future__ import annotations

import doctest
import importlib
import pkgutil

import pytest

import dep_core

MODULES = sorted(m.name for m in pkgutil.iter_modules(dep_core.__path__)
                 if m.name not in ("__main__", "cli"))


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # examples that write files write here
    monkeypatch.setenv("DEP_CACHE_DIR", str(tmp_path / "cache"))
    module = importlib.import_module(f"dep_core.{name}")
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0
