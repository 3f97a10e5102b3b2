"""Markdown pages of ``docs/`` that ``index.md`` does not list go into one more toctree.

Sphinx warns about a page in no toctree, which fails a ``-W`` build: a new page (a results
page written by ``dep evaluate``, a new note) would break the site until someone edits
``index.md``. Instead, when the root page is read, every ``docs/**/*.md`` page its toctrees do
not name is appended to a last toctree, "More" (and said in the build's log). List a page in
``index.md`` to give it its place.
"""
from __future__ import annotations

import re
from pathlib import Path

from sphinx.application import Sphinx
from sphinx.util import logging

LOG = logging.getLogger(__name__)
GENERATED = ("_", "auto_examples", "api")   # folders whose pages are not written by hand
ENTRY = re.compile(r"^\s*([\w./-]+)\s*$", re.MULTILINE)


def unlisted(srcdir: Path, root_text: str, root_doc: str) -> list[str]:
    """The docnames of the Markdown pages under ``srcdir`` that ``root_text`` does not name."""
    listed = set(ENTRY.findall(root_text))
    pages = []
    for path in sorted(srcdir.rglob("*.md")):
        rel = path.relative_to(srcdir).with_suffix("")
        if rel.parts[0].startswith(GENERATED) or rel.as_posix() == root_doc:
            continue
        pages.append(rel.as_posix())
    return [page for page in pages if page not in listed]


def _on_source_read(app: Sphinx, docname: str, source: list[str]) -> None:
    if docname != app.config.root_doc:
        return
    extra = unlisted(Path(app.srcdir), source[0], docname)
    if extra:
        LOG.info("pages not listed in %s.md, added under 'More': %s", docname, ", ".join(extra))
        source[0] += "\n```{toctree}\n:hidden:\n:caption: More\n\n" + "\n".join(extra) + "\n```\n"


def _reread_root(app: Sphinx, env, added: set[str], changed: set[str], removed: set[str]):
    # a page added or removed changes the root page's last toctree, even in an incremental build
    return [app.config.root_doc] if added or removed else []


def setup(app: Sphinx) -> dict:
    app.connect("source-read", _on_source_read)
    app.connect("env-get-outdated", _reread_root)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
