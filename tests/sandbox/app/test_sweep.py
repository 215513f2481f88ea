"""Sweeps: parsing, hashing, parallel = serial, resuming after a kill, Dask."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from sandbox import config as cfgmod
from sandbox.app import sweep as sw
from sandbox.app.cli import main
from sandbox.errors import ConfigError, ResultsError
from sandbox.store.run_folder import folder_status

TINY = {
    "name": "tiny",
    "snapshot_times_s": [0.1],
    "trajectory_interval_s": 0.02,
    "feed": {"batches": 6},
    "score": {"frames": 4, "box_m": 0.005},
    "physics": {"t_max_s": 1.0},
    "chutes": [
        {"kind": "straight", "width_m": 0.06, "length_m": 0.2},
        {
            "kind": "tapered",
            "width_m": 0.06,
            "outlet_width_m": 0.04,
            "length_m": 0.2,
            "taper_start_m": 0.05,
            "taper_end_m": 0.15,
        },
    ],
}


def tiny_sweep(**top: object) -> sw.Sweep:
    data = {
        "name": "t",
        "base": TINY,
        "axes": {"physics": {"restitution_grain_grain": [0.1, 0.6]}, "feed.batches": [4, 6]},
        **top,
    }
    return sw.from_dict(data)


def test_product_points_settings_and_seeds() -> None:
    s = tiny_sweep(replicates=2)
    pts = s.points()
    assert len(pts) == 8
    assert s.keys == ("physics.restitution_grain_grain", "feed.batches")
    combos = {(p.config.physics.restitution_grain_grain, p.config.feed.batches) for p in pts}
    assert combos == {(0.1, 4), (0.1, 6), (0.6, 4), (0.6, 6)}
    # replicate r has one seed at every point (common random numbers), and seeds differ by r
    seeds = {(p.replicate, p.config.seed) for p in pts}
    assert len(seeds) == 2
    assert len({p.key for p in pts}) == 8
    assert sw.replicate_seed(1, 0) != sw.replicate_seed(1, 1)


def test_hash_is_a_function_of_the_resolved_config() -> None:
    a = tiny_sweep().points()
    b = tiny_sweep().points()
    assert [p.key for p in a] == [p.key for p in b]
    # the same configuration reached through different spellings hashes the same
    flat = sw.from_dict(
        {"base": TINY, "points": [{"physics.restitution_grain_grain": 0.1, "feed.batches": 4}]}
    ).points()[0]
    assert flat.key == a[0].key
    changed = cfgmod.to_dict(a[0].config)
    changed["physics"]["dt_s"] = 1e-5
    assert sw.config_hash(cfgmod.from_dict(changed)) != a[0].key


def test_points_list_and_chute_settings() -> None:
    s = sw.from_dict(
        {
            "base": TINY,
            "points": [
                {
                    "chutes": [
                        {"kind": "straight", "name": "wide", "width_m": 0.08, "length_m": 0.2}
                    ]
                },
                {"chutes.tapered.outlet_width_m": 0.03},
                {"chutes.*.length_m": 0.25},
            ],
        }
    )
    p0, p1, p2 = s.points()
    assert [c.name for c in p0.config.chutes] == ["wide"]
    assert p0.labels == {"chutes": "wide"}
    assert p1.config.chutes[1].outlet_width_m == 0.03
    assert all(c.length_m == 0.25 for c in p2.config.chutes)


@pytest.mark.parametrize(
    ("data", "needle"),
    [
        (
            {"axes": {"physics.restitution_grain_grain": 0.4}},
            "axes.physics.restitution_grain_grain",
        ),
        ({"axes": {"physics.restitution_grain_grain": [1.5]}}, "physics.restitution_grain_grain"),
        ({"axes": {"physics.typo": [1.0]}}, "physics.typo is not a known key"),
        ({"axes": {"chutes.nosuch.width_m": [0.1]}}, "chutes.nosuch.width_m"),
        ({"axes": {"x": [1]}, "points": [{}]}, "not both"),
        ({"replicates": 0}, "replicates"),
        ({"axes": {"feed.batches": [4, 4]}}, "same configuration"),
        ({"colour": "red"}, "colour is not a known sweep key"),
    ],
)
def test_bad_sweeps_name_the_key(data: dict, needle: str) -> None:
    with pytest.raises(ConfigError, match=needle.replace(".", r"\.")):
        sw.from_dict({"base": TINY, **data})


def _exits(out: Path) -> dict[str, bytes]:
    return {d.name: (d / "exits.csv").read_bytes() for d in sorted((out / "runs").iterdir())}


def _score_cells(out: Path) -> list[tuple]:
    keep = ("run", "chute", "status", *sw.SCORE_COLUMNS, *sw.COUNT_COLUMNS)
    return sorted(tuple(r[k] for k in keep) for r in sw.read_table(out / "table.csv"))


@pytest.fixture(scope="module")
def serial_sweep(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("sweep") / "serial"
    done = sw.run_sweep(tiny_sweep(), out, workers=1, progress=False)
    assert (done.total, done.complete, done.failed) == (4, 4, 0)
    return out


def test_parallel_sweep_equals_serial(serial_sweep: Path, tmp_path: Path) -> None:
    par = tmp_path / "par"
    done = sw.run_sweep(tiny_sweep(), par, workers=2, progress=False)
    assert done.complete == 4
    assert _exits(par) == _exits(serial_sweep)
    assert _score_cells(par) == _score_cells(serial_sweep)
    rows = sw.read_table(par / "table.csv")
    assert len(rows) == 8  # 4 runs x 2 chutes
    assert {r["status"] for r in rows} == {"complete"}


def test_resume_skips_complete_and_redoes_the_rest(serial_sweep: Path, tmp_path: Path) -> None:
    import shutil

    out = tmp_path / "resume"
    shutil.copytree(serial_sweep, out)
    runs = sorted((out / "runs").iterdir())
    stamps = {d.name: (d / "manifest.json").read_bytes() for d in runs}
    # one run interrupted, one half-written (no manifest at all)
    man = runs[0] / "manifest.json"
    man.write_text(man.read_text().replace('"complete"', '"interrupted"'))
    (runs[1] / "manifest.json").unlink()
    done = sw.run_sweep(tiny_sweep(), out, workers=1, progress=False)
    assert (done.skipped, done.complete) == (2, 4)
    for d in runs[2:]:
        assert (d / "manifest.json").read_bytes() == stamps[d.name]  # not redone
    assert _exits(out) == _exits(serial_sweep)  # redone runs reproduce bit for bit


def test_a_hash_never_holds_another_config(serial_sweep: Path, tmp_path: Path) -> None:
    import shutil

    out = tmp_path / "tampered"
    shutil.copytree(serial_sweep, out)
    d = sorted((out / "runs").iterdir())[0]
    cfg = d / "config.toml"
    text = cfg.read_text()
    assert "dt_s = 0.0\n" in text  # the tampering below must change something
    cfg.write_text(text.replace("dt_s = 0.0\n", "dt_s = 1e-05\n"))
    with pytest.raises(ResultsError, match="different configuration"):
        sw.run_sweep(tiny_sweep(), out, workers=1, progress=False)


def test_another_sweep_into_the_same_folder_is_refused(serial_sweep: Path) -> None:
    with pytest.raises(ResultsError, match="different sweep"):
        sw.run_sweep(tiny_sweep(replicates=2), serial_sweep, workers=1, progress=False)


def test_a_run_that_cannot_be_scored_is_recorded_with_why(tmp_path: Path) -> None:
    # with t_max_s = 0.05 no grain reaches the exit, so that run cannot be scored: it
    # completes (its records are kept) and the table says why its scores are empty
    s = sw.from_dict(
        {
            "base": {**TINY, "snapshot_times_s": [0.01]},
            "axes": {"physics.t_max_s": [0.05, 1.0]},
        }
    )
    done = sw.run_sweep(s, tmp_path / "f", workers=2, progress=False)
    rows = {r["physics.t_max_s"]: r for r in sw.read_table(tmp_path / "f" / "table.csv")}
    assert rows["0.05"]["status"] == "complete"
    assert "fewer than 2 exit records" in rows["0.05"]["error"]
    assert rows["0.05"]["yield_loss"] == ""
    assert rows["1"]["status"] == "complete" and rows["1"]["yield_loss"] != ""
    assert (done.complete, done.failed) == (2, 0)


def _start_until_one_completes(
    tmp_path: Path, workers: int
) -> tuple[subprocess.Popen[bytes], Path, Path, dict[str, bytes]]:
    """Start ``chute sweep`` of four runs in its own process group; return when one run
    has completed, with the manifests of the complete runs."""
    import tomli_w

    spec = tmp_path / "sweep.toml"
    spec.write_text(
        tomli_w.dumps(
            {
                "name": "k",
                "base": TINY,
                "axes": {"physics.restitution_grain_grain": [0.1, 0.3, 0.5, 0.7]},
            }
        )
    )
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "sandbox", "sweep", str(spec), "--out", str(out)]
    cmd += ["--workers", str(workers), "--quiet"]
    log = tmp_path / "stderr.txt"
    with log.open("wb") as err:
        proc = subprocess.Popen(cmd, start_new_session=True, stdout=subprocess.DEVNULL, stderr=err)
    deadline = time.time() + 120
    first: dict[str, bytes] = {}
    while time.time() < deadline and not first:
        time.sleep(0.2)
        if (out / "runs").exists():
            for d in (out / "runs").iterdir():
                if folder_status(d) == "complete":
                    first[d.name] = (d / "manifest.json").read_bytes()
        assert proc.poll() is None, log.read_text()
    assert first, "no run completed in time"
    return proc, spec, out, first


def _resume_and_check(spec: Path, out: Path, first: dict[str, bytes]) -> None:
    assert main(["sweep", str(spec), "--out", str(out), "--quiet"]) == 0
    for name, manifest in first.items():
        assert (out / "runs" / name / "manifest.json").read_bytes() == manifest  # not redone
    rows = sw.read_table(out / "table.csv")
    assert {r["status"] for r in rows} == {"complete"}
    assert len({r["run"] for r in rows}) == 4
    assert list(out.rglob("*.tmp")) == []


def test_kill_midway_then_resume(tmp_path: Path) -> None:
    """SIGKILL the whole sweep (process group) after the first run completes; the re-run
    completes the sweep without redoing finished runs, and every file reads back."""
    proc, spec, out, first = _start_until_one_completes(tmp_path, workers=1)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    statuses = [folder_status(d) for d in (out / "runs").iterdir()]
    assert statuses.count("complete") < 4
    _resume_and_check(spec, out, first)


def test_sigterm_stops_the_pool_and_marks_runs_interrupted(tmp_path: Path) -> None:
    proc, spec, out, first = _start_until_one_completes(tmp_path, workers=2)
    proc.send_signal(signal.SIGTERM)  # the parent only: it must stop its workers
    assert proc.wait(timeout=60) == 130
    statuses = {d.name: folder_status(d) for d in (out / "runs").iterdir()}
    # a run stopped between making its folder and writing its manifest has none
    # ("missing"): nothing in it reads as complete, and the sweep redoes it
    assert set(statuses.values()) <= {"complete", "interrupted", "missing"}
    assert list(statuses.values()).count("complete") < 4  # stopped before the end
    _resume_and_check(spec, out, first)
    from sandbox.store.folder import read_json

    for name, status in statuses.items():  # continued from their checkpoints, not redone
        if status == "interrupted":
            manifest = read_json(out / "runs" / name / "manifest.json")
            assert manifest["resumed"][0]["after"] == "interrupted"


def test_dask_local_cluster_gives_the_process_pool_table(
    serial_sweep: Path, tmp_path: Path
) -> None:
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        dashboard_address=None,
        # the scheduler's HTTP routes bind 8787 even with no dashboard: a free port, so
        # that the Dask tests can run side by side
        scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
    ) as cluster:
        os.environ[sw.SCHEDULER_ENV] = cluster.scheduler_address
        try:
            spec = tmp_path / "sweep.toml"
            import tomli_w

            spec.write_text(
                tomli_w.dumps(
                    sw.from_dict(
                        {
                            "name": "t",
                            "base": TINY,
                            "axes": {
                                "physics": {"restitution_grain_grain": [0.1, 0.6]},
                                "feed.batches": [4, 6],
                            },
                        }
                    ).source
                )
            )
            out = tmp_path / "dask"
            assert main(["sweep", str(spec), "--out", str(out), "--quiet"]) == 0
        finally:
            del os.environ[sw.SCHEDULER_ENV]
    assert _exits(out) == _exits(serial_sweep)
    assert _score_cells(out) == _score_cells(serial_sweep)


def test_unreachable_scheduler_is_a_clear_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    pytest.importorskip("distributed")
    import tomli_w

    spec = tmp_path / "s.toml"
    spec.write_text(tomli_w.dumps({"base": TINY, "axes": {"feed.batches": [4]}}))
    code = main(
        [
            "sweep",
            str(spec),
            "--out",
            str(tmp_path / "o"),
            "--scheduler",
            "tcp://127.0.0.1:9",
            "--quiet",
        ]
    )
    assert code == 2
    assert "cannot reach the scheduler" in capsys.readouterr().err
