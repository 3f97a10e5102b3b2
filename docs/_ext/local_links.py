"""A check of the built site's links to its own pages, without the network.

Sphinx's ``linkcheck`` builder fetches every web link; this checks only the local ones, after
an HTML build (``build-finished``): every relative ``href``/``src`` must name a file of the
site, and its ``#anchor`` an ``id`` in that page. Each broken link is a warning naming the page
and the link, so ``-W`` fails the build.
"""
from __future__ import annotations

from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote, urlsplit

from sphinx.application import Sphinx
from sphinx.util import logging

LOG = logging.getLogger(__name__)
SKIP = {"_static", "_sources"}      # the theme's templates, copied as they are; page sources
LINK_ATTRS = {"a": "href", "link": "href", "img": "src", "script": "src", "iframe": "src"}


class _Page(HTMLParser):
    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.ids: set[str] = set()
        self.links: list[str] = []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        values = dict(attrs)
        for key in ("id", "name"):
            if values.get(key):
                self.ids.add(values[key])
        target = values.get(LINK_ATTRS.get(tag, ""))
        if target:
            self.links.append(target)


def _parse(path: Path) -> _Page:
    page = _Page()
    page.feed(path.read_text(encoding="utf-8", errors="replace"))
    return page


def broken_links(outdir: Path) -> list[tuple[str, str]]:
    """``(page, link)`` for every local link of the HTML files in ``outdir`` that resolves to
    no file, or to no ``id`` of the page it names."""
    pages = {p.resolve(): _parse(p) for p in outdir.rglob("*.html")
             if SKIP.isdisjoint(p.relative_to(outdir).parts)}
    broken = []
    for path, page in sorted(pages.items()):
        for link in page.links:
            parts = urlsplit(link)
            if parts.scheme or parts.netloc or link == "#":
                continue                       # the web, mailto:, data:, or a bare "#"
            target = (path.parent / unquote(parts.path)).resolve() if parts.path else path
            if target.is_dir():
                target = target / "index.html"
            fragment = unquote(parts.fragment)
            missing_anchor = bool(fragment) and target in pages and fragment not in pages[target].ids
            if not target.is_file() or missing_anchor:
                broken.append((str(path.relative_to(outdir.resolve())), link))
    return broken


def _check(app: Sphinx, error: Exception | None) -> None:
    if error is not None or app.builder.format != "html":
        return
    for page, link in broken_links(Path(app.outdir)):
        LOG.warning("%s: broken local link %s", page, link, type="local_links",
                    subtype="broken")


def setup(app: Sphinx) -> dict:
    app.connect("build-finished", _check)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
