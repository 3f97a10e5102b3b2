"""Sphinx configuration of the documentation site (``sh scripts/dev.sh docs``).

The pages are the Markdown files of this folder (myst-parser), the README as the front page,
the API reference generated from ``dep_core/__init__.pyi`` (``_ext/dep_api.py``), the ``dep``
reference generated from the real parser (sphinx-argparse) and a gallery made by running
``examples/`` (sphinx-gallery).
"""
import os
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
sys.path.insert(0, str(ROOT))           # the checkout's dep_core, not an installed copy
sys.path.insert(0, str(DOCS / "_ext"))

from dep_core import __version__  # noqa: E402 (after the path set-up)

project = "DEP Viewer"
author = "DEP Viewer developers"
copyright = "DEP Viewer developers, MIT licence"
version = release = __version__

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "numpydoc",
    "sphinxarg.ext",
    "sphinx_gallery.gen_gallery",
    "dep_api",
    "readme_links",
    "local_links",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
exclude_patterns = ["_build", "**/.ipynb_checkpoints", "auto_examples/*.ipynb",
                    "auto_examples/*.py", "auto_examples/*.zip", "auto_examples/*.json"]
# docs/results/fmaps/*.json and the like are data the pages link to, not pages

# --- myst: GitHub-style heading anchors, so SPEC.md#8-evaluation-protocol resolves in the site
myst_heading_anchors = 4
myst_enable_extensions = ["dollarmath", "colon_fence"]
suppress_warnings = [
    "myst.header",      # the generated result pages (docs/results) go from H1 to H3
    "myst.domains",     # sphinx-argparse's domain cannot resolve myst's "any" links: not ours
]

# --- autodoc + numpydoc: the public names only, documented by their public name (dep_core.X)
autodoc_member_order = "bysource"
autodoc_typehints = "signature"
autodoc_default_options = {"members": True, "undoc-members": False, "show-inheritance": True}
numpydoc_show_class_members = False     # autodoc's :members: lists them once
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False

# --- sphinx-gallery: examples/*.py run at build time, their figures made by running them
sphinx_gallery_conf = {
    "examples_dirs": str(ROOT / "examples"),
    "gallery_dirs": "auto_examples",
    "filename_pattern": r"/plot_",
    "ignore_pattern": r"^_",          # examples/_demo.py: their shared helpers, not an example
    "download_all_examples": False,
    "remove_config_comments": True,
    "within_subsection_order": "FileNameSortKey",
    "matplotlib_animations": False,
    "abort_on_example_error": True,
    "show_memory": False,
    "plot_gallery": os.environ.get("DEP_DOCS_GALLERY", "1") != "0",
}

# --- HTML
html_theme = "pydata_sphinx_theme"
html_title = f"DEP Viewer {__version__}"
html_theme_options = {
    "navigation_with_keys": False,
    "show_toc_level": 2,
    "navbar_align": "left",
}
html_static_path: list[str] = []
html_show_sourcelink = False
html_copy_source = False
