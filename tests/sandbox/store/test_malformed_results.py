"""Malformed run folders given to ``chute score``: clear errors, never a traceback."""

from __future__ import annotations

import json
import shutil
from collections.abc import Callable
from pathlib import Path

import pytest

from sandbox.app.cli import main


def _lines(path: Path, edit: Callable[[list[str]], list[str]]) -> None:
    path.write_text("\n".join(edit(path.read_text().splitlines())) + "\n")


def _cell(lines: list[str], column: str, value: str) -> list[str]:
    head = lines[0].split(",")
    k = head.index(column)
    row = lines[1].split(",")
    row[k] = value
    return [lines[0], ",".join(row), *lines[2:]]


CASES: list[tuple[str, Callable[[Path], None], str]] = [
    ("no exits", lambda d: (d / "exits.csv").unlink(), "does not exist"),
    ("empty exits", lambda d: (d / "exits.csv").write_text(""), "is empty"),
    (
        "missing column",
        lambda d: _lines(d / "exits.csv", lambda ls: [ln.rsplit(",", 2)[0] for ln in ls]),
        "missing columns ['omega']",
    ),
    (
        "non-numeric",
        lambda d: _lines(d / "exits.csv", lambda ls: _cell(ls, "x", "abc")),
        "'abc' is not a number",
    ),
    ("nan", lambda d: _lines(d / "exits.csv", lambda ls: _cell(ls, "vy", "nan")), "is not finite"),
    (
        "short row",
        lambda d: _lines(d / "exits.csv", lambda ls: [ls[0], "1,2,3", *ls[2:]]),
        "line 2: 3 cells",
    ),
    (
        "newer version",
        lambda d: (d / "manifest.json").write_text(
            json.dumps({**json.loads((d / "manifest.json").read_text()), "format_version": 99})
        ),
        "format_version 99",
    ),
    ("bad config", lambda d: (d / "config.toml").write_text("seed = 'one'\n"), "seed"),
]


@pytest.mark.parametrize(("name", "damage", "match"), CASES, ids=[c[0] for c in CASES])
def test_score_refuses_a_damaged_run_folder(
    default_run, tmp_path, capsys, name, damage, match
) -> None:  # type: ignore[no-untyped-def]
    run = tmp_path / "run"
    shutil.copytree(default_run, run)
    damage(run)
    assert main(["score", str(run)]) == 2
    err = capsys.readouterr().err
    assert match in err, err
    assert "Traceback" not in err
