"""The house rules of docs/ARCHITECTURE.md, checked on the source: one-way layers, no import
cycles (imports inside functions count), the viewer on dep_core's public API only, and a
public API whose every name resolves."""
from __future__ import annotations

import ast
import importlib
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: Bottom to top: a module may import its own layer and the ones before it.
LAYERS = ("core", "io", "correspondence", "batch", "evaluation", "cli")
#: Leaf modules every layer may import (no imports of their own from the package).
LEAVES = {"dep_core._version"}


def _modules(package: str) -> dict[str, Path]:
    out = {}
    for path in sorted((ROOT / package).rglob("*.py")):
        rel = path.relative_to(ROOT).with_suffix("")
        parts = list(rel.parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def _imports(name: str, path: Path) -> set[str]:
    """Every project module ``name`` imports, at any depth of its code (functions too)."""
    is_pkg = path.name == "__init__.py"
    base = name.split(".") if is_pkg else name.split(".")[:-1]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                anchor = base[:len(base) - node.level + 1]
                mod = ".".join(anchor + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            found.add(mod)
            # "from pkg import sub" imports the submodule sub when there is one
            found.update(f"{mod}.{a.name}" for a in node.names)
    return found


def _graph(packages=("dep_core", "app")) -> dict[str, set[str]]:
    mods = {}
    for p in packages:
        mods.update(_modules(p))
    graph = {}
    for name, path in mods.items():
        graph[name] = {m for m in _imports(name, path) if m in mods and m != name}
    return graph


def _layer(module: str) -> int | None:
    parts = module.split(".")
    if parts[0] != "dep_core" or len(parts) < 2:
        return None
    head = parts[1]
    return LAYERS.index(head) if head in LAYERS else None


def test_layers_import_only_downwards():
    bad = []
    for mod, deps in _graph(("dep_core",)).items():
        mine = _layer(mod)
        if mine is None:
            continue
        for dep in deps:
            if dep in LEAVES:
                continue
            theirs = _layer(dep)
            if dep == "dep_core" or theirs is None or theirs > mine:
                bad.append(f"{mod} imports {dep}")
    assert not bad, "upward imports:\n" + "\n".join(sorted(bad))


def test_no_import_cycles():
    graph = _graph()
    state: dict[str, int] = {}
    cycles = []

    def visit(node, stack):
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph[node]):
            # a package's __init__ importing its own submodules is not a cycle of the layers
            if state.get(nxt) == 1:
                cycles.append(stack[stack.index(nxt):] + [nxt])
            elif nxt not in state:
                visit(nxt, stack)
        stack.pop()
        state[node] = 2

    for node in sorted(graph):
        if node not in state:
            visit(node, [])
    assert not cycles, "import cycles:\n" + "\n".join(" -> ".join(c) for c in cycles)


def test_app_uses_only_the_public_api():
    import dep_core

    public = set(dep_core.__all__)
    bad = []
    for name, path in _modules("app").items():
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.ImportFrom) and node.module and \
                    node.module.startswith("dep_core"):
                if node.module != "dep_core":
                    bad.append(f"{name}: from {node.module} import ...")
                else:
                    bad += [f"{name}: dep_core.{a.name}" for a in node.names
                            if a.name not in public]
            elif isinstance(node, ast.Import):
                bad += [f"{name}: import {a.name}" for a in node.names
                        if a.name.startswith("dep_core.")]
            elif isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and \
                    node.value.id == "dep_core" and node.attr not in public:
                bad.append(f"{name}: dep_core.{node.attr}")
    assert not bad, "the viewer reaches below dep_core's public API:\n" + "\n".join(bad)


def test_every_public_name_resolves():
    import dep_core

    assert len(dep_core.__all__) == len(set(dep_core.__all__))
    missing = [n for n in dep_core.__all__ if getattr(dep_core, n, None) is None]
    assert not missing
    assert sorted(dir(dep_core)) == sorted(dep_core.__all__)
    with pytest.raises(AttributeError):
        dep_core.no_such_name  # noqa: B018


def test_public_names_come_from_their_layers():
    """Each public name is defined in the module the stub names (no re-export chains)."""
    import dep_core

    stub = ast.parse((ROOT / "dep_core" / "__init__.pyi").read_text())
    for node in stub.body:
        if isinstance(node, ast.ImportFrom):
            module = importlib.import_module(f"dep_core.{node.module}")
            for alias in node.names:
                assert getattr(dep_core, alias.asname or alias.name) is \
                    getattr(module, alias.name)


def test_importing_the_library_and_the_cli_loads_no_gui():
    """Nor numpy: `dep --help` and a usage error answer before any numerics are loaded."""
    code = ("import sys, dep_core, dep_core.cli; dep_core.cli.build_parser(); "
            "bad = [m for m in ('PySide6', 'pyvista', 'vtk', 'matplotlib', 'numba', 'igl', "
            "'numpy', 'scipy') if m in sys.modules]; print(','.join(bad))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=ROOT, check=True).stdout.strip()
    assert out == ""


def test_the_package_names_no_development_data_folder():
    """Nothing in dep_core (code, docstrings, examples) points at the development machine's data
    folder: ``dep evaluate`` reads ``--data`` or ``DEP_DATA_DIR`` (docs/SPEC.md §8.1)."""
    bad = []
    for path in sorted(p for p in (ROOT / "dep_core").rglob("*") if p.suffix in (".py", ".pyi")):
        text = path.read_text(encoding="utf-8")
        bad += [f"{path.relative_to(ROOT)}: {word}" for word in
                ("shared/data", "../shared", "/work/shared") if word in text]
    assert not bad, "\n".join(bad)
