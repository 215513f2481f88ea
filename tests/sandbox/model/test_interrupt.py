"""A run stopped by a signal says so in its manifest and leaves no partial files."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from sandbox import config as cfgmod
from tests.sandbox.helpers import small_config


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
            "--checkpoint-every",
            "0.2",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    manifest = out / "manifest.json"
    # a chute's first checkpoint shows its loop is running (not a clock guess): the
    # signal then lands inside the simulation, which takes tens of seconds
    deadline = time.monotonic() + 120
    while not list(out.glob("checkpoints/*.state.npz")) and time.monotonic() < deadline:
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.05)
    assert list(out.glob("checkpoints/*.state.npz")), "the run never reached its loop"
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    lines = err.decode().strip().splitlines()
    assert lines[-1] == f"chute run: interrupted; continue it with: chute run --resume {out}"
    assert "Traceback" not in err.decode() and "Exception ignored" not in err.decode()
    data = json.loads(manifest.read_text())
    assert data["status"] == "interrupted"
    assert data["end"] is not None
    assert not (out / "exits.csv").exists()  # never a half-written results file
    assert not list(out.glob(".*.tmp"))


@pytest.mark.filterwarnings("ignore::pytest.PytestUnraisableExceptionWarning")  # pymunk drops it
def test_a_signal_landing_inside_a_pymunk_callback_still_stops_the_run(monkeypatch) -> None:
    """pymunk prints and drops an exception raised in a Python callback, so a SIGTERM
    whose handler runs inside the restitution handler would be lost and the run would
    go on to the end: the loop must raise it at its next step."""
    import os

    import numpy as np

    from sandbox.model import world
    from sandbox.model.run import simulate_chute

    original = world.set_restitution
    sent = []

    def set_and_signal(arbiter, space, log):  # type: ignore[no-untyped-def]
        original(arbiter, space, log)
        if not sent:
            sent.append(True)
            os.kill(os.getpid(), signal.SIGTERM)  # its handler runs here, in the callback

    monkeypatch.setattr(world, "set_restitution", set_and_signal)
    cfg = small_config()
    from sandbox.model.stop import Terminated, sigterm_raises

    with sigterm_raises(Terminated):
        with pytest.raises(Terminated):
            simulate_chute(cfg, cfg.chutes[0], np.random.default_rng(0))
    assert sent


def test_the_second_signal_of_a_pair_lands_in_the_first_clean_up_without_raising() -> None:
    """GNU ``timeout`` sends SIGTERM to the process and at once to its group: the
    second used to be raised wherever the first's exception had got to, once inside the
    run's own ``except`` before it had said "interrupted" (a manifest left "failed", in
    a loaded CI). The first signal raises, the second is absorbed, a third raises."""
    import os
    import threading

    from sandbox.model.stop import STOP, Terminated, sigterm_raises

    if threading.current_thread() is not threading.main_thread():
        pytest.skip("signal handlers live in the main thread")
    raised = []
    with sigterm_raises(Terminated):
        for k in range(3):
            try:
                os.kill(os.getpid(), signal.SIGTERM)
                time.sleep(0.05)  # time for the handler, were it not run at once
            except Terminated:
                raised.append(k)
            assert STOP.exc is Terminated
    assert raised == [0, 2]
    assert STOP.exc is None and STOP.signals == 0  # the next command starts afresh


@pytest.mark.parametrize("signalled", [True, False])
def test_a_stop_that_surfaces_as_another_error_is_an_interruption(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, signalled: bool
) -> None:
    """A SIGTERM that lands while a results file is being written raises inside the
    writer, and the file, closing, may raise its own error over it (a zip file's close
    after an interrupted write): the run is interrupted, not failed, as a sweep's
    stopped workers showed once in a loaded suite. The same error with no signal is a
    failure."""
    import os
    import threading

    from sandbox.app import experiment
    from sandbox.store.run_folder import RunFolder

    if threading.current_thread() is not threading.main_thread():
        pytest.skip("signal handlers live in the main thread")

    def writer(*args: object, **kwargs: object) -> None:
        try:
            if signalled:
                os.kill(os.getpid(), signal.SIGTERM)
                time.sleep(5)  # the handler raises here
        finally:
            raise ValueError("I/O operation on closed file")

    monkeypatch.setattr(RunFolder, "write_records", writer)
    cfg = small_config()
    out = tmp_path / "run"
    expected = KeyboardInterrupt if signalled else ValueError
    with pytest.raises(expected):
        experiment.run_experiment(cfg, out, show_progress=False, log=lambda s: None)
    data = json.loads((out / "manifest.json").read_text())
    assert data["status"] == ("interrupted" if signalled else "failed")
    assert ("error" in data) is not signalled


@pytest.mark.parametrize("when", ["complete", "interrupted"])
def test_a_stop_while_the_manifest_is_written_waits_for_it_and_is_one_line(
    when: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """A SIGTERM that comes while the final manifest is written (``timeout`` sends one
    to the whole group, so it may land anywhere) takes effect once the manifest is
    whole, and the command ends with one line, not a traceback."""
    import os

    from sandbox.app.cli import main
    from sandbox.store import folder

    path = tmp_path / "c.toml"
    path.write_text(cfgmod.to_toml(small_config()))
    real = folder.write_json
    sent: list[str] = []

    def write_and_signal(target: Path, obj: object) -> None:
        status = obj.get("status") if isinstance(obj, dict) else None
        if Path(target).name == "manifest.json" and status in ("complete", "interrupted"):
            if not sent:
                sent.append(str(status))
                os.kill(os.getpid(), signal.SIGTERM)  # held until the write is done
        real(target, obj)

    monkeypatch.setattr(folder, "write_json", write_and_signal)
    if when == "interrupted":  # a first stop, then a second one during its manifest
        from sandbox.app import experiment

        def stopped(*a: object, **k: object) -> None:
            raise KeyboardInterrupt

        monkeypatch.setattr(experiment, "simulate_all", stopped)
    out = tmp_path / "run"
    rc = main(["run", str(path), "--out", str(out), "--quiet", "--workers", "1"])
    err = capsys.readouterr().err
    assert sent == [when] and "Traceback" not in err
    assert json.loads((out / "manifest.json").read_text())["status"] == when
    lines = [line for line in err.splitlines() if "interrupted" in line]
    assert len(lines) == 1, err
    if when == "complete":
        assert rc == 143 and "the run had completed" in lines[0]
    else:
        assert rc in (130, 143) and "chute run --resume" in lines[0]


@pytest.mark.parametrize("delay_s", [0.0, 0.02, 0.2])
def test_two_sigterms_as_timeout_sends_them_leave_a_manifest_that_says_how_it_ended(
    tmp_path: Path, delay_s: float
) -> None:
    """GNU ``timeout`` sends its signal to the command and then to the whole process
    group, so the command gets two SIGTERMs; the second used to land in the first's
    clean-up (a ``Terminated`` traceback, or a manifest left ``running``). At moments
    spread over a small run, with the second ``delay_s`` after the first: the process
    ends, with one line of ours, and a manifest that says interrupted (or complete, when
    the run had ended). multiprocessing's resource tracker, which ignores SIGTERM and
    outlives the group, may add its own warning about the killed workers' semaphores."""
    import os
    import random

    cfg_path = tmp_path / "c.toml"
    cfg_path.write_text(cfgmod.to_toml(small_config()))
    rng = random.Random(int(delay_s * 1000))
    for k in range(4):
        out = tmp_path / f"run{k}"
        err_path = tmp_path / f"err{k}.txt"
        with err_path.open("wb") as err_file:
            proc = subprocess.Popen(
                [sys.executable, "-m", "sandbox", "run", str(cfg_path), "--out", str(out),
                 "--quiet", "--workers", "2"],
                stdout=subprocess.DEVNULL, stderr=err_file, start_new_session=True,
            )  # fmt: skip
        try:
            deadline = time.monotonic() + 60
            while not (out / "manifest.json").exists() and time.monotonic() < deadline:
                time.sleep(0.01)
            time.sleep(rng.uniform(0.0, 3.0))
            if proc.poll() is None:
                os.kill(proc.pid, signal.SIGTERM)
                time.sleep(delay_s)
                try:
                    os.killpg(proc.pid, signal.SIGTERM)
                except ProcessLookupError:
                    pass
            proc.wait(timeout=90)
        finally:
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
        text = err_path.read_text()
        assert "Traceback" not in text and "Terminated" not in text, text
        status = json.loads((out / "manifest.json").read_text())["status"]
        assert status in ("interrupted", "complete"), (k, status, text)
        ours = [line for line in text.splitlines() if line.startswith("chute run:")]
        if status == "interrupted":
            assert ours[-1].startswith("chute run: interrupted"), text


class _SignallingPool:
    """A pool's ``submit`` as far as :func:`submit_all` sees it, whose second call is
    interrupted by a SIGTERM (not a SIGINT: a suite started in the background of a
    script inherits SIGINT ignored, and Python keeps it so)."""

    def __init__(self) -> None:
        self.calls: list[tuple[object, ...]] = []

    def submit(self, fn: object, *args: object) -> tuple[object, ...]:
        import os

        self.calls.append((fn, *args))
        if len(self.calls) == 2:
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(0.05)  # time for the handler, were it not held
        return (fn, *args)


def test_a_stop_that_comes_while_work_is_submitted_is_raised_once_all_is_in() -> None:
    """A stop raised inside the executor's bookkeeping could leave a worker started
    but off its books, which the stop never reached and the interpreter's exit waited
    for: the submits hold a stop until they are done, then raise it."""
    import threading

    from sandbox.model.stop import sigterm_raises, submit_all

    if threading.current_thread() is not threading.main_thread():
        pytest.skip("signal handlers live in the main thread")
    pool = _SignallingPool()
    with sigterm_raises(KeyboardInterrupt), pytest.raises(KeyboardInterrupt):
        submit_all(pool, [(print, k) for k in range(4)])
    assert pool.calls == [(print, k) for k in range(4)]


def _deaf_to_sigterm(parent_pid: int) -> None:
    signal.signal(signal.SIGTERM, signal.SIG_IGN)


def _mark_and_sleep(mark: str) -> None:
    Path(mark).touch()
    time.sleep(60)


def test_a_stopped_pool_whose_worker_ignores_sigterm_is_killed_after_the_wait(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """:func:`stop_pool` sends SIGTERM; a worker that outlives it (a handler that cannot
    run inside compiled code, or none) is killed once ``STOP_WAIT_S`` is up, so no
    exit waits for it."""
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    from sandbox.model import stop

    monkeypatch.setattr(stop, "STOP_WAIT_S", 1.0)
    pool = ProcessPoolExecutor(2, mp_context=mp.get_context("spawn"),
                               initializer=_deaf_to_sigterm, initargs=(0,))  # fmt: skip
    for k in range(3):
        pool.submit(_mark_and_sleep, str(tmp_path / f"started{k}"))
    deadline = time.monotonic() + 60
    while len(list(tmp_path.glob("started*"))) < 2 and time.monotonic() < deadline:
        time.sleep(0.05)  # both workers at work, deaf to SIGTERM
    procs = mp.active_children()  # the pool's two workers
    assert len(procs) == 2
    start = time.monotonic()
    stop.stop_pool(pool, wait=True)
    took = time.monotonic() - start
    assert all(not p.is_alive() for p in procs)
    assert [p.exitcode for p in procs] == [-signal.SIGKILL] * 2, [p.exitcode for p in procs]
    assert 1.0 <= took < 6.0
