"""The documentation stands on the code: the generated reference pages name every
configuration key with its default and every command and option of the parser; the
README stays short and points to the docs; every public name has a docstring; the
version is one number everywhere; no measured figure is typed into the user pages."""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import re
import sys
import tomllib
from typing import Any

import pytest

from tests.helpers import ROOT

sys.path.insert(0, str(ROOT / "docs" / "_ext"))
import chute_docs  # noqa: E402

from sandbox.app.parser import COMMANDS  # noqa: E402


def test_every_configuration_key_is_on_the_reference_page_with_its_default() -> None:
    page = chute_docs.config_page()
    for section, key, default in chute_docs.config_keys():
        row = f"| `{key}` |"
        assert row in page, (section, key)
        assert f"`{default}`" in page, (section, key, default)
    from sandbox.config import FeedConfig

    feed = page.split("## [feed]", 1)[1].split("\n## ", 1)[0]
    for f in dataclasses.fields(FeedConfig):
        assert f"| `{f.name}` |" in feed


def test_every_command_and_option_is_on_the_cli_page() -> None:
    page = chute_docs.cli_page()
    for c in COMMANDS.values():
        section = page.split(f"## `chute {c.name}`", 1)[1].split("\n## ", 1)[0]
        for o in c.options:
            shown = o.metavar if o.positional and o.metavar else o.name
            assert f"| `{shown}` |" in section, (c.name, o.name)


def test_the_readme_is_short_and_says_how_to_build_the_docs() -> None:
    text = (ROOT / "README.md").read_text()
    assert len(text.splitlines()) <= 200
    assert "pip install '.[docs]'" in text and "sphinx-build -W -n" in text
    assert "python3 -m venv .venv && .venv/bin/pip install . && .venv/bin/chute run" in text


PACKAGES = ("sandbox", "analysis", "continuum")


def _modules(names: list[str]) -> list[Any]:
    return [importlib.import_module(m) for m in names]


def _public_objects():  # type: ignore[no-untyped-def]
    for mod in _modules(chute_docs.public_modules() + chute_docs.internal_modules()):
        names = getattr(mod, "__all__", None) or [n for n in vars(mod) if not n.startswith("_")]
        for n in names:
            v = getattr(mod, n, None)
            if (inspect.isfunction(v) or inspect.isclass(v)) and v.__module__ == mod.__name__:
                yield f"{mod.__name__}.{n}", v


def test_every_public_function_and_class_has_a_docstring() -> None:
    lacking = []
    for name, v in _public_objects():
        doc = inspect.getdoc(v) or ""
        generated = inspect.isclass(v) and doc.startswith(v.__name__ + "(")  # a dataclass's
        if not doc.strip() or generated:
            lacking.append(name)
    assert lacking == []


NUMPYDOC = ("Parameters", "Returns")


def _exported(kind: Any, own: bool) -> list[tuple[str, Any]]:
    """The public API's names of one ``kind`` (an :mod:`inspect` predicate): the
    ``__all__`` of the three packages and of each of their modules (docs/reference/api.md
    states the rule: a module without ``__all__`` is internal), as the reference pages
    take them; with ``own``, a module's own names only (the packages' re-exports
    count)."""
    out = []
    for mod in _modules(list(PACKAGES) + chute_docs.public_modules()):
        for n in mod.__all__:
            v = getattr(mod, n)
            if kind(v) and (not own or mod.__name__ in PACKAGES or v.__module__ == mod.__name__):
                out.append((f"{mod.__name__}.{n}", v))
    return out


def _api_methods() -> list[tuple[str, object]]:
    """The public methods of the public API's classes (a method that overrides a
    documented one takes its documentation, as :func:`inspect.getdoc` does)."""
    out, seen = [], set()
    for name, cls in _exported(inspect.isclass, own=False):
        if cls in seen:
            continue
        seen.add(cls)
        for k, v in vars(cls).items():
            f = v.__func__ if isinstance(v, classmethod | staticmethod) else v
            if inspect.isfunction(f) and not k.startswith("_") and f.__name__ == k:
                out.append((f"{name}.{k}", getattr(cls, k)))  # not a field's default function
    return out


API = _exported(inspect.isfunction, own=True) + _api_methods()


def _documented_parameters(doc: str) -> list[str]:
    """The names a numpydoc ``Parameters`` section lists (``x, t : ...`` lists two)."""
    m = re.search(r"^Parameters\n-+\n(.*?)(?=^\w[\w ]*\n-+$|\Z)", doc, re.M | re.S)
    if m is None:
        return []
    names = []
    for line in m.group(1).splitlines():
        if line and not line.startswith(" "):
            names += [n.strip().lstrip("*") for n in line.split(":")[0].split(",")]
    return names


@pytest.mark.parametrize("name,obj", API, ids=[n for n, _ in API])
def test_every_exported_function_says_its_parameters_and_returns(name: str, obj: object) -> None:
    """numpydoc form: a Parameters section naming exactly the signature's parameters, a
    Returns section (unless it returns None), and the doctests under Examples."""
    doc = inspect.getdoc(obj) or ""
    returns_nothing = inspect.signature(obj).return_annotation in (None, "None")  # type: ignore[arg-type]
    signature = [p for p in inspect.signature(obj).parameters if p != "self"]  # type: ignore[arg-type]
    for section in NUMPYDOC:
        if (section == "Returns" and returns_nothing) or (
            section == "Parameters" and not signature
        ):
            continue
        assert re.search(rf"^{section}\n-+$", doc, re.M), (name, section)
    assert _documented_parameters(doc) == signature, name
    if ">>>" in doc:
        assert doc.index(">>>") > doc.index("Examples\n--------"), name


def test_the_version_is_one_number_everywhere() -> None:
    import sandbox

    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    changelog = (ROOT / "CHANGELOG.md").read_text()
    release = re.search(r"^## \[(\d+\.\d+\.\d+)\] - \d{4}-\d{2}-\d{2}$", changelog, re.M)
    assert release is not None, "no dated release in CHANGELOG.md"
    assert project["version"] == release.group(1)
    assert sandbox.__version__ in (project["version"], "0+unknown")


FIGURE = re.compile(r"(?<![\w.`/-])(\d+\.\d{3,}|\d+\.\d+ ?%)(?![\w`/-])")
"""A measured-looking figure outside code: a decimal of three or more places, or a
percentage with decimals (a default such as 0.02 s or a version such as 3.11 is not)."""


USER_PAGES = [
    "README.md",
    "docs/getting-started.md",
    "docs/index.md",
    "docs/development.md",
    "docs/user-guide/throughput.md",
    "docs/user-guide/errors.md",
    "docs/user-guide/api.md",
    "docs/user-guide/paraview.md",
    "docs/user-guide/rice.md",
    "docs/user-guide/scores.md",
    "docs/user-guide/sweeps.md",
    "docs/user-guide/optimize.md",
    "docs/user-guide/capacity.md",
    "docs/user-guide/configuration.md",
    "docs/user-guide/continuum.md",
    "docs/theory/scores.md",
    "docs/theory/continuum.md",
    "docs/theory/validation.md",
    "docs/theory/model.md",
    "docs/theory/kinetic.md",
    "docs/theory/index.md",
    "docs/reference/run-folder.md",
    "docs/reference/layout.md",
]
"""Every page of the site written by hand (the generated pages render the results
files)."""


@pytest.mark.parametrize("page", USER_PAGES)
def test_no_measured_figure_is_typed_into_the_user_pages(page: str) -> None:
    """The rule: tables of results come only from ``docs/results/*.json``; a user page
    quotes constants of the method (defaults, bounds) but no measured figure."""
    text = re.sub(r"```.*?```", "", (ROOT / page).read_text(), flags=re.S)  # code blocks
    text = re.sub(r"`[^`]*`", "", text)  # inline code
    text = re.sub(r"\(\d+\.\d+[a-z]?\)", "", text)  # the thesis's equation numbers
    assert FIGURE.findall(text) == []
