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


@pytest.fixture(scope="module")
def rice_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    config = sandbox.configure(
        grains={"shape": "rice", "angle_spread_deg": 30},
        feed={"batches": 2, "spacing_m": 0.005, "spawn_y_m": 0.004, "delay_s": 0.045},
        score={"frames": 4, "box_m": 0.01},
        chutes=[{"kind": "straight", "width_m": 0.06, "length_m": 0.3}],
    )
    return sandbox.simulate(config).save(tmp_path_factory.mktemp("rice") / "run")


def test_rice_is_exported_with_its_angle_and_outline(rice_run: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    """Each rice grain a polygon: its centroid the grain's centre, its long side along
    the recorded angle, its length the grain's; the angle on the vertices too."""
    out = rice_run / "vtk"
    assert main(["export", str(rice_run), "--vtk"]) == 0
    assert "straight_outline.pvd" in capsys.readouterr().out
    traj = read_trajectories(rice_run / "trajectories.npz")["straight"]
    gr = sandbox.load_result(rice_run).config.grains
    times = np.unique(traj["t"])
    k = len(times) // 2
    sel = traj["t"] == times[k]
    vertices = meshio.read(out / f"straight_{k:04d}.vtu")
    np.testing.assert_allclose(vertices.point_data["angle"], traj["angle"][sel], atol=1e-6)
    shapes = meshio.read(out / f"straight_outline_{k:04d}.vtu")
    cells = shapes.cells[0].data
    assert shapes.cells[0].type == "polygon" and len(cells) == sel.sum()
    pts = shapes.points[:, :2][cells]  # (grains, corners, 2)
    np.testing.assert_allclose(pts.mean(axis=1), np.c_[traj["x"][sel], traj["y"][sel]],
                               atol=1e-6)  # fmt: skip
    angle = shapes.cell_data["angle"][0]
    axis = np.c_[np.cos(angle), np.sin(angle)]
    along = ((pts - pts.mean(axis=1, keepdims=True)) * axis[:, None, :]).sum(-1)
    np.testing.assert_allclose(np.ptp(along, axis=1), gr.length_m, rtol=1e-6)
    assert np.ptp(traj["angle"]) > 0.01  # the grains turn: the test sees the angle


def test_an_export_stopped_midway_leaves_nothing_and_the_next_one_completes(
    run: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys
) -> None:  # type: ignore[no-untyped-def]
    from sandbox.store import vtk

    real, count = vtk.write_mesh, {"n": 0}

    def dies_on_the_fifth(path: Path, mesh: object) -> None:
        count["n"] += 1
        if count["n"] == 5:
            raise KeyboardInterrupt
        real(path, mesh)  # type: ignore[arg-type]

    out = tmp_path / "vtk"
    monkeypatch.setattr(vtk, "write_mesh", dies_on_the_fifth)
    assert main(["export", str(run), "--vtk", "--out", str(out)]) == 130  # interrupted
    assert not out.exists()  # no half folder where the user looks
    monkeypatch.setattr(vtk, "write_mesh", real)
    assert main(["export", str(run), "--vtk", "--out", str(out)]) == 0
    assert (out / "straight.pvd").is_file() or any(out.glob("*.pvd"))
    assert not any(p.name.startswith(".") for p in tmp_path.iterdir())
