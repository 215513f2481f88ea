"""Malformed run folders given to ``chute score``: clear errors, never a traceback."""

from __future__ import annotations

import json
import shutil
from collections.abc import Callable
from pathlib import Path

import pytest

from sandbox.app.cli import main
from tests.sandbox.helpers import rerecord


def _lines(path: Path, edit: Callable[[list[str]], list[str]]) -> None:
    path.write_text("\n".join(edit(path.read_text().splitlines())) + "\n")


def _cell(lines: list[str], column: str, value: str) -> list[str]:
    head = lines[0].split(",")
    k = head.index(column)
    row = lines[1].split(",")
    row[k] = value
    return [lines[0], ",".join(row), *lines[2:]]


def _unrecorded(damage: Callable[[Path], None]) -> Callable[[Path], None]:
    """The damage done to a folder and then recorded in its manifest as if it were what
    the run wrote (a forged folder), so that the reader's own checks speak."""

    def both(d: Path) -> None:
        damage(d)
        rerecord(d)

    return both


def _stripped(d: Path) -> None:
    """The records taken out of the manifest: the checks cannot be switched off."""
    manifest = json.loads((d / "manifest.json").read_text())
    manifest.pop("files", None)
    (d / "manifest.json").write_text(json.dumps(manifest))


def _torn(d: Path) -> None:
    """exits.csv cut at a row boundary: a file that parses, with grains missing."""
    _lines(d / "exits.csv", lambda ls: ls[:60])


CASES: list[tuple[str, Callable[[Path], None], str]] = [
    ("torn at a row boundary", _torn, "exits.csv does not match its record in manifest.json"),
    ("torn rows counted", _torn, "59 rows for 4800"),
    ("edited summary", lambda d: (d / "summary.json").write_text("{}"), "torn or was changed"),
    ("manifest a list", lambda d: (d / "manifest.json").write_text("[]"), "not a JSON object"),
    ("no exits", lambda d: (d / "exits.csv").unlink(), "exits.csv is missing"),
    (
        "unrecorded no exits",
        _unrecorded(lambda d: (d / "exits.csv").unlink()),
        "does not record ['exits.csv']",
    ),
    ("records taken out", _stripped, "it records no files"),
    ("records taken out, then torn", lambda d: (_stripped(d), _torn(d)), "it records no files"),
    ("empty exits", _unrecorded(lambda d: (d / "exits.csv").write_text("")), "is empty"),
    (
        "missing column",
        _unrecorded(
            lambda d: _lines(d / "exits.csv", lambda ls: [ln.rsplit(",", 2)[0] for ln in ls])
        ),
        "missing columns ['omega']",
    ),
    (
        "non-numeric",
        _unrecorded(lambda d: _lines(d / "exits.csv", lambda ls: _cell(ls, "x", "abc"))),
        "column x: not a number",
    ),
    (
        "nan",
        _unrecorded(lambda d: _lines(d / "exits.csv", lambda ls: _cell(ls, "vy", "nan"))),
        "column vy: not finite",
    ),
    (
        "short row",
        _unrecorded(lambda d: _lines(d / "exits.csv", lambda ls: [ls[0], "1,2,3", *ls[2:]])),
        "line 2: 3 cells",
    ),
    (
        "newer version",
        lambda d: (d / "manifest.json").write_text(
            json.dumps({**json.loads((d / "manifest.json").read_text()), "format_version": 99})
        ),
        "format_version is not one this version reads",
    ),
    (
        "format_version true",
        lambda d: (d / "manifest.json").write_text(
            json.dumps({**json.loads((d / "manifest.json").read_text()), "format_version": True})
        ),
        "format_version is not one this version reads",
    ),
    (
        "edited config",
        lambda d: (d / "config.toml").write_text("seed = 2\n"),
        "config.toml does not match its record",
    ),
    (
        "bad config",
        _unrecorded(lambda d: (d / "config.toml").write_text("seed = 'one'\n")),
        "config.toml is not a configuration this toolkit reads",
    ),
    (
        "a 200 kB field",
        _unrecorded(lambda d: _lines(d / "exits.csv", lambda ls: _cell(ls, "x", "9" * 200_000))),
        "is not a readable CSV file",
    ),
]


@pytest.mark.parametrize("command", ["render", "compare", "export"])
@pytest.mark.parametrize("name", ["snapshots.npz", "trajectories.npz"])
def test_a_truncated_npz_is_a_clear_error(default_run, tmp_path, capsys, command, name) -> None:  # type: ignore[no-untyped-def]
    run = tmp_path / "run"
    shutil.copytree(default_run, run)
    _unrecorded(lambda d: (d / name).write_bytes((d / name).read_bytes()[:1000]))(run)
    args = {
        "export": [command, str(run), "--vtk"],
        "compare": [command, str(run), "--classes", "4", "--refine", "1", "--batches", "2"],
    }.get(command, [command, str(run)])
    code = main(args)
    err = capsys.readouterr().err
    assert "Traceback" not in err
    reads = {"render": "snapshots.npz", "compare": "trajectories.npz", "export": "trajectories.npz"}
    if name != reads[command]:
        assert code == 0  # a command that does not read the file is not stopped by it
    else:
        assert code == 2 and "could not be read" in err, err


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
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1
