"""What the operating system refuses reaches the user as one line naming the path and
the cause, never a traceback; a run that had started is marked failed."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

import sandbox
from sandbox.app.cli import main
from sandbox.store import folder

SMALL = {
    "feed": {"batches": 2},
    "score": {"frames": 4, "box_m": 0.005},
    "chutes": [{"kind": "straight", "width_m": 0.05, "length_m": 0.3}],
}


def _one_line(capsys: pytest.CaptureFixture[str]) -> str:
    """The one error line (``chute run`` says what it starts on a line before it)."""
    text = capsys.readouterr().err
    errors = [line for line in text.splitlines() if ": error: " in line]
    assert len(errors) == 1 and "Traceback" not in text, text
    assert text.strip().splitlines()[-1] == errors[0]
    return errors[0]


def test_an_out_folder_under_a_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "file").write_text("x")
    assert main(["run", "--out", str(tmp_path / "file" / "run"), "--quiet"]) == 2
    line = _one_line(capsys)
    assert str(tmp_path / "file") in line and "cannot be made" in line


def test_a_config_that_is_a_folder(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", str(tmp_path), "--quiet"]) == 2
    assert "is a folder, not a file" in _one_line(capsys)


def test_a_riemann_plot_into_a_missing_folder(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    plot = tmp_path / "missing" / "r.png"
    assert main(["riemann", "--left", "2-", "--right", "3-", "--plot", str(plot)]) == 2
    assert str(tmp_path / "missing") in _one_line(capsys)


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_a_read_only_output_folder(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "ro"
    out.mkdir()
    out.chmod(0o500)
    try:
        assert main(["run", "--out", str(out), "--quiet"]) == 2
        assert str(out) in _one_line(capsys)
    finally:
        out.chmod(0o700)


def test_a_disk_that_fills_during_a_run_marks_it_failed(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    path = tmp_path / "c.toml"
    path.write_text(sandbox.config.to_toml(sandbox.configure(SMALL)))
    real = folder.write_atomic

    def full(target: Path, data: bytes | str) -> None:
        if Path(target).name == "exits.csv":
            raise OSError(28, "No space left on device", str(target))
        real(target, data)

    monkeypatch.setattr(folder, "write_atomic", full)
    out = tmp_path / "run"
    assert main(["run", str(path), "--out", str(out), "--quiet", "--workers", "1"]) == 2
    line = _one_line(capsys)
    assert "No space left on device" in line and "exits.csv" in line
    manifest = folder.read_json(out / "manifest.json")
    assert manifest["status"] == "failed" and "No space left" in manifest["error"]
