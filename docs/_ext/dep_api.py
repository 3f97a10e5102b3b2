"""The API reference, generated from the one table of public names, ``dep_core/__init__.pyi``.

At ``builder-inited`` it writes ``api/index.rst`` and one page per group of the table (a group
is a block of imports under a ``# comment`` line), each name documented by its public name
(``dep_core.load_mesh``), so that moving or renaming an internal module changes nothing here.
At ``env-check-consistency`` it checks that every name of ``dep_core.__all__`` (what the
package really exports) has an entry, and warns naming each missing one: with ``-W`` the build
fails.
"""
from __future__ import annotations

import importlib
import inspect
import re
from dataclasses import dataclass, field
from pathlib import Path

from sphinx.application import Sphinx
from sphinx.pycode import ModuleAnalyzer
from sphinx.util import logging

LOG = logging.getLogger(__name__)
PACKAGE = "dep_core"
IMPORT = re.compile(r"^from\s+(\.[\w.]*)\s+import\s+(\w+)\s+as\s+(\w+)\s*$")
STOP_WORDS = {"a", "and", "for", "in", "its", "of", "the"}   # left out of page names
HEADER = "Package"          # names above the first group comment (the version)


@dataclass
class Group:
    title: str
    names: list[tuple[str, str]] = field(default_factory=list)  # (public name, source module)

    @property
    def slug(self) -> str:
        words = re.sub(r"[^a-z0-9]+", " ", self.title.lower()).split()
        return "_".join(w for w in words if w not in STOP_WORDS)


def parse_stub(text: str) -> list[Group]:
    """The groups of ``__init__.pyi``: a one-line comment right above a block of imports names
    it (the file's longer opening comment does not)."""
    groups = [Group(HEADER)]
    title, previous_blank = None, True
    for line in text.splitlines():
        stripped = line.strip()
        if stripped.startswith("#"):
            # a second comment line makes the block prose, not a title
            title = stripped.lstrip("#").strip() if previous_blank else None
        elif not stripped:
            title = None
        else:
            match = IMPORT.match(stripped)
            if match and title:
                groups.append(Group(title))
            title = None
            if match:
                module, _, alias = match.groups()
                groups[-1].names.append((alias, PACKAGE + module.rstrip(".")))
        previous_blank = not stripped
    return [g for g in groups if g.names]


def _directive(name: str) -> str:
    obj = getattr(importlib.import_module(PACKAGE), name)
    if inspect.isclass(obj):
        return "autoexception" if issubclass(obj, BaseException) else "autoclass"
    if inspect.isfunction(obj) or inspect.isbuiltin(obj):
        return "autofunction"
    return "autodata"


def _attribute_doc(module: str, name: str) -> str:
    """The ``#:`` comment or string after a constant in the module that defines it."""
    try:
        docs = ModuleAnalyzer.for_module(module).find_attr_docs()
    except Exception:  # noqa: BLE001 (no source: no comment to show)
        return ""
    return "\n".join(docs.get(("", name), [])).strip()


def _entry(name: str, module: str) -> str:
    directive = _directive(name)
    lines = [f".. {directive}:: {PACKAGE}.{name}"]
    if directive == "autodata":
        lines.append("   :no-value:" if name.startswith("__") else "   :annotation:")
        doc = _attribute_doc(module, name)
        if not doc:
            LOG.warning("public constant %s.%s has no doc comment (a '#:' line above it in %s)",
                        PACKAGE, name, module, type="dep_api", subtype="undocumented")
        value = repr(getattr(importlib.import_module(PACKAGE), name))
        lines.append("")
        if doc:
            lines.extend("   " + line for line in doc.splitlines())
            lines.append("")
        lines.append(f"   Value: ``{value}``")
    return "\n".join(lines) + "\n"


def _page(group: Group) -> str:
    title = group.title[0].upper() + group.title[1:]
    out = [title, "=" * len(title), "", f".. currentmodule:: {PACKAGE}", "",
           ".. autosummary::", ""]
    out += [f"   {name}" for name, _ in group.names]
    out.append("")
    out += [_entry(name, module) for name, module in group.names]
    return "\n".join(out)


def _index(groups: list[Group]) -> str:
    intro = (f"Every public name of ``{PACKAGE}`` (the table ``{PACKAGE}/__init__.pyi``), by "
             f"group. Import them from the package itself: ``from {PACKAGE} import load_mesh``.")
    out = ["API reference", "=============", "", intro, "",
           f".. automodule:: {PACKAGE}", "   :no-members:", "",
           ".. toctree::", "   :maxdepth: 1", ""]
    out += [f"   {g.slug}" for g in groups]
    return "\n".join(out) + "\n"


def _write_if_changed(path: Path, text: str) -> None:
    # an unchanged page keeps its time stamp, so an incremental build does not redo it
    if not path.exists() or path.read_text(encoding="utf-8") != text:
        path.write_text(text, encoding="utf-8")


def generate(app: Sphinx) -> None:
    stub = Path(importlib.import_module(PACKAGE).__file__).with_suffix(".pyi")
    groups = parse_stub(stub.read_text(encoding="utf-8"))
    out = Path(app.srcdir) / "api"
    out.mkdir(exist_ok=True)
    pages = {"index.rst": _index(groups)} | {f"{g.slug}.rst": _page(g) for g in groups}
    for stale in {p.name for p in out.glob("*.rst")} - set(pages):
        (out / stale).unlink()          # a group renamed or gone: its old page would be orphan
    for name, text in pages.items():
        _write_if_changed(out / name, text)


def missing_names(documented: set[str], public: list[str]) -> list[str]:
    """The public names without an entry among ``documented`` (full names, ``dep_core.X``)."""
    return sorted(name for name in public if f"{PACKAGE}.{name}" not in documented)


def check_complete(app: Sphinx, env) -> None:
    documented = set(env.get_domain("py").objects)
    for name in missing_names(documented, importlib.import_module(PACKAGE).__all__):
        LOG.warning("public name %s.%s is missing from the API reference "
                    "(add it to %s/__init__.pyi under a group comment)",
                    PACKAGE, name, PACKAGE, type="dep_api", subtype="missing")


def setup(app: Sphinx) -> dict:
    app.connect("builder-inited", generate)
    app.connect("env-check-consistency", check_complete)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
