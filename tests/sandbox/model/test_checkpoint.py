"""Checkpoints and ``chute run --resume``: nothing lost, nothing counted twice."""

from __future__ import annotations

import dataclasses
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from sandbox import config as cfgmod
from sandbox.app.cli import main
from sandbox.app.experiment import run_experiment
from sandbox.config import ExperimentConfig, FeedConfig, ScoreConfig
from sandbox.errors import ResultsError
from sandbox.geometry import StraightChute
from sandbox.model.run import simulate_chute
from sandbox.model.state import load_state
from sandbox.store.folder import read_exits, read_json


def _config(batches: int = 6, length_m: float = 0.3) -> ExperimentConfig:
    return dataclasses.replace(
        ExperimentConfig(),
        name="ck",
        snapshot_times_s=(0.1,),
        feed=dataclasses.replace(FeedConfig(), batches=batches),
        score=ScoreConfig(frames=4, box_m=0.005),
        chutes=(StraightChute(name="s", width_m=0.08, length_m=length_m),),
    )


def _same_exits(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> bool:
    return all(np.array_equal(a[k], b[k]) for k in a)


def test_taking_checkpoints_does_not_change_the_run() -> None:
    cfg = _config()
    blobs: list[bytes] = []
    plain = simulate_chute(cfg, cfg.chutes[0], np.random.default_rng(4))
    ck = simulate_chute(
        cfg,
        cfg.chutes[0],
        np.random.default_rng(4),
        checkpoint=blobs.append,
        checkpoint_every_s=0.0,  # at every chance: every 512 steps
    )
    assert len(blobs) > 5
    assert _same_exits(plain.exits, ck.exits)


def test_resuming_from_a_checkpoint_continues_the_records() -> None:
    cfg = _config()
    blobs: list[bytes] = []
    whole = simulate_chute(
        cfg, cfg.chutes[0], np.random.default_rng(4), checkpoint=blobs.append, checkpoint_every_s=0
    )

    # a checkpoint in the middle of the flow: about half the grains out
    def rows(b: bytes) -> list[np.ndarray]:
        return load_state(b, cfg, cfg.chutes[0]).rows

    blob = min(blobs, key=lambda b: abs(len(rows(b)) - whole.exited / 2))
    before = {int(r[0]) for r in rows(blob)}
    assert 0.3 * whole.exited < len(before) < 0.7 * whole.exited
    resumed = simulate_chute(cfg, cfg.chutes[0], np.random.default_rng(999), resume=blob)
    ids = resumed.exits["grain_id"].astype(int)
    # no duplicates, no gaps: every grain that entered left exactly once
    assert len(ids) == len(set(ids)) == resumed.entered == whole.entered
    assert set(ids) == set(range(whole.entered))
    assert resumed.invariants["resumed"] == 1
    # the records from before the checkpoint are the unbroken run's, bit for bit
    rows_whole = {int(g): i for i, g in enumerate(whole.exits["grain_id"])}
    rows_res = {int(g): i for i, g in enumerate(resumed.exits["grain_id"])}
    for g in before:
        assert all(
            whole.exits[k][rows_whole[g]] == resumed.exits[k][rows_res[g]] for k in whole.exits
        )
    # after it, the same flow: the exit times agree in distribution (same grains, same
    # releases); bit-identity is not promised (the space is rebuilt from the checkpoint's data)
    t_w = np.sort(whole.exits["t"])
    t_r = np.sort(resumed.exits["t"])
    assert np.max(np.abs(t_w - t_r)) < 0.05 * (t_w[-1] - t_w[0])


def test_kill_a_run_then_resume_it(tmp_path: Path) -> None:
    """SIGKILL ``chute run`` after its first checkpoint; ``chute run --resume`` completes
    it with every grain leaving exactly once."""
    cfg = _config(batches=14, length_m=0.6)
    path = tmp_path / "c.toml"
    path.write_text(cfgmod.to_toml(cfg))
    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "sandbox", "run", str(path), "--out", str(out)]
    cmd += ["--checkpoint-every", "0.3", "--workers", "1", "--quiet"]
    log = tmp_path / "stderr.txt"
    state = out / "checkpoints" / "s.state.npz"
    with log.open("wb") as err:
        proc = subprocess.Popen(cmd, start_new_session=True, stdout=subprocess.DEVNULL, stderr=err)
    deadline = time.time() + 120
    while time.time() < deadline and not state.exists():
        assert proc.poll() is None, log.read_text()
        time.sleep(0.05)
    assert state.exists(), "no checkpoint was written in time"
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    assert read_json(out / "manifest.json")["status"] == "running"
    assert not (out / "exits.csv").exists()  # nothing half-done looks complete
    assert main(["run", "--resume", str(out), "--quiet"]) == 0
    manifest = read_json(out / "manifest.json")
    assert manifest["status"] == "complete"
    assert manifest["resumed"][0]["after"] == "running"
    ex = read_exits(out / "exits.csv")["s"]
    summary = read_json(out / "summary.json")["chutes"]["s"]
    ids = ex["grain_id"].astype(int)
    assert len(ids) == len(set(ids)) == summary["entered"] == summary["exited"]
    assert summary["invariants"]["resumed"] == 1
    assert not (out / "checkpoints").exists()  # removed once every result is written


def test_resume_refuses_what_cannot_be_resumed(tmp_path: Path) -> None:
    cfg = _config()
    out = tmp_path / "done"
    run_experiment(cfg, out, workers=1, show_progress=False)
    from sandbox.app.experiment import resume_run

    with pytest.raises(ResultsError, match="is complete: there is nothing to resume"):
        resume_run(out)
    assert main(["run", "--resume", str(out), "--seed", "3"]) == 2
