"""The sandbox's fixtures: one real default run, made once per test session."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest

try:  # POSIX: the workers of pytest-xdist make the default run once between them
    import fcntl
except ImportError:  # pragma: no cover - elsewhere each worker makes its own
    fcntl = None  # type: ignore[assignment]

from sandbox.app.cli import main


@pytest.fixture(scope="session")
def default_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The README's main job: ``chute run`` with no configuration. Each process of the
    suite has its own folder to change; under pytest-xdist the run is made once, by the
    first worker to ask, and the others copy it (two runs at once on two cores took
    75-90 s each, a third of the suite's time)."""
    out = tmp_path_factory.mktemp("default") / "run"
    made = _made_once(tmp_path_factory)
    if made is None:
        assert main(["run", "--out", str(out), "--quiet"]) == 0
    else:
        shutil.copytree(made, out)
    return out


def _made_once(factory: pytest.TempPathFactory) -> Path | None:
    """The default run shared by the workers of one pytest-xdist session (None outside
    one): made under a lock in the folder the workers' own temporary folders are in."""
    if not os.environ.get("PYTEST_XDIST_WORKER") or fcntl is None:
        return None
    root = factory.getbasetemp().parent  # one session's, shared by its workers
    made = root / "default-run-shared" / "run"
    with (root / "default-run-shared.lock").open("w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # released when the file closes
        if not (made / "summary.json").is_file():  # the first worker makes it
            shutil.rmtree(made.parent, ignore_errors=True)  # a worker that died midway
            made.parent.mkdir()
            assert main(["run", "--out", str(made), "--quiet"]) == 0
    return made
