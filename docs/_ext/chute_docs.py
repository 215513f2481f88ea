"""Pages of the documentation generated from the code and the results, at every build:

- ``reference/cli.md`` from the command line's table (``sandbox.app.parser.COMMANDS``);
- ``reference/config.md`` from the configuration dataclasses: every key with its type,
  unit, default, bounds (where a check states them) and meaning (the field's docstring);
- ``results/<name>.md`` from ``docs/results/<name>.json``, written by the benchmarks and
  studies: the tables of results come only from those files.

The functions are importable without Sphinx, so that the test suite compares the pages
with the parser and the dataclasses.
"""

from __future__ import annotations

import ast
import dataclasses
import inspect
import json
import textwrap
from pathlib import Path
from typing import Any

DOCS = Path(__file__).resolve().parents[1]

UNITS = (
    ("_m_s2", "m/s²"),
    ("_m_s", "m/s"),
    ("_kg_m3", "kg/m³"),
    ("_t_h", "t/h"),
    ("_grains_s", "grains/s"),
    ("_deg", "degrees"),
    ("_kg", "kg"),
    ("_s", "seconds"),
    ("_m", "metres"),
)
"""A key's unit from the end of its name (the configuration's SI convention)."""


def unit_of(key: str) -> str:
    """The unit a key's name says (``width_m``: metres), or "" where it says none."""
    return next((u for end, u in UNITS if key.endswith(end)), "")


# -- the command line ---------------------------------------------------------------
def cli_page() -> str:
    """``reference/cli.md``: every command with its description and every option."""
    from sandbox.app.parser import COMMANDS, DESCRIPTION

    out = ["# Command line\n", "```text", DESCRIPTION, "```\n",
           "Every command and option below is generated from the parser's table "
           "(`sandbox.app.parser.COMMANDS`); `chute COMMAND --help` prints the same."
           "\n"]  # fmt: skip
    for c in COMMANDS.values():
        out += [f"## `chute {c.name}`\n", f"{c.help[0].upper()}{c.help[1:]}.\n",
                _md(c.description) + "\n", "| argument | value | default | meaning |",
                "| --- | --- | --- | --- |"]  # fmt: skip
        for o in c.options:
            value = "" if o.flag else (o.metavar or ("{" + ",".join(o.choices) + "}"
                                                      if o.choices else "VALUE"))  # fmt: skip
            default = "" if o.flag or o.default is None or o.positional else f"`{o.default}`"
            required = " (required)" if o.required else ""
            help_text = _md(o.help.replace("%%", "%"))
            name = o.name if not o.positional else (o.metavar or o.name)
            out.append(f"| `{name}` | `{value}` | {default} | {help_text}{required} |"
                       .replace("| `` |", "|  |"))  # fmt: skip
        out.append("")
    return "\n".join(out)


def _modules() -> dict[str, bool]:
    """Every module of the three packages, and whether it has an ``__all__``."""
    import importlib
    import pkgutil

    out = {}
    for pkg in ("sandbox", "analysis", "continuum"):
        root = importlib.import_module(pkg)
        for info in pkgutil.walk_packages(root.__path__, pkg + "."):
            if not info.name.endswith("__main__"):
                out[info.name] = bool(getattr(importlib.import_module(info.name), "__all__", None))
    return out


def public_modules() -> list[str]:
    """Every module of the three packages with an ``__all__``: with the packages' top
    level, the public API (a module without one is internal)."""
    return sorted(m for m, public in _modules().items() if public)


def internal_modules() -> list[str]:
    """The modules without an ``__all__``: the toolkit's own."""
    return sorted(m for m, public in _modules().items() if not public)


def _on_api_page(module: str) -> list[str]:
    """The names ``module`` re-exports that the API page documents already (a class
    documented twice is a duplicate for Sphinx)."""
    import importlib

    import continuum
    import sandbox

    mod = importlib.import_module(module)
    top = [getattr(sandbox, n) for n in sandbox.__all__] + [
        getattr(continuum, n) for n in continuum.__all__
    ]
    return [n for n in mod.__all__ if inspect.isclass(v := getattr(mod, n))
            and v.__module__ != module and any(v is t for t in top)]  # fmt: skip


def modules_page() -> str:
    """``reference/modules.md``: every public module, its docstring and its names."""
    out = ["# API by module\n",
           "The public API is the top level of `sandbox`, `analysis` and `continuum` "
           "({doc}`api`) and the names in the `__all__` of each module below; a module "
           "without `__all__` is the toolkit's own and may change without notice. "
           "This page is generated from the modules.\n"]  # fmt: skip
    public = public_modules()
    for pkg in ("sandbox", "analysis", "continuum"):
        mods = [m for m in public if m.split(".")[0] == pkg]
        out += [f"## {pkg}\n"]
        for m in mods:
            out += [f"### `{m}`\n", "```{eval-rst}", f".. automodule:: {m}", "   :members:"]
            again = _on_api_page(m)
            if again:
                out.append(f"   :exclude-members: {', '.join(again)}")
            out.append("```\n")
    return "\n".join(out)


def _md(text: str) -> str:
    """Text for a Markdown table cell: ``<``, ``>`` and ``|`` escaped."""
    return text.replace("<", "&lt;").replace(">", "&gt;").replace("|", "\\|")


# -- the configuration --------------------------------------------------------------
def field_docs(cls: type) -> dict[str, str]:
    """The docstrings written under a dataclass's fields (or ``#:`` comments above
    them), its base classes' first."""
    out: dict[str, str] = {}
    for klass in reversed(cls.__mro__[:-1]):
        out.update(_own_field_docs(klass))
    return out


def _own_field_docs(cls: type) -> dict[str, str]:
    try:
        source = textwrap.dedent(inspect.getsource(cls))
    except (OSError, TypeError):
        return {}
    tree = ast.parse(source)
    lines = source.splitlines()
    body = tree.body[0].body if tree.body and isinstance(tree.body[0], ast.ClassDef) else []
    out = {}
    for k, a in enumerate(body):
        if not (isinstance(a, ast.AnnAssign) and isinstance(a.target, ast.Name)):
            continue
        b = body[k + 1] if k + 1 < len(body) else None
        if (isinstance(b, ast.Expr) and isinstance(b.value, ast.Constant)
                and isinstance(b.value.value, str)):  # fmt: skip
            out[a.target.id] = " ".join(b.value.value.split())
            continue
        above, i = [], a.lineno - 2
        while i >= 0 and lines[i].strip().startswith("#:"):
            above.insert(0, lines[i].strip()[2:].strip())
            i -= 1
        if above:
            out[a.target.id] = " ".join(above)
    return out


def field_bounds(cls: type) -> dict[str, str]:
    """The bounds a class's checks state with literal numbers: ``check_number("x.key",
    ..., lo=0, hi=1)`` as ``> 0 and <= 1`` (a check built in a loop is not read)."""
    try:
        tree = ast.parse(textwrap.dedent(inspect.getsource(cls)))
    except (OSError, TypeError):
        return {}
    out = {}
    for node in ast.walk(tree):
        if not (isinstance(node, ast.Call) and getattr(node.func, "id", "") in
                ("check_number", "check_int", "check_choice")):  # fmt: skip
            continue
        if not node.args or not isinstance(node.args[0], ast.Constant):
            continue
        key = str(node.args[0].value).rpartition(".")[2]
        kw = {k.arg: k.value for k in node.keywords}
        if node.func.id == "check_choice" and len(node.args) > 2:  # type: ignore[attr-defined]
            out[key] = "one of " + ast.unparse(node.args[2])
            continue
        lo_open = isinstance(kw.get("lo_open"), ast.Constant) and kw["lo_open"].value is True
        parts = []
        if "lo" in kw:
            parts.append(("> " if lo_open else ">= ") + ast.unparse(kw["lo"]).replace("self.", ""))
        if "hi" in kw:
            parts.append("<= " + ast.unparse(kw["hi"]).replace("self.", ""))
        if parts:
            out[key] = " and ".join(parts)
    return out


def _type_text(f: dataclasses.Field[Any]) -> str:
    t = f.type if isinstance(f.type, str) else getattr(f.type, "__name__", str(f.type))
    return str(t).replace("|", "or")


def _default_text(f: dataclasses.Field[Any]) -> str:
    if f.default is not dataclasses.MISSING:
        return json.dumps(f.default) if not isinstance(f.default, float) else repr(f.default)
    if f.default_factory is not dataclasses.MISSING:  # type: ignore[misc]
        value = f.default_factory()  # type: ignore[misc]
        return json.dumps(value) if isinstance(value, list | dict | tuple) else "(see below)"
    return "(required)"


def config_sections() -> list[tuple[str, type, str]]:
    """Each table of the configuration: its TOML name, its dataclass, and a note."""
    from analysis.ejection import EjectorArray
    from sandbox.config import ExperimentConfig, FeedConfig, GrainConfig, PhysicsConfig, ScoreConfig
    from sandbox.geometry import CHUTE_KINDS

    out = [
        ("top level", ExperimentConfig, "keys outside any table"),
        ("[physics]", PhysicsConfig, ""),
        ("[grains] and each [[grain_types]]", GrainConfig, ""),
        ("[feed]", FeedConfig, ""),
        ("[score]", ScoreConfig, ""),
        ("[ejector]", EjectorArray, ""),
    ]
    out += [(f'[[chutes]] kind = "{k}"', cls, "") for k, cls in CHUTE_KINDS.items()]
    return out


SECTION_FIELDS = {"physics", "grains", "grain_types", "feed", "score", "ejector", "chutes"}
"""Fields of the experiment that are tables of their own, listed under them."""


def config_keys() -> list[tuple[str, str, str]]:
    """Every key of the reference page: (section, key, default as written there)."""
    out = []
    for title, cls, _ in config_sections():
        for f in dataclasses.fields(cls):
            if cls.__name__ == "ExperimentConfig" and f.name in SECTION_FIELDS:
                continue
            out.append((title, f.name, _default_text(f)))
    return out


def config_page() -> str:
    """``reference/config.md``: every key of every table with its type, unit, default,
    bounds and meaning."""
    out = ["# Configuration\n",
           "Every key of a configuration file (TOML), generated from the configuration's "
           "dataclasses: its type, unit (from the name's ending: `_m` metres, `_s` "
           "seconds, `_m_s` m/s, `_deg` degrees), default, the bounds its check states "
           "(other checks, such as a feed line that must fit its chute, are said by the "
           "error they give) and meaning. A run folder's `config.toml` is the resolved "
           "configuration, every key written out.\n"]  # fmt: skip
    for title, cls, note in config_sections():
        docs, bounds = field_docs(cls), field_bounds(cls)
        out += [f"## {title}\n", (cls.__doc__ or "").strip().split("\n\n")[0] + "\n"]
        if note:
            out.append(f"({note})\n")
        out += ["| key | type | unit | default | bounds | meaning |",
                "| --- | --- | --- | --- | --- | --- |"]  # fmt: skip
        for f in dataclasses.fields(cls):
            if cls.__name__ == "ExperimentConfig" and f.name in SECTION_FIELDS:
                continue
            meaning = _md(docs.get(f.name, ""))
            cells = (f"`{f.name}`", f"`{_type_text(f)}`", unit_of(f.name),
                     f"`{_default_text(f)}`", bounds.get(f.name, ""), meaning)  # fmt: skip
            out.append("| " + " | ".join(cells) + " |")
        out.append("")
    return "\n".join(out)


# -- the results --------------------------------------------------------------------
def results_pages(folder: Path = DOCS / "results") -> dict[str, str]:
    """One page per ``<name>.json``: where it came from (date, commit, cores, command)
    and its tables; the values are the file's, never typed."""
    pages = {}
    for path in sorted(folder.glob("*.json")):
        data = json.loads(path.read_text())
        meta = data.get("meta", {})
        date, cores = meta.get("date", "?"), meta.get("cores", "?")
        commit, command = meta.get("commit", "?"), meta.get("command", "?")
        where = f"Measured {date} on {cores} cores at commit `{commit}` by `{command}`.\n"
        lines = [f"# {data.get('title', path.stem)}\n", data.get("about", "") + "\n", where]
        for table in data.get("tables", []):
            cols = table["columns"]
            lines += [f"## {table['title']}\n", table.get("note", "") + "\n",
                      "| " + " | ".join(cols) + " |", "|" + " --- |" * len(cols)]  # fmt: skip
            for row in table["rows"]:
                lines.append("| " + " | ".join(_cell(v) for v in row) + " |")
            lines.append("")
        if data.get("values"):
            lines += ["## Figures\n", "| name | value |", "| --- | --- |"]
            lines += [f"| `{k}` | {_cell(v)} |" for k, v in data["values"].items()]
        pages[path.stem] = "\n".join(lines) + "\n"
    return pages


def _cell(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def write_pages(docs: Path = DOCS) -> list[Path]:
    """Write every generated page (only where its text changed, so that a build does
    not see them all as new)."""
    pages = {docs / "reference" / "cli.md": cli_page(), docs / "reference" / "config.md":
             config_page(), docs / "reference" / "modules.md": modules_page()}  # fmt: skip
    for name, text in results_pages(docs / "results").items():
        pages[docs / "results" / "pages" / f"{name}.md"] = text
    written = []
    for path, text in pages.items():
        path.parent.mkdir(parents=True, exist_ok=True)
        if not path.is_file() or path.read_text() != text:
            path.write_text(text)
        written.append(path)
    return written


def setup(app: Any) -> dict[str, Any]:
    """The Sphinx extension: the pages are written before the sources are read."""
    app.connect("builder-inited", lambda app: write_pages())
    return {"parallel_read_safe": True, "parallel_write_safe": True}
