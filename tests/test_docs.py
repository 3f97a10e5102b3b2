"""The documentation site's own extensions (docs/_ext): the API reference covers every public
name, the README's links are rewritten for the site, and the local-link check finds what is
broken. The site itself is built by ``sh scripts/dev.sh docs`` (and after a full test run)."""
from __future__ import annotations

import sys
from pathlib import Path

import pytest

import dep_core

DOCS = Path(__file__).resolve().parents[1] / "docs"
sys.path.insert(0, str(DOCS / "_ext"))

dep_api = pytest.importorskip("dep_api")           # needs sphinx (the docs extra)
local_links = pytest.importorskip("local_links")
readme_links = pytest.importorskip("readme_links")

STUB = Path(dep_core.__file__).with_suffix(".pyi")


def test_the_api_pages_list_every_public_name_once():
    groups = dep_api.parse_stub(STUB.read_text(encoding="utf-8"))
    names = [name for group in groups for name, _ in group.names]
    assert sorted(names) == sorted(dep_core.__all__)
    assert len({g.slug for g in groups}) == len(groups)       # one page per group
    assert groups[0].names == [("__version__", "dep_core._version")]
    titles = [g.title for g in groups]
    assert "errors" in titles and "meshes" in titles


def test_a_group_is_named_by_the_one_line_comment_above_it():
    text = ("# a long opening comment\n# of two lines\nfrom ._v import v as v\n\n"
            "# meshes\nfrom .core.mesh import Mesh as Mesh\nfrom .core.mesh import f as f\n")
    groups = dep_api.parse_stub(text)
    assert [(g.title, g.names) for g in groups] == [
        ("Package", [("v", "dep_core._v")]),
        ("meshes", [("Mesh", "dep_core.core.mesh"), ("f", "dep_core.core.mesh")]),
    ]


def test_the_build_check_names_what_the_reference_misses():
    documented = {f"dep_core.{n}" for n in dep_core.__all__ if n != "load_mesh"}
    assert dep_api.missing_names(documented, dep_core.__all__) == ["load_mesh"]
    assert dep_api.missing_names(documented | {"dep_core.load_mesh"}, dep_core.__all__) == []


@pytest.mark.parametrize(("link", "rewritten"), [
    ("[spec](docs/SPEC.md#4-loading)", "[spec](SPEC.md#4-loading)"),
    ("![pic](docs/img/viewer_dep.png)", "![pic](img/viewer_dep.png)"),
    ("![demo](resources/demo.png)", "![demo](../resources/demo.png)"),
    ("[licence](LICENSE)", "[licence](../LICENSE)"),
    ("[web](https://numba.pydata.org)", "[web](https://numba.pydata.org)"),
    ("[here](#quick-start)", "[here](#quick-start)"),
])
def test_readme_links_are_rewritten_for_a_page_in_docs(link, rewritten):
    assert readme_links.rewrite_links(link) == rewritten


def test_a_readme_link_to_a_folder_goes_to_its_readme(tmp_path):
    (tmp_path / "docs" / "results").mkdir(parents=True)
    (tmp_path / "docs" / "results" / "README.md").write_text("# r\n", encoding="utf-8")
    (tmp_path / "resources").mkdir()
    (tmp_path / "resources" / "README.md").write_text("# r\n", encoding="utf-8")
    (tmp_path / "empty").mkdir()
    text = "[r](docs/results) [s](resources/) [e](empty)"
    assert readme_links.rewrite_links(text, tmp_path) == (
        "[r](results/README.md) [s](../resources/README.md) [e](../empty)")


def _site(tmp_path: Path, pages: dict[str, str]) -> Path:
    for name, body in pages.items():
        path = tmp_path / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(f"<html><body>{body}</body></html>", encoding="utf-8")
    return tmp_path


def test_the_local_link_check_finds_missing_pages_and_anchors(tmp_path):
    site = _site(tmp_path, {
        "index.html": '<a href="api/a.html#dep_core.Mesh">ok</a> <a href="gone.html">x</a>'
                      ' <a href="api/a.html#nowhere">y</a> <img src="_images/p.png">'
                      ' <a href="https://example.org/x.html">web</a> <a href="#">top</a>'
                      ' <a href="#here" id="here">self</a>',
        "api/a.html": '<dt id="dep_core.Mesh"></dt><a href="../index.html#here">back</a>',
        "_static/t.html": '<a href="{{ pathto(x) }}">a template</a>',
    })
    assert local_links.broken_links(site) == [
        ("index.html", "gone.html"), ("index.html", "api/a.html#nowhere"),
        ("index.html", "_images/p.png")]
    (site / "_images").mkdir()
    (site / "_images" / "p.png").write_bytes(b"")
    assert len(local_links.broken_links(site)) == 2


def test_pages_missing_from_the_index_are_found(tmp_path):
    unlisted_pages = pytest.importorskip("unlisted_pages")
    for name in ("index.md", "SPEC.md", "testing.md", "results/README.md", "results/new.md",
                 "auto_examples/x.md", "_build/y.md", "api/z.md"):
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text("# page\n", encoding="utf-8")
    index = "```{toctree}\n:caption: Pages\n\nSPEC\nresults/README\n```\n"
    assert unlisted_pages.unlisted(tmp_path, index, "index") == ["results/new", "testing"]
