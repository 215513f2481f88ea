"""A run folder from someone else: no file of it is followed as a link, whatever its
manifest says; errors never echo what a file holds; the records cannot be switched off;
and a run is resumed only under the configuration it started with."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

import sandbox
from sandbox.app.cli import main
from sandbox.errors import ResultsError
from tests.sandbox.helpers import rerecord

SMALL = {
    "feed": {"batches": 3},
    "score": {"frames": 4, "box_m": 0.005},
    "chutes": [{"kind": "straight", "name": "s", "width_m": 0.05, "length_m": 0.3}],
}
SECRET = 'api_token = "s3cr3t-value"\n'

READERS = {
    "score": lambda d: ["score", str(d)],
    "render": lambda d: ["render", str(d)],
    "report": lambda d: ["report", str(d)],
    "export": lambda d: ["export", str(d), "--vtk", "--out", str(d.parent / "vtk")],
    "compare": lambda d: ["compare", str(d), "--classes", "4", "--refine", "1", "--batches", "2"],
}


@pytest.fixture(scope="module")
def saved(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return sandbox.simulate(sandbox.configure(SMALL)).save(tmp_path_factory.mktemp("r") / "run")


def _linked(saved: Path, tmp_path: Path, name: str, rerecorded: bool) -> Path:
    run = tmp_path / "run"
    shutil.copytree(saved, run)
    secret = tmp_path / "secret.toml"
    secret.write_text(SECRET)
    (run / name).unlink()
    (run / name).symlink_to(secret)
    if rerecorded:  # the manifest made to agree with the link's target
        rerecord(run)
    return run


@pytest.mark.parametrize("rerecorded", [False, True], ids=["recorded", "rerecorded"])
@pytest.mark.parametrize("reader", list(READERS))
@pytest.mark.parametrize(
    "name", ["config.toml", "exits.csv", "summary.json", "snapshots.npz", "trajectories.npz"]
)
def test_a_linked_file_is_never_read_nor_echoed(saved, tmp_path, capsys, name, reader,
                                               rerecorded) -> None:  # type: ignore[no-untyped-def]  # fmt: skip
    run = _linked(saved, tmp_path, name, rerecorded)
    assert main(READERS[reader](run)) == 2
    err = capsys.readouterr().err
    assert "s3cr3t" not in err and "api_token" not in err, err
    assert len(err.strip().splitlines()) == 1, err


@pytest.mark.parametrize(
    "name", ["config.toml", "exits.csv", "summary.json", "snapshots.npz", "trajectories.npz"]
)
def test_load_result_refuses_a_linked_file(saved, tmp_path, name) -> None:  # type: ignore[no-untyped-def]
    run = _linked(saved, tmp_path, name, rerecorded=True)
    with pytest.raises(ResultsError) as err:
        sandbox.load_result(run)
    assert "s3cr3t" not in str(err.value)


def test_a_config_that_fails_its_checks_is_named_not_echoed(saved, tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    run = tmp_path / "run"
    shutil.copytree(saved, run)
    (run / "config.toml").write_text(SECRET)
    rerecord(run)
    assert main(["score", str(run)]) == 2
    err = capsys.readouterr().err
    assert "config.toml is not a configuration this toolkit reads" in err
    assert "s3cr3t" not in err and "api_token" not in err


def test_a_complete_manifest_records_config_toml(saved) -> None:  # type: ignore[no-untyped-def]
    files = json.loads((saved / "manifest.json").read_text())["files"]
    assert {"config.toml", "exits.csv", "summary.json", "snapshots.npz", "trajectories.npz"} <= set(
        files
    )


def test_an_edited_config_is_refused_as_changed(saved, tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    run = tmp_path / "run"
    shutil.copytree(saved, run)
    text = (run / "config.toml").read_text().replace("seed = 1", "seed = 2")
    (run / "config.toml").write_text(text)
    assert main(["score", str(run)]) == 2
    assert "config.toml does not match its record" in capsys.readouterr().err


def test_resume_under_an_edited_configuration_is_refused(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    """A killed run (its manifest ``running``) whose config.toml was edited: resumed,
    it would mix results of two configurations."""
    config = sandbox.configure(SMALL, physics={"restitution_grain_grain": 0.4})
    out = tmp_path / "run"
    assert main(["run", _write(tmp_path, config), "--out", str(out), "--quiet"]) == 0
    manifest = json.loads((out / "manifest.json").read_text())
    manifest.update(status="running")
    manifest.pop("files")
    (out / "manifest.json").write_text(json.dumps(manifest))
    text = (out / "config.toml").read_text()
    assert "restitution_grain_grain = 0.4" in text
    (out / "config.toml").write_text(text.replace("restitution_grain_grain = 0.4",
                                                  "restitution_grain_grain = 0.9"))  # fmt: skip
    assert main(["run", "--resume", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "is not the configuration the run started under" in err
    assert json.loads((out / "manifest.json").read_text())["status"] == "running"  # untouched


def _write(tmp_path: Path, config: sandbox.ExperimentConfig) -> str:
    path = tmp_path / "c.toml"
    path.write_text(sandbox.config.to_toml(config))
    return str(path)
