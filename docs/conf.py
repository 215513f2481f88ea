"""Sphinx configuration of the chute-flow documentation (``sphinx-build -W -n -b html
docs docs/_build/html``). Offline: no inventory is fetched, nothing is downloaded."""

from __future__ import annotations

import os
import re
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "_ext"))
sys.path.insert(0, str(HERE.parent))
os.environ.setdefault("MPLBACKEND", "Agg")

import chute_docs  # noqa: E402

from sandbox import __version__  # noqa: E402

project = "chute-flow"
author = "the chute-flow developers"
copyright = "2026, the chute-flow developers"  # noqa: A001
version = release = __version__

extensions = [
    "myst_nb",
    "sphinx.ext.autodoc",
    "sphinx.ext.mathjax",
    "numpydoc",
    "sphinx_gallery.gen_gallery",
    "chute_docs",
]
source_suffix = {".rst": "restructuredtext", ".md": "myst-nb", ".ipynb": "myst-nb"}
exclude_patterns = [
    "_build",
    "theory.md",
    "results/*.json",
    "**/.ipynb_checkpoints",
    "notes",
    "gallery/*.ipynb",
    "gallery/*.py",
    "gallery/*.zip",
]
myst_enable_extensions = ["dollarmath", "colon_fence", "substitution"]
myst_heading_anchors = 3
nb_execution_mode = "off"  # the suite executes the notebook; the docs show it as stored

html_theme = "furo"
html_title = f"chute-flow {release}"
html_static_path: list[str] = []

autodoc_member_order = "bysource"
autodoc_typehints = "none"  # numpydoc's Parameters say the types in words
numpydoc_show_class_members = False
numpydoc_validation_checks: set[str] = set()
numpydoc_xref_param_type = False

nitpicky = True
nitpick_ignore_regex = [
    # names in signatures and docstrings that live in other libraries' docs, which an
    # offline build has no inventory for
    (r"py:.*", r"(numpy|np|matplotlib|scipy|pymunk|meshio|optuna|dask|pandas|pathlib)\..*"),
    (r"py:.*", r"(NDArray|ArrayLike|Array|Any|Path|Figure|Axes|Callable|Sequence|Mapping)"),
    (r"py:.*", r"(Iterable|Iterator|TypeVar|Protocol|Literal|NamedTuple|Generator)"),
    (r"py:.*", r"(int|float|str|bool|dict|list|tuple|bytes|None|type|object|complex)"),
    (r"py:.*", r"(optional|default|callable|array_like|array|ndarray|iterable)"),
    (r"py:class", r".*\.(Array|Ints|Frame|Curve|Columns|Step|S|K|_B|Outline|Window)"),
    (r"py:class", r"collections\.abc\..*"),  # the value of a documented type alias
    # the toolkit's internal modules (no ``__all__``) are not in the reference: a
    # docstring may name them, and the name is not a link
    (r"py:.*", r"(" + "|".join(re.escape(m) for m in chute_docs.internal_modules()) + r")(\..*)?"),
]

sphinx_gallery_conf = {
    "examples_dirs": str(HERE.parent / "examples" / "gallery"),
    "gallery_dirs": "gallery",
    "filename_pattern": r"/plot_",
    "download_all_examples": False,
    "remove_config_comments": True,
    "within_subsection_order": "FileNameSortKey",
}
suppress_warnings = ["config.cache"]
