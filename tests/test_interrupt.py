"""A run stopped by a signal says so in its manifest and leaves no partial files."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

from sandbox import config as cfgmod

from .conftest import small_config


def test_sigterm_marks_the_run_interrupted(tmp_path: Path) -> None:
    cfg = small_config()
    cfg_path = tmp_path / "c.toml"
    cfg_path.write_text(cfgmod.to_toml(cfg).replace("batches = 2", "batches = 200"))
    out = tmp_path / "run"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "sandbox",
            "run",
            str(cfg_path),
            "--out",
            str(out),
            "--quiet",
            "--workers",
            "1",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    manifest = out / "manifest.json"
    deadline = time.monotonic() + 60
    while not manifest.is_file() and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(0.5)  # well inside the simulation, which takes tens of seconds
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    data = json.loads(manifest.read_text())
    assert data["status"] == "interrupted"
    assert data["end"] is not None
    assert not (out / "exits.csv").exists()  # never a half-written results file
    assert not list(out.glob(".*.tmp"))
