"""The README as the site's front page, its relative links made to resolve inside the site.

``docs/index.md`` includes ``../README.md``, whose links are written for the repository's root
(``docs/SPEC.md``, ``resources/demo.png``, ``LICENSE``). When the README is included
(``include-read``), each relative link or image is rewritten for ``docs/``: ``docs/X`` becomes
``X`` (a page or image of the site), anything else ``../X`` (a file of the repository: myst
makes it a download, so it is inside the site too), a folder with a README.md that README. Web
links and ``#anchors`` are left alone.
"""
from __future__ import annotations

import re
from pathlib import Path

from sphinx.application import Sphinx

README = "README.md"
DOCS_PREFIX = "docs/"
LINK = re.compile(r"\]\((?!https?:|mailto:|#)([^)\s]+)\)")


def rewrite_links(text: str, root: Path | None = None) -> str:
    """Rewrite the README's repository-relative links for a page in ``docs/``.

    With ``root`` (the repository), a link to a folder of it that has a README.md links to
    that README instead: the site has no folder listings.

    >>> rewrite_links("[a](docs/SPEC.md#1-x), ![b](resources/demo.png), [c](https://x.org)")
    '[a](SPEC.md#1-x), ![b](../resources/demo.png), [c](https://x.org)'
    """
    def fix(match: re.Match) -> str:
        target = match.group(1)
        if root is not None and (root / target / README).is_file():
            target = f"{target.rstrip('/')}/{README}"
        if target.startswith(DOCS_PREFIX):
            return f"]({target[len(DOCS_PREFIX):]})"
        return f"](../{target})"
    return LINK.sub(fix, text)


def _on_include(app: Sphinx, relative_path: Path, parent_docname: str, content: list[str]):
    readme = Path(app.srcdir).parent / README
    if (Path(app.srcdir) / relative_path).resolve() == readme.resolve():
        content[0] = rewrite_links(content[0], readme.parent)


def setup(app: Sphinx) -> dict:
    app.connect("include-read", _on_include)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
