"""``chute export --vtk``: the files read back with the library that wrote them give the
grains' positions, ids and velocities of every trajectory frame, and the walls."""

from __future__ import annotations

import re
from pathlib import Path

import meshio
import numpy as np
import pytest

import sandbox
from sandbox.app.cli import main
from sandbox.store.folder import read_trajectories

SMALL = {
    "feed": {"batches": 3},
    "score": {"frames": 4, "box_m": 0.005},
    "trajectory_interval_s": 0.05,
    "chutes": [
        {"kind": "straight", "width_m": 0.05, "length_m": 0.3},
        {"kind": "channelled", "width_m": 0.06, "channels": 3, "length_m": 0.3},
    ],
}


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("vtk") / "run"
    return sandbox.simulate(sandbox.configure(SMALL)).save(folder)


def test_every_frame_reads_back_with_its_grains(run: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    assert main(["export", str(run), "--vtk"]) == 0
    printed = capsys.readouterr().out.split()
    assert sorted(Path(p).name for p in printed) == sorted(
        f"{c}{s}" for c in ("straight", "channelled") for s in (".pvd", "_walls.vtu")
    )
    traj = read_trajectories(run / "trajectories.npz")
    for chute, cols in traj.items():
        pvd = (run / "vtk" / f"{chute}.pvd").read_text()
        entries = re.findall(r'timestep="([^"]+)" part="0" file="([^"]+)"', pvd)
        times = np.unique(cols["t"])
        assert [float(t) for t, _ in entries] == times.tolist()
        assert len(times) >= 3
        for t, name in entries:
            mesh = meshio.read(run / "vtk" / name)
            sel = cols["t"] == float(t)
            np.testing.assert_array_equal(mesh.points[:, 0], cols["x"][sel])
            np.testing.assert_array_equal(mesh.points[:, 1], cols["y"][sel])
            np.testing.assert_array_equal(mesh.point_data["grain_id"], cols["grain_id"][sel])
            np.testing.assert_array_equal(mesh.point_data["batch"], cols["batch"][sel])
            np.testing.assert_array_equal(mesh.point_data["velocity"][:, 1], cols["vy"][sel])
            assert mesh.cells[0].type == "vertex" and len(mesh.cells[0].data) == sel.sum()


def test_the_walls_read_back_as_the_geometry(run: Path) -> None:
    out = run.parent / "walls-only"
    assert main(["export", str(run), "--vtk", "--out", str(out)]) == 0
    config = sandbox.load(run / "config.toml")
    for chute in config.chutes:
        mesh = meshio.read(out / f"{chute.name}_walls.vtu")
        expected = np.concatenate([*chute.walls(), *chute.ridges()])
        np.testing.assert_array_equal(mesh.points[:, :2], expected)
        segments = sum(len(w) - 1 for w in (*chute.walls(), *chute.ridges()))
        assert mesh.cells[0].type == "line" and len(mesh.cells[0].data) == segments


def test_export_refuses_a_folder_with_files(run: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    taken = run.parent / "taken"
    taken.mkdir()
    (taken / "keep.txt").write_text("mine")
    assert main(["export", str(run), "--vtk", "--out", str(taken)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not empty" in err[0]
    assert [p.name for p in taken.iterdir()] == ["keep.txt"]
