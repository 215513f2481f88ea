"""Two commands never write one folder at once, and killing only the parent of a run
ends its workers."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from sandbox import config as cfgmod
from sandbox.app.cli import main
from sandbox.store.folder import lock_folder, unlock_folder
from tests.helpers import EXAMPLES
from tests.sandbox.helpers import small_config


def test_a_second_run_into_a_folder_being_written_is_refused(tmp_path: Path) -> None:
    out = tmp_path / "run"
    out.mkdir()
    lock_folder(out)  # as a first `chute run --out run` holds it, before any file
    try:
        path = tmp_path / "c.toml"
        path.write_text(cfgmod.to_toml(small_config()))
        done = subprocess.run(
            [sys.executable, "-m", "sandbox", "run", str(path), "--out", str(out), "--quiet"],
            capture_output=True, text=True, timeout=120,
        )  # fmt: skip
    finally:
        unlock_folder(out)
    assert done.returncode == 2
    assert done.stderr.strip().splitlines()[-1] == (
        f"chute run: error: {out} is being written by another chute command: wait for it "
        "to end, or choose another folder"
    )
    assert list(out.iterdir()) == []  # nothing of the second run


def test_a_second_sweep_into_a_folder_being_written_is_refused(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    out = tmp_path / "sweep"
    out.mkdir()
    done = subprocess.Popen(
        [sys.executable, "-c",
         "import pathlib, time; from sandbox.store import folder; "
         f"folder.lock_folder(pathlib.Path({str(out)!r})); "
         "print('held', flush=True); time.sleep(60)"],
        stdout=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        assert done.stdout is not None and done.stdout.readline().strip() == "held"
        args = ["sweep", str(EXAMPLES / "sweep_geometry.toml"), "--out", str(out), "--quiet"]
        assert main(args) == 2
        assert "is being written by another chute command" in capsys.readouterr().err
        assert not (out / "table.csv").exists()
    finally:
        done.kill()
        done.communicate()


def _session(sid: int) -> list[int]:
    """The live processes of session ``sid``."""
    out = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[3]) == sid and fields[0] != "Z":
                out.append(int(entry.name))
    return out


def test_killing_only_the_parent_ends_its_workers(tmp_path: Path) -> None:
    cfg = small_config()
    path = tmp_path / "c.toml"
    path.write_text(cfgmod.to_toml(cfg).replace("batches = 2", "batches = 300"))
    out = tmp_path / "run"
    proc = subprocess.Popen(
        [sys.executable, "-m", "sandbox", "run", str(path), "--out", str(out), "--quiet",
         "--workers", "2", "--checkpoint-every", "0.2"],
        start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    deadline = time.monotonic() + 120
    while not list(out.glob("checkpoints/*.state.npz")) and time.monotonic() < deadline:
        assert proc.poll() is None
        time.sleep(0.05)
    assert len(_session(proc.pid)) >= 3  # the parent, its two workers (and a resource tracker)
    os.kill(proc.pid, signal.SIGKILL)  # the parent only, not its process group
    proc.wait()
    deadline = time.monotonic() + 30
    while _session(proc.pid) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert _session(proc.pid) == []
