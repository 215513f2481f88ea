"""Degenerate but valid runs score, or say why: one row released at once leaves in one
instant, which no line-scan frame can hold; the run completes and keeps its records."""

from __future__ import annotations

from pathlib import Path

import pytest

from sandbox.app.cli import main
from sandbox.store.folder import read_exits, read_json

ONE_ROW = """
snapshot_times_s = [0.1, 2.5]
[feed]
batches = 1
v_fluctuation_m_s = 0.0
u_fluctuation_m_s = 0.0
[[chutes]]
kind = "straight"
name = "s"
width_m = 0.05
length_m = 0.3
"""


def test_a_single_row_completes_and_says_why_it_is_not_scored(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "one-row.toml"
    path.write_text(ONE_ROW)
    out = tmp_path / "run"
    assert main(["run", str(path), "--out", str(out), "--quiet"]) == 0
    printed = capsys.readouterr().out
    assert read_json(out / "manifest.json")["status"] == "complete"
    chute = read_json(out / "summary.json")["chutes"]["s"]
    assert chute["exited"] == chute["entered"] == 25
    assert chute["scores"] is None
    assert "time span" in chute["score_error"]  # every grain left at the same instant
    assert chute["snapshots_missing_s"] == [2.5]  # asked for, after the run had ended
    assert "s: not scored: " in printed and "no snapshot at 2.5 s" in printed
    ex = read_exits(out / "exits.csv")["s"]
    assert len(ex["t"]) == 25 and float(ex["t"].max() - ex["t"].min()) < 1e-9
    # the other commands read such a folder too
    assert main(["render", str(out)]) == 0
    assert main(["report", str(out)]) == 2  # nothing to report, said in one line
    assert "no complete run with a scored chute" in capsys.readouterr().err
