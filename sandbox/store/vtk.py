"""ParaView/VTK export of a run: the grains of every trajectory frame and the walls,
as VTK XML unstructured grids written by ``meshio``, the format DEM users (LIGGGHTS,
MercuryDPM, yade) post-process in.

Per chute, in the output folder:

- ``<chute>_walls.vtu``: the walls and ridges as polylines (line cells);
- ``<chute>_NNNN.vtu``: frame N, one vertex per grain on the chute at (x, y, 0) with
  point data ``grain_id``, ``batch``, ``velocity`` (vx, vy, 0), in metres and m/s, and
  ``angle`` (radians) with ``axis`` (cos, sin, 0), a rice grain's long axis, for glyphs;
- ``<chute>.pvd``: the time series of the frames (open it in ParaView);
- for rice, ``<chute>_outline_NNNN.vtu`` and ``<chute>_outline.pvd``: each grain's
  outline as a polygon cell (the rounded rectangle of the nominal grain, corners in
  :data:`CORNER_SEGMENTS` segments) with the same data per cell, so ParaView draws rice
  as rice.

Every file is written into a hidden folder beside the output, and the folder renamed
into place once all of it is written: a killed export leaves nothing half-done, and
the next one starts afresh.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any
from xml.sax.saxutils import quoteattr

import meshio
import numpy as np
from numpy.typing import NDArray

from ..errors import ResultsError
from ..geometry import Chute
from .folder import lock_folder, new_output_folder, unlock_folder, write_atomic


def write_mesh(path: Path, mesh: meshio.Mesh) -> None:
    """``mesh`` as a binary ``.vtu`` at ``path``, through a temporary file and a rename."""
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


def _grain_data(columns: dict[str, NDArray[Any]], sel: NDArray[np.bool_]) -> dict[str, Any]:
    """Each selected grain's id, batch, velocity, angle and long axis."""
    n = int(sel.sum())
    angle = columns["angle"][sel] if "angle" in columns else np.zeros(n)
    return {
        "grain_id": columns["grain_id"][sel].astype(np.int64),
        "batch": columns["batch"][sel].astype(np.int64),
        "velocity": np.column_stack([columns["vx"][sel], columns["vy"][sel], np.zeros(n)]),
        "angle": np.asarray(angle, dtype=np.float64),
        "axis": np.column_stack([np.cos(angle), np.sin(angle), np.zeros(n)]),
    }


def frame_mesh(columns: dict[str, NDArray[Any]], sel: NDArray[np.bool_]) -> meshio.Mesh:
    """The grains of one frame as vertices with their ids, batches, velocities and
    angles."""
    n = int(sel.sum())
    points = np.column_stack([columns["x"][sel], columns["y"][sel], np.zeros(n)])
    return meshio.Mesh(
        points.astype(np.float64),
        [("vertex", np.arange(n, dtype=np.int64).reshape(-1, 1))],
        point_data=_grain_data(columns, sel),
    )


CORNER_SEGMENTS = 4
"""Segments of each rounded corner of a rice outline."""


def outline_points(length_m: float, width_m: float, corner_m: float) -> NDArray[np.float64]:
    """The rounded rectangle of a grain ``length_m`` by ``width_m`` (long axis along x,
    centred at 0), corners of radius ``corner_m``, anticlockwise: (k, 2).

    >>> outline_points(0.006, 0.002, 0.0).round(6).tolist()[:2]
    [[0.003, -0.001], [0.003, 0.001]]
    """
    a, b, r = 0.5 * length_m - corner_m, 0.5 * width_m - corner_m, corner_m
    if r <= 0:
        return np.array([[a, -b], [a, b], [-a, b], [-a, -b]])
    pts: list[tuple[float, float]] = []
    for (cx, cy), start in (((a, -b), -0.5 * np.pi), ((a, b), 0.0), ((-a, b), 0.5 * np.pi),
                            ((-a, -b), np.pi)):  # fmt: skip
        t = start + np.linspace(0.0, 0.5 * np.pi, CORNER_SEGMENTS + 1)
        pts.extend(zip(cx + r * np.cos(t), cy + r * np.sin(t), strict=True))
    return np.array(pts)


def outline_mesh(
    columns: dict[str, NDArray[Any]], sel: NDArray[np.bool_], outline: NDArray[np.float64]
) -> meshio.Mesh:
    """The grains of one frame as polygon cells: ``outline`` (body frame) turned by each
    grain's angle and moved to its centre, with the grains' data per cell."""
    data = _grain_data(columns, sel)
    angle, k = data["angle"], len(outline)
    c, s_ = np.cos(angle)[:, None], np.sin(angle)[:, None]
    x = columns["x"][sel][:, None] + c * outline[None, :, 0] - s_ * outline[None, :, 1]
    y = columns["y"][sel][:, None] + s_ * outline[None, :, 0] + c * outline[None, :, 1]
    n = x.shape[0]
    points = np.column_stack([x.ravel(), y.ravel(), np.zeros(n * k)])
    cells = np.arange(n * k, dtype=np.int64).reshape(n, k)
    return meshio.Mesh(points, [("polygon", cells)],
                       cell_data={key: [v] for key, v in data.items()})  # fmt: skip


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
    outline: NDArray[np.float64] | None = None,
) -> list[Path]:
    """Write the walls and every trajectory frame of every chute to ``out_dir`` (which
    must not exist or be empty), and with ``outline`` (a grain's outline in its body
    frame, :func:`outline_points`) each frame's grains as polygons; returns the
    ``.pvd`` and walls files written.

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
    final = Path(out_dir)
    if final.exists() and (not final.is_dir() or any(final.iterdir())):
        raise ResultsError(f"output folder {final} exists and is not empty: choose another --out")
    out_dir = _partial_folder(final)
    written = []
    for chute in chutes:
        cols = trajectories.get(chute.name)
        entries, shapes = [], []
        if cols is not None and len(cols["t"]):
            times = np.unique(cols["t"])
            for k, t in enumerate(times):
                name = f"{chute.name}_{k:04d}.vtu"
                write_mesh(out_dir / name, frame_mesh(cols, cols["t"] == t))
                entries.append((float(t), name))
                if outline is not None:
                    name = f"{chute.name}_outline_{k:04d}.vtu"
                    write_mesh(out_dir / name, outline_mesh(cols, cols["t"] == t, outline))
                    shapes.append((float(t), name))
        pvd = out_dir / f"{chute.name}.pvd"
        write_atomic(pvd, _pvd(entries))
        walls = out_dir / f"{chute.name}_walls.vtu"
        write_mesh(walls, walls_mesh(chute))
        written += [pvd, walls]
        if outline is not None:
            shapes_pvd = out_dir / f"{chute.name}_outline.pvd"
            write_atomic(shapes_pvd, _pvd(shapes))
            written.append(shapes_pvd)
    if final.is_dir():
        final.rmdir()  # empty, checked above
    os.replace(out_dir, final)  # all of it, or none: a killed export leaves no half folder
    unlock_folder(out_dir)
    return [final / p.name for p in written]


def _partial_folder(final: Path) -> Path:
    """A hidden folder beside ``final`` to write the export into, locked; one left by an
    export that was killed is taken over (refused while another export writes it)."""
    partial = final.parent / f".{final.name}.partial"
    if partial.is_symlink():
        raise ResultsError(f"{partial} is a symbolic link: it is never followed")
    if partial.exists():
        lock_folder(partial)  # refused while another export is writing it
        shutil.rmtree(partial)
        unlock_folder(partial)
    return new_output_folder(partial)
