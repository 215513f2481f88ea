"""The house rules, read from the code's own imports and shapes: imports flow one way
(app -> draw -> compare -> checks -> store -> model -> config -> geometry -> errors), no import
cycle, pymunk only in ``sandbox.model.world``, ``analysis`` and ``continuum`` free of
the packages above them, and no module or function longer than a reader can hold."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("sandbox", "analysis", "continuum")

LAYERS = ("errors", "geometry", "config", "model", "store", "checks", "compare", "draw", "app")
"""The rooms of ``sandbox``, bottom first: each imports only from its own and lower ones."""

MODULE_LINES = 500
FUNCTION_LINES = 80
"""Lines of code of a function, its docstring not counted."""


def _modules() -> dict[str, Path]:
    out = {}
    for pkg in PACKAGES:
        for p in sorted((ROOT / pkg).rglob("*.py")):
            parts = list(p.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            out[".".join(parts)] = p
    return out


MODULES = _modules()


def _imports(name: str, path: Path) -> set[str]:
    """Every project module ``name`` imports, at any depth of its code (a function's
    lazy import counts as much as one at the top), resolved to module names."""
    tree = ast.parse(path.read_text())
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = package.split(".")
                up = up[: len(up) - node.level + 1]
                base = ".".join([*up, base] if base else up)
            # ``from pkg import mod`` depends on pkg.mod; ``from mod import name`` on mod
            targets = [
                f"{base}.{a.name}" if f"{base}.{a.name}" in MODULES else base for a in node.names
            ]
        else:
            continue
        found |= {t for t in targets if t in MODULES or t.split(".")[0] == "pymunk"}
    return found - {name}


GRAPH = {name: _imports(name, path) for name, path in MODULES.items()}


def _layer(module: str) -> int:
    room = module.split(".")[1] if module.count(".") else ""
    return LAYERS.index(room) if room in LAYERS else len(LAYERS)


def test_there_is_no_import_cycle() -> None:
    seen: dict[str, int] = {}  # 1: on the current path, 2: done

    def visit(m: str, path: list[str]) -> None:
        seen[m] = 1
        for n in sorted(GRAPH.get(m, ())):
            if n not in GRAPH:
                continue
            if seen.get(n) == 1:
                cycle = path[path.index(n) :] + [n] if n in path else [m, n]
                pytest.fail("import cycle: " + " -> ".join(cycle))
            if n not in seen:
                visit(n, [*path, n])
        seen[m] = 2

    for m in GRAPH:
        if m not in seen:
            visit(m, [m])


@pytest.mark.parametrize("module", sorted(m for m in MODULES if m.startswith("sandbox.")))
def test_sandbox_imports_flow_down(module: str) -> None:
    here = _layer(module)
    upward = [
        n for n in GRAPH[module] if n.startswith("sandbox.") and _layer(n) > here and n != "sandbox"
    ]
    assert not upward, f"{module} (room {LAYERS[here]}) imports from above it: {upward}"


def test_only_the_world_imports_pymunk() -> None:
    users = sorted(m for m, deps in GRAPH.items() if any(d.startswith("pymunk") for d in deps))
    assert users == ["sandbox.model.world"]


def test_analysis_and_continuum_stand_alone() -> None:
    for m, deps in GRAPH.items():
        if m.startswith("analysis"):
            assert not [d for d in deps if d.startswith("sandbox")], m
        if m.startswith("continuum"):
            assert not [d for d in deps if d.startswith(("sandbox", "analysis"))], m


def _docstring_lines(node: ast.AST) -> int:
    body = getattr(node, "body", [])
    if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
        doc = body[0]
        return int(doc.end_lineno or doc.lineno) - doc.lineno + 1
    return 0


@pytest.mark.parametrize("module", sorted(MODULES))
def test_modules_stay_short(module: str) -> None:
    """At most MODULE_LINES lines besides the docstrings (numpydoc sections are not the
    size that asks for a split)."""
    text = MODULES[module].read_text()
    tree = ast.parse(text)
    documented = (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)
    lines = len(text.splitlines()) - sum(
        _docstring_lines(n) for n in ast.walk(tree) if isinstance(n, documented)
    )
    doc = ast.get_docstring(tree) or ""
    assert lines <= MODULE_LINES or "longer than" in doc.lower(), (
        f"{module} has {lines} lines; split it, or say in its docstring why it is longer than "
        f"{MODULE_LINES}"
    )


@pytest.mark.parametrize("module", sorted(MODULES))
def test_functions_stay_short(module: str) -> None:
    tree = ast.parse(MODULES[module].read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            n = int(node.end_lineno or node.lineno) - node.lineno + 1 - _docstring_lines(node)
            assert n <= FUNCTION_LINES, f"{module}.{node.name} has {n} lines of code"


def test_the_rooms_are_what_the_layers_say() -> None:
    """A new sub-package must be placed in LAYERS, or this test cannot judge it."""
    rooms = {p.parent.name for p in (ROOT / "sandbox").glob("*/__init__.py")}
    rooms |= {p.stem for p in (ROOT / "sandbox").glob("*.py") if p.stem[0] != "_"}
    assert rooms == set(LAYERS), rooms ^ set(LAYERS)


def test_the_continuum_families_stand_apart() -> None:
    """``continuum.wave`` and ``continuum.kinetic`` import nothing of each other; both
    stand on the shared modules at the top of ``continuum``."""
    for m, deps in GRAPH.items():
        for mine, other in (("continuum.wave", "continuum.kinetic"),
                            ("continuum.kinetic", "continuum.wave")):  # fmt: skip
            if m.startswith(mine):
                assert not [d for d in deps if d.startswith(other)], (m, deps)


def test_importing_continuum_loads_no_plotting_library() -> None:
    import subprocess
    import sys

    code = (
        "import sys, continuum, continuum.wave.march, continuum.kinetic, continuum.case; "
        "assert 'matplotlib' not in sys.modules, 'matplotlib loaded'"
    )
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT)


FOREIGN_PRIVATE = {"_locator_classes"}
"""Private names of other libraries a test may touch: numba's cache locators (emptied
to take away every folder numba could cache in, which as root no permission can)."""


def test_no_test_calls_a_private_name() -> None:
    """Tests use what a user can: no ``obj._name``, no ``import _name`` of the project."""
    found = []
    for p in sorted((ROOT / "tests").rglob("*.py")):
        for node in ast.walk(ast.parse(p.read_text())):
            names = []
            if isinstance(node, ast.Attribute):
                names = [node.attr]
            elif isinstance(node, ast.ImportFrom):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.Call) and getattr(node.func, "attr", "") == "setattr":
                names = [a.value for a in node.args[1:2] if isinstance(a, ast.Constant)]
            for n in names:
                if isinstance(n, str) and n.startswith("_") and not n.startswith("__"):
                    if n not in FOREIGN_PRIVATE:
                        found.append(f"{p.relative_to(ROOT)}:{node.lineno} {n}")  # type: ignore[attr-defined]
    assert not found, found


@pytest.mark.parametrize(
    "package",
    sorted(
        {
            p.parent.relative_to(ROOT).as_posix()
            for pkg in PACKAGES
            for p in (ROOT / pkg).rglob("__init__.py")
            if p.parent != ROOT / pkg
        }  # fmt: skip
    ),
)
def test_every_sub_package_has_its_test_folder(package: str) -> None:
    folder = ROOT / "tests" / package
    assert folder.is_dir() and any(folder.glob("test_*.py")), f"no tests/{package}/test_*.py"
