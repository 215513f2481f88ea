"""``chute compare`` stops as run and sweep do: SIGINT or SIGTERM to its process group
ends it within seconds with no worker left; it takes its folder's lock; a quick look is
written beside a full comparison; a run that recorded a share of its grains is refused."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from sandbox.app.cli import main


def _group_alive(pgid: int) -> list[int]:
    """The processes still in the process group ``pgid``."""
    alive = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
        except OSError:
            continue
        fields = stat.rsplit(")", 1)[1].split()
        if fields[0] != "Z" and int(fields[2]) == pgid:
            alive.append(int(entry.name))
    return alive


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="reads /proc for the process group")
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_large_compare_stops_within_seconds(default_run: Path, tmp_path: Path, sig) -> None:  # type: ignore[no-untyped-def]
    run = tmp_path / "run"
    shutil.copytree(default_run, run)
    # the command as ``chute`` runs it from a terminal, where Ctrl-C reaches it (started
    # in the background of a script, as a CI may start the suite, it inherits SIGINT
    # ignored, keeps it so, and rightly runs on), with a dump of its threads on SIGUSR1,
    # sent should it outlive the stop: a failure says where it waits
    boot = (
        "import faulthandler, signal, sys; signal.signal(signal.SIGINT, "
        "signal.default_int_handler); faulthandler.register(signal.SIGUSR1, "
        "all_threads=True); from sandbox.app.cli import main; sys.exit(main(sys.argv[1:]))"
    )
    p = subprocess.Popen(
        [sys.executable, "-c", boot, "compare", str(run), "--classes", "128", "--refine", "8"],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True,
    )  # fmt: skip
    try:
        time.sleep(8)  # the workers are spawned and at work
        assert p.poll() is None, "the compare ended before it was stopped"
        os.killpg(p.pid, sig)
        start = time.monotonic()
        try:
            p.wait(timeout=30)
        except subprocess.TimeoutExpired:
            os.kill(p.pid, signal.SIGUSR1)
            time.sleep(1)
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()
            pytest.fail(
                "still running 30 s after the stop:\n" + p.stderr.read().decode(errors="replace")
            )  # type: ignore[union-attr]
        took = time.monotonic() - start
        deadline = time.monotonic() + 5
        while _group_alive(p.pid) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert took < 5, took
        assert _group_alive(p.pid) == []
        assert "interrupted" in p.stderr.read().decode()  # type: ignore[union-attr]
        assert not (run / "compare.json").exists()
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()
        p.stderr.close()  # type: ignore[union-attr]


def test_a_quick_look_is_written_beside_a_full_comparison(
    default_run: Path, tmp_path: Path
) -> None:  # type: ignore[no-untyped-def]
    run = tmp_path / "run"
    shutil.copytree(default_run, run)
    (run / "compare.json").write_text('{"full": true}')
    args = ["compare", str(run), "--batches", "2", "--classes", "4", "--refine", "1"]
    assert main(args) == 0
    assert json.loads((run / "compare.json").read_text()) == {"full": True}  # kept
    quick = json.loads((run / "compare_first2.json").read_text())
    assert all(c.get("batches", 2) == 2 for c in quick["chutes"].values())
    assert (run / "compare_first2_straight.png").is_file()


def test_a_compare_waits_for_no_one_and_is_refused_while_another_writes(
    default_run: Path, tmp_path: Path, capsys
) -> None:  # type: ignore[no-untyped-def]
    from sandbox.store.folder import lock_folder, unlock_folder

    run = tmp_path / "run"
    shutil.copytree(default_run, run)
    holder = subprocess.Popen(
        [sys.executable, "-c", "import sys, time; from sandbox.store.folder import "
         "lock_folder; lock_folder(sys.argv[1]); print('held', flush=True); time.sleep(30)",
         str(run)], stdout=subprocess.PIPE,
    )  # fmt: skip
    try:
        assert holder.stdout is not None and holder.stdout.readline().strip() == b"held"
        assert main(["compare", str(run), "--batches", "2"]) == 2
        assert "being written by another chute command" in capsys.readouterr().err
    finally:
        holder.kill()
        holder.wait()
        holder.stdout.close()  # type: ignore[union-attr]
    lock_folder(run)  # free again once the other has gone
    unlock_folder(run)


def test_a_run_that_recorded_a_share_of_its_grains_is_refused(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    import sandbox

    config = sandbox.configure(trajectory_every_grain=7, feed={"batches": 3},
                               score={"frames": 4, "box_m": 0.005},
                               chutes=[{"kind": "straight", "width_m": 0.05,
                                        "length_m": 0.3}])  # fmt: skip
    run = sandbox.simulate(config).save(tmp_path / "run")
    assert main(["compare", str(run)]) == 2
    err = capsys.readouterr().err
    assert "one grain in 7" in err and not (run / "compare.json").exists()


def _bytes_of(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in folder.rglob("*") if p.is_file()}


def test_a_folder_that_cannot_be_written_is_refused_before_the_work_and_out_writes_elsewhere(
    default_run: Path, tmp_path: Path, capsys, monkeypatch
) -> None:  # type: ignore[no-untyped-def]
    import sandbox.compare.models as models

    run = tmp_path / "run"
    shutil.copytree(default_run, run)
    before = _bytes_of(run)
    real_access = os.access
    # the run folder as a user without write access sees it (the suite may run as root,
    # for whom chmod does not refuse)
    monkeypatch.setattr(os, "access", lambda p, mode: False if Path(p) == run and mode == os.W_OK
                        else real_access(p, mode))  # fmt: skip
    started = []
    real_compare = models.compare_models
    monkeypatch.setattr(models, "compare_models",
                        lambda *a, **k: started.append(1) or real_compare(*a, **k))  # fmt: skip
    assert main(["compare", str(run), "--batches", "2"]) == 2
    err = capsys.readouterr().err
    assert "is not writable" in err and "--out DIR" in err and not started
    out = tmp_path / "elsewhere" / "cmp"
    assert main(["compare", str(run), "--batches", "2", "--out", str(out)]) == 0
    assert started and _bytes_of(run) == before
    written = json.loads((out / "compare_first2.json").read_text())
    assert set(written["chutes"]) == set(json.loads((run / "summary.json").read_text())["chutes"])
    assert sorted(p.name for p in out.glob("compare_first2_*.png"))
    (tmp_path / "a-file").write_text("x")
    assert main(["compare", str(run), "--batches", "2", "--out", str(tmp_path / "a-file")]) == 2
    assert "--out" in capsys.readouterr().err
