"""The user guide's three commands for a Dask cluster, as a user types them: a
scheduler, a worker that has the toolkit installed (this environment's), and ``chute
sweep --scheduler``; on 127.0.0.1, on a free port."""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
import tomli_w

from tests.sandbox.app.test_sweep import TINY

pytest.importorskip("distributed")
BIN = Path(sys.executable).parent


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _dask() -> str:
    found = BIN / "dask" if (BIN / "dask").exists() else shutil.which("dask")
    if found is None:
        pytest.skip("no dask command in this environment")
    return str(found)


def _start(args: list[str]) -> subprocess.Popen[bytes]:
    return subprocess.Popen(
        args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True
    )


def _stop(p: subprocess.Popen[bytes]) -> None:
    if p.poll() is None:
        os.killpg(p.pid, signal.SIGTERM)
        try:
            p.wait(timeout=20)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()


def test_scheduler_worker_and_sweep_on_the_loopback(tmp_path: Path) -> None:
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    dask = _dask()
    scheduler = _start([dask, "scheduler", "--host", "127.0.0.1", "--port", str(port),
                        "--no-dashboard", "--dashboard-address", "127.0.0.1:0"])  # fmt: skip
    worker = _start([dask, "worker", address, "--nworkers", "1", "--nthreads", "1",
                     "--no-dashboard"])  # fmt: skip
    try:
        spec = tmp_path / "sweep.toml"
        spec.write_text(tomli_w.dumps({"name": "d", "base": TINY, "axes": {"feed.batches": [4]}}))
        out = tmp_path / "sweep"
        deadline = time.monotonic() + 60
        while True:  # the scheduler takes a moment to listen
            with socket.socket() as s:
                if s.connect_ex(("127.0.0.1", port)) == 0:
                    break
            assert time.monotonic() < deadline, "the scheduler never listened"
            time.sleep(0.2)
        done = subprocess.run(
            [str(BIN / "chute"), "sweep", str(spec), "--out", str(out), "--scheduler", address,
             "--quiet"],
            capture_output=True, text=True, timeout=300,
        )  # fmt: skip
        assert done.returncode == 0, done.stderr
        assert "1 runs: 1 complete" in done.stdout
        assert f"report: chute report {out}" in done.stdout
        assert "complete" in (out / "table.csv").read_text()
    finally:
        _stop(worker)
        _stop(scheduler)
