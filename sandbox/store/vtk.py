"""ParaView/VTK export of a run: the grains of every trajectory frame and the walls,
as VTK XML unstructured grids written by ``meshio``, the format DEM users (LIGGGHTS,
MercuryDPM, yade) post-process in.

Per chute, in the output folder:

- ``<chute>_walls.vtu``: the walls and ridges as polylines (line cells);
- ``<chute>_NNNN.vtu``: frame N, one vertex per grain on the chute at (x, y, 0) with
  point data ``grain_id``, ``batch`` and ``velocity`` (vx, vy, 0), in metres and m/s;
- ``<chute>.pvd``: the time series of the frames (open it in ParaView).

Every file is written to a temporary name and renamed into place.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any
from xml.sax.saxutils import quoteattr

import meshio
import numpy as np
from numpy.typing import NDArray

from ..geometry import Chute
from .folder import new_output_folder, unlock_folder, write_atomic


def _write_mesh(path: Path, mesh: meshio.Mesh) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=".vtu")
    os.close(fd)
    try:
        mesh.write(tmp, file_format="vtu", binary=True)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def walls_mesh(chute: Chute) -> meshio.Mesh:
    """The chute's walls and ridges as line cells in the plane z = 0."""
    points: list[tuple[float, float, float]] = []
    lines: list[tuple[int, int]] = []
    for wall in (*chute.walls(), *chute.ridges()):
        start = len(points)
        points.extend((float(x), float(y), 0.0) for x, y in wall)
        lines.extend((start + k, start + k + 1) for k in range(len(wall) - 1))
    return meshio.Mesh(np.array(points), [("line", np.array(lines, dtype=np.int64))])


def frame_mesh(columns: dict[str, NDArray[Any]], sel: NDArray[np.bool_]) -> meshio.Mesh:
    """The grains of one frame as vertices with their ids, batches and velocities."""
    n = int(sel.sum())
    points = np.column_stack([columns["x"][sel], columns["y"][sel], np.zeros(n)])
    velocity = np.column_stack([columns["vx"][sel], columns["vy"][sel], np.zeros(n)])
    return meshio.Mesh(
        points.astype(np.float64),
        [("vertex", np.arange(n, dtype=np.int64).reshape(-1, 1))],
        point_data={
            "grain_id": columns["grain_id"][sel].astype(np.int64),
            "batch": columns["batch"][sel].astype(np.int64),
            "velocity": velocity.astype(np.float64),
        },
    )


def _pvd(entries: list[tuple[float, str]]) -> str:
    rows = "\n".join(
        f'    <DataSet timestep={quoteattr(repr(t))} part="0" file={quoteattr(f)}/>'
        for t, f in entries
    )
    return (
        '<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1">\n'
        f"  <Collection>\n{rows}\n  </Collection>\n</VTKFile>\n"
    )


def export_vtk(
    out_dir: Path,
    chutes: Sequence[Chute],
    trajectories: dict[str, dict[str, NDArray[Any]]],
) -> list[Path]:
    """Write the walls and every trajectory frame of every chute to ``out_dir`` (which
    must not exist or be empty); returns the ``.pvd`` and walls files written.

    >>> import tempfile, meshio
    >>> from sandbox.geometry import StraightChute
    >>> traj = {"straight": {"grain_id": np.array([0, 1]), "batch": np.array([0, 0]),
    ...         "t": np.array([0.02, 0.02]), "x": np.array([0.1, 0.2]),
    ...         "y": np.array([0.01, 0.01]), "vx": np.zeros(2), "vy": np.ones(2)}}
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     paths = export_vtk(Path(tmp) / "vtk", [StraightChute()], traj)
    ...     back = meshio.read(Path(tmp) / "vtk" / "straight_0000.vtu")
    >>> [p.name for p in paths], back.point_data["grain_id"].tolist()
    (['straight.pvd', 'straight_walls.vtu'], [0, 1])
    """
    out_dir = new_output_folder(Path(out_dir))
    written = []
    for chute in chutes:
        cols = trajectories.get(chute.name)
        entries = []
        if cols is not None and len(cols["t"]):
            times = np.unique(cols["t"])
            for k, t in enumerate(times):
                name = f"{chute.name}_{k:04d}.vtu"
                _write_mesh(out_dir / name, frame_mesh(cols, cols["t"] == t))
                entries.append((float(t), name))
        pvd = out_dir / f"{chute.name}.pvd"
        write_atomic(pvd, _pvd(entries))
        walls = out_dir / f"{chute.name}_walls.vtu"
        _write_mesh(walls, walls_mesh(chute))
        written += [pvd, walls]
    unlock_folder(out_dir)
    return written
