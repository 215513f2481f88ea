"""The run folder: its files, written atomically, and read back with checks.

A run folder holds ``config.toml`` (the resolved configuration),
``manifest.json`` (versions, seed, times, status), ``exits.csv`` (one row per
grain leaving a chute), ``summary.json`` (counts and scores per chute),
``snapshots.npz`` (grain positions at the snapshot times) and PNG images.
Every file is written to a temporary name in the same folder and renamed
into place, so a reader never sees a half-written file.
"""

from __future__ import annotations

import csv
import io
import json
import os
import tempfile
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from numpy.typing import NDArray

from ..config import ExperimentConfig
from ..config import load as load_config
from ..errors import ResultsError
from ..model.records import TRAJECTORY_COLUMNS

FORMAT_VERSION = 1
"""Version of the run-folder layout written in ``manifest.json``."""

EXITS_HEADER = (
    "run",
    "chute",
    "grain_id",
    "batch",
    "shape",
    "t",
    "x",
    "y",
    "vx",
    "vy",
    "angle",
    "omega",
    "type",
)
"""``shape`` is the grain's shape (disk or rice) and ``type`` its grain type's name."""
_NUMERIC = ("t", "x", "y", "vx", "vy", "angle", "omega")
_INTEGER = ("grain_id", "batch")


def _umask() -> int:
    old = os.umask(0o022)
    os.umask(old)
    return old


_UMASK = _umask()


def write_atomic(path: Path, data: bytes | str) -> None:
    """Write ``data`` to ``path`` through a temporary file and a rename."""
    path = Path(path)
    raw = data.encode() if isinstance(data, str) else data
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.chmod(tmp, 0o666 & ~_UMASK)  # mkstemp makes 0600; results are for reading
        with os.fdopen(fd, "wb") as fh:
            fh.write(raw)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def new_output_folder(path: Path) -> Path:
    """Create ``path`` for new results, refusing a folder that exists and is not empty.

    Earlier results are never overwritten: every command that writes a run
    folder goes through here.
    """
    path = Path(path)
    if path.exists() and (not path.is_dir() or any(path.iterdir())):
        raise ResultsError(
            f"output folder {path} exists and is not empty: choose another "
            "--out so that earlier results are kept"
        )
    path.mkdir(parents=True, exist_ok=True)
    return path


def save_figure(fig: Figure, path: Path, dpi: int) -> None:
    """Save a figure as PNG atomically (temporary file + rename) and close it."""
    import matplotlib.pyplot as plt  # only to release a pyplot-made figure

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    plt.close(fig)
    write_atomic(path, buf.getvalue())


def write_npz(path: Path, arrays: dict[str, NDArray[Any]]) -> None:
    """Compressed ``.npz`` of named arrays, written atomically, no pickles."""
    buf = io.BytesIO()
    np.savez_compressed(buf, allow_pickle=False, **arrays)
    write_atomic(path, buf.getvalue())


def write_json(path: Path, obj: Any) -> None:
    write_atomic(path, json.dumps(obj, indent=2, sort_keys=False, allow_nan=True) + "\n")


def exits_csv(
    run: str, shapes: dict[str, str], per_chute: Iterable[tuple[str, dict[str, NDArray[Any]]]]
) -> str:
    """CSV text of the exit records, floats with 17 significant digits (exact);
    ``shapes`` maps each grain type's name to its shape."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(EXITS_HEADER)
    for chute, ex in per_chute:
        cols = [ex[c] for c in ("grain_id", "batch", *_NUMERIC)]
        for kind, *row in zip(ex["type"], *cols, strict=True):
            w.writerow(
                [
                    run,
                    chute,
                    int(row[0]),
                    int(row[1]),
                    shapes[str(kind)],
                    *(repr(float(v)) for v in row[2:]),
                    kind,
                ]
            )
    return buf.getvalue()


def read_exits(path: Path) -> dict[str, dict[str, NDArray[Any]]]:
    """Exit records per chute from ``exits.csv``, with clear errors for bad files
    (``type``: each grain's type name; "" in files written before grain mixtures)."""
    path = Path(path)
    if not path.is_file():
        raise ResultsError(f"{path} does not exist: is this a run folder?")
    with path.open(newline="") as fh:
        reader = csv.reader(fh)
        header = next(reader, None)
        if header is None:
            raise ResultsError(f"{path} is empty: expected a header row {','.join(EXITS_HEADER)}")
        # "type" came with grain mixtures: a file without it has one type, the first
        missing = [c for c in EXITS_HEADER if c not in header and c != "type"]
        if missing:
            raise ResultsError(f"{path}: missing columns {missing}; header is {header}")
        idx = {c: header.index(c) for c in EXITS_HEADER if c in header}
        rows: dict[str, list[list[float]]] = {}
        types: dict[str, list[str]] = {}
        for lineno, row in enumerate(reader, start=2):
            if len(row) != len(header):
                raise ResultsError(
                    f"{path}, line {lineno}: {len(row)} cells, expected {len(header)}"
                )
            vals = []
            for c in (*_INTEGER, *_NUMERIC):
                cell = row[idx[c]]
                try:
                    v = float(cell)
                except ValueError:
                    raise ResultsError(
                        f"{path}, line {lineno}, column {c}: {cell!r} is not a number"
                    ) from None
                if not np.isfinite(v):
                    raise ResultsError(f"{path}, line {lineno}, column {c}: {cell!r} is not finite")
                vals.append(v)
            rows.setdefault(row[idx["chute"]], []).append(vals)
            types.setdefault(row[idx["chute"]], []).append(
                row[idx["type"]] if "type" in idx else ""
            )
    out: dict[str, dict[str, NDArray[Any]]] = {}
    for chute, table in rows.items():
        a = np.array(table)
        d: dict[str, NDArray[Any]] = {c: a[:, i].astype(np.int64) for i, c in enumerate(_INTEGER)}
        d.update({c: a[:, len(_INTEGER) + i] for i, c in enumerate(_NUMERIC)})
        d["type"] = np.array(types[chute], dtype=str)
        out[chute] = d
    return out


def read_json(path: Path) -> Any:
    path = Path(path)
    if not path.is_file():
        raise ResultsError(f"{path} does not exist: is this a run folder?")
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise ResultsError(f"{path} is not valid JSON: {exc}") from None


def check_version(manifest: dict[str, Any], where: Path) -> None:
    v = manifest.get("format_version")
    if not isinstance(v, int) or v > FORMAT_VERSION:
        raise ResultsError(
            f"{where}: run-folder format_version {v!r} is not one this version "
            f"reads (<= {FORMAT_VERSION}); upgrade the toolkit"
        )


def write_snapshots(path: Path, snapshots: dict[str, dict[float, NDArray[np.float64]]]) -> None:
    """Positions ``x, y, angle`` per chute and snapshot time, as ``.npz``."""
    arrays = {f"{chute}@{t!r}": a for chute, snaps in snapshots.items() for t, a in snaps.items()}
    write_npz(path, arrays)


def write_trajectories(path: Path, trajectories: dict[str, dict[str, NDArray[np.float64]]]) -> None:
    """Trajectory columns per chute (``<chute>@<column>``), ids as int32, values as float32."""
    arrays: dict[str, NDArray[Any]] = {}
    for chute, cols in trajectories.items():
        for name, col in cols.items():
            kind = np.int32 if name in ("grain_id", "batch") else np.float32
            arrays[f"{chute}@{name}"] = np.asarray(col).astype(kind)
    write_npz(path, arrays)


def read_trajectories(path: Path) -> dict[str, dict[str, NDArray[np.float64]]]:
    """Read ``trajectories.npz``; raises ResultsError if it is missing or malformed."""
    if not Path(path).is_file():
        raise ResultsError(
            f"{path} does not exist: the run recorded no trajectories "
            "(set trajectory_interval_s > 0 and run again)"
        )
    out: dict[str, dict[str, NDArray[np.float64]]] = {}
    try:
        with np.load(path) as z:
            for key in z.files:
                chute, name = key.rsplit("@", 1)
                out.setdefault(chute, {})[name] = z[key].astype(float)
    except (OSError, ValueError) as exc:
        raise ResultsError(f"{path} could not be read: {exc}") from None
    for chute, cols in out.items():
        missing = [c for c in TRAJECTORY_COLUMNS if c not in cols]
        if missing:
            raise ResultsError(f"{path}: chute {chute!r} lacks columns {missing}")
    return out


def read_snapshots(path: Path) -> dict[str, dict[float, NDArray[np.float64]]]:
    out: dict[str, dict[float, NDArray[np.float64]]] = {}
    if not Path(path).is_file():
        return out
    with np.load(path) as z:
        for key in z.files:
            chute, t = key.rsplit("@", 1)
            out.setdefault(chute, {})[float(t)] = z[key]
    return out


def load_run(run_dir: Path) -> tuple[ExperimentConfig, dict[str, Any]]:
    """The configuration and manifest of a saved run, checked."""
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise ResultsError(f"{run_dir} is not a folder")
    manifest = read_json(run_dir / "manifest.json")
    check_version(manifest, run_dir / "manifest.json")
    return load_config(run_dir / "config.toml"), manifest
