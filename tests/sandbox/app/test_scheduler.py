"""``--scheduler`` takes the one scheme supported, and a scheduler that never answers is
an error in bounded time, not a hang."""

from __future__ import annotations

import socket
import time
from pathlib import Path

import pytest

from sandbox.app import sweep as sw
from sandbox.app.cli import main
from sandbox.errors import ConfigError
from tests.helpers import EXAMPLES


@pytest.mark.parametrize(
    "address",
    ["tls://127.0.0.1:8786", "ucx://127.0.0.1:8786", "inproc://x", "foo", "tcp://", "tcp://h:0",
     "tcp://h:99999", "tcp://:8786", "tcp://h:port"],
)  # fmt: skip
def test_unsupported_addresses_are_refused_in_one_line(
    address: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    args = ["sweep", str(EXAMPLES / "sweep_geometry.toml"), "--out", str(tmp_path / "s")]
    assert main([*args, "--scheduler", address, "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [
        f"chute sweep: error: --scheduler {address!r} is not allowed: tcp://HOST:PORT "
        "(Dask's tcp scheme; tls://, ucx:// and inproc:// are not supported)"
    ]
    assert not (tmp_path / "s").exists()  # refused before any work


def test_a_scheduler_that_never_answers_times_out() -> None:
    pytest.importorskip("distributed")
    with socket.socket() as silent:  # the kernel accepts connections it never serves
        silent.bind(("127.0.0.1", 0))
        silent.listen(8)
        port = silent.getsockname()[1]
        start = time.monotonic()
        with pytest.raises(ConfigError, match="cannot reach the scheduler"):
            sw.dask_executor(f"tcp://127.0.0.1:{port}", timeout_s=2.0)
        assert time.monotonic() - start < 30
