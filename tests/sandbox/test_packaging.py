"""The distribution ships every sub-package: the package list in ``pyproject.toml``
matches the source tree, and an installed wheel holds every module of it."""

from __future__ import annotations

import fnmatch
import tomllib
from importlib import metadata

import pytest

from tests.helpers import ROOT

PACKAGES = ("sandbox", "analysis", "continuum")


def _source_packages() -> set[str]:
    return {
        ".".join(p.parent.relative_to(ROOT).parts)
        for top in PACKAGES
        for p in (ROOT / top).rglob("__init__.py")
    }


def _source_modules() -> set[str]:
    return {
        "/".join(p.relative_to(ROOT).parts)
        for top in PACKAGES
        for p in (ROOT / top).rglob("*.py")
        if "__pycache__" not in p.parts
    }


def test_the_package_list_takes_every_sub_package() -> None:
    find = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"][
        "find"
    ]
    included = {
        p for p in _source_packages() if any(fnmatch.fnmatch(p, pat) for pat in find["include"])
    }
    assert included == _source_packages()
    assert {"sandbox.model", "sandbox.store", "sandbox.draw", "sandbox.checks", "sandbox.app"} <= (
        included
    )


def test_an_installed_wheel_holds_every_module() -> None:
    """Run where the toolkit is installed from a wheel (the README's commands, CI); an
    editable install lists no package files, and is skipped with that reason."""
    wheels = [
        d
        for d in metadata.distributions(name="chute-flow")
        if d.read_text("RECORD") is not None  # an installed wheel (not a source egg-info)
    ]
    if not wheels:
        pytest.skip("chute-flow is not installed")
    shipped = {str(f) for f in wheels[0].files or [] if str(f).endswith(".py")}
    if "sandbox/__init__.py" not in shipped:
        pytest.skip("an editable install: the package files are not in the distribution")
    assert _source_modules() - shipped == set()
    assert (wheels[0].locate_file("sandbox/model/world.py")).is_file()
