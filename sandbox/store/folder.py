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
import fcntl
import hashlib
import io
import json
import os
import tempfile
import zipfile
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from numpy.typing import NDArray

from ..config import ExperimentConfig
from ..config import load as load_config
from ..errors import ConfigError, ResultsError
from ..model.records import REQUIRED_TRAJECTORY_COLUMNS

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


LOCK_NAME = ".lock"
"""Not used for the lock (the folder itself is locked); ignored where old folders hold it."""

_LOCKS: dict[Path, int] = {}


def lock_folder(path: Path) -> None:
    """Take the exclusive lock of the folder ``path`` (``flock`` on the folder itself)
    for this process, or refuse: two commands never write one folder at once. The
    operating system releases the lock when the process ends, however it ends, so a
    killed run can be resumed; no file is left behind. :func:`unlock_folder` releases
    it earlier."""
    path = Path(path)
    key = path.resolve()
    if key in _LOCKS:
        return
    try:
        fd = os.open(path, os.O_RDONLY | os.O_DIRECTORY)
    except OSError as exc:
        raise ResultsError(f"{path}: cannot take its lock ({exc.strerror})") from None
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        os.close(fd)
        raise ResultsError(
            f"{path} is being written by another chute command: wait for it to end, or "
            "choose another folder"
        ) from None
    _LOCKS[key] = fd


def unlock_folder(path: Path) -> None:
    """Release the lock :func:`lock_folder` took (nothing if this process holds none)."""
    fd = _LOCKS.pop(Path(path).resolve(), None)
    if fd is not None:
        os.close(fd)


def new_output_folder(path: Path) -> Path:
    """Create ``path`` for new results and take its lock, refusing a folder that exists
    and is not empty, or that another command is writing.

    Earlier results are never overwritten, and two runs never mix their files: every
    command that writes a new folder goes through here.
    """
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise ResultsError(f"output folder {path} exists and is not a folder")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ResultsError(f"output folder {path} cannot be made: {exc.strerror}") from None
    lock_folder(path)
    if any(p.name != LOCK_NAME for p in path.iterdir()):
        unlock_folder(path)
        raise ResultsError(
            f"output folder {path} exists and is not empty: choose another "
            "--out so that earlier results are kept"
        )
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
    """``obj`` as indented JSON at ``path``, written atomically."""
    write_atomic(path, json.dumps(obj, indent=2, sort_keys=False, allow_nan=True) + "\n")


def column_names(columns: Any) -> list[str]:
    """The column names of records given as a dict of arrays or a structured array.

    >>> column_names({"t": [0.0], "x": [0.1]}), column_names(np.zeros(2, dtype=[("t", float)]))
    (['t', 'x'], ['t'])
    """
    names = getattr(getattr(columns, "dtype", None), "names", None)
    return list(names) if names else list(columns)


def exits_csv(run: str, shapes: dict[str, str], per_chute: Iterable[tuple[str, Any]]) -> str:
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
    (``type``: each grain's type name; "" in files written before grain mixtures).
    The errors say where a file is wrong, never what it holds (a run folder may come
    from someone else, and a file may be a copy of any other)."""
    path = Path(path)
    _refuse_link(path)
    if not path.is_file():
        raise ResultsError(f"{path} does not exist: is this a run folder?")
    try:
        return _read_exits(path)
    except (csv.Error, UnicodeDecodeError) as exc:
        raise ResultsError(f"{path} is not a readable CSV file ({type(exc).__name__})") from None


def _read_exits(path: Path) -> dict[str, dict[str, NDArray[Any]]]:
    with path.open(newline="") as fh:
        reader = csv.reader(fh)
        header = next(reader, None)
        if header is None:
            raise ResultsError(f"{path} is empty: expected a header row {','.join(EXITS_HEADER)}")
        # "type" came with grain mixtures: a file without it has one type, the first
        missing = [c for c in EXITS_HEADER if c not in header and c != "type"]
        if missing:
            raise ResultsError(
                f"{path}: missing columns {missing}: not the exits.csv this toolkit writes"
            )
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
                    raise ResultsError(f"{path}, line {lineno}, column {c}: not a number") from None
                if not np.isfinite(v):
                    raise ResultsError(f"{path}, line {lineno}, column {c}: not finite")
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


def _refuse_link(path: Path) -> None:
    if path.is_symlink():
        raise ResultsError(
            f"{path} is a symbolic link: files of a run folder are never followed out of it"
        )


def _no_link_on_the_way(folder: Path, path: Path) -> None:
    """``path`` is inside ``folder`` and no step from one to the other is a link."""
    try:
        parts = path.relative_to(folder).parts
    except ValueError:
        raise ResultsError(f"{path} is not inside {folder}") from None
    step = folder
    for part in parts:
        step = step / part
        _refuse_link(step)


def regular_file_inside(folder: Path, path: Path) -> Path | None:
    """``path`` if it is a regular file inside ``folder`` (no symbolic link on the way,
    and resolved it stays inside), None if it does not exist; a link or a path leading
    out of the folder is refused with :class:`ResultsError`. A run folder from someone
    else may hold links to any file: they are never followed.

    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     (Path(tmp) / "a.png").write_bytes(b"png")
    ...     (Path(tmp) / "b.png").symlink_to("/etc/passwd")
    ...     regular_file_inside(Path(tmp), Path(tmp) / "a.png").name
    ...     regular_file_inside(Path(tmp), Path(tmp) / "b.png")
    Traceback (most recent call last):
    ...
    sandbox.errors.ResultsError: .../b.png is a symbolic link: files of a run folder are
    never followed out of it
    """
    folder, path = Path(folder), Path(path)
    _no_link_on_the_way(folder, path)
    if not path.exists():
        return None
    if not path.is_file() or not path.resolve().is_relative_to(folder.resolve()):
        raise ResultsError(f"{path} is not a regular file inside {folder}")
    return path


def folder_inside(folder: Path, path: Path) -> Path:
    """``path``, a folder inside ``folder`` (or not there yet) reached through no symbolic
    link: a run folder of a sweep that links elsewhere is refused with
    :class:`ResultsError`, never read or written."""
    folder, path = Path(folder), Path(path)
    _no_link_on_the_way(folder, path)
    if path.exists() and not path.is_dir():
        raise ResultsError(f"{path} is not a folder")
    return path


def prepare_marked_folder(
    out_dir: Path, marker: str, text: str, what: str, inner: tuple[str, ...]
) -> None:
    """Make the folder of a sweep or a study, or take up one that holds the same: its
    lock is taken (one writer at a time); its file ``marker`` must read ``text`` (a
    folder that holds another ``what``, or is not empty and holds none, is refused);
    the folders ``inner`` are made in it. Neither the marker nor an inner folder may
    be a link: a folder from someone else is never followed out of."""
    out_dir = Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise ResultsError(f"{out_dir} exists and is not a folder")
    out_dir.mkdir(parents=True, exist_ok=True)
    lock_folder(out_dir)
    path = out_dir / marker
    if regular_file_inside(out_dir, path) is not None:
        if path.read_bytes() != text.encode():
            raise ResultsError(
                f"{out_dir} holds a different {what} (its {marker} differs); "
                f"use another --out folder or the same {what} file"
            )
    else:
        if any(p.name != LOCK_NAME for p in out_dir.iterdir()):
            raise ResultsError(f"{out_dir} exists, is not empty and holds no {marker}")
        write_atomic(path, text)
    for name in inner:
        folder_inside(out_dir, out_dir / name).mkdir(exist_ok=True)


def regular_bytes(run_dir: Path, name: str) -> bytes:
    """The bytes of the run folder's file ``name``: a regular file inside it, never a
    link (a :class:`ResultsError` otherwise, or where it is missing)."""
    path = regular_file_inside(Path(run_dir), Path(run_dir) / name)
    if path is None:
        raise ResultsError(f"{Path(run_dir) / name} is missing")
    return path.read_bytes()


def read_json(path: Path) -> Any:
    """A JSON file of a run folder, refused if it is a link or malformed."""
    path = Path(path)
    _refuse_link(path)
    if not path.is_file():
        raise ResultsError(f"{path} does not exist: is this a run folder?")
    try:
        text = path.read_bytes().decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ResultsError(
            f"{path} is not UTF-8 text (byte {exc.start} is not): JSON files of a run folder "
            "are written as UTF-8; this one was damaged or written by another program"
        ) from None
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise ResultsError(
            f"{path} is not valid JSON (line {exc.lineno}, column {exc.colno}: {exc.msg})"
        ) from None
    except RecursionError:
        raise ResultsError(f"{path} is not valid JSON: it is nested too deeply") from None


def check_version(manifest: Any, where: Path) -> None:
    """A manifest is a JSON object of a format version this toolkit reads."""
    if not isinstance(manifest, dict):
        raise ResultsError(f"{where} is not a JSON object (it holds a {type(manifest).__name__})")
    v = manifest.get("format_version")
    if isinstance(v, bool) or not isinstance(v, int) or not 1 <= v <= FORMAT_VERSION:
        raise ResultsError(
            f"{where}: its run-folder format_version is not one this version reads (a whole "
            f"number from 1 to {FORMAT_VERSION}); a newer folder needs a newer toolkit"
        )


def write_snapshots(path: Path, snapshots: dict[str, dict[float, NDArray[np.float64]]]) -> None:
    """Each chute's grains at each snapshot time (``SNAPSHOT_COLUMNS``: x, y, angle,
    type index, size), as ``.npz``."""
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
    """Read ``trajectories.npz``; raises ResultsError if it is missing, a link or
    malformed."""
    _refuse_link(Path(path))
    if not Path(path).is_file():
        raise ResultsError(
            f"{path} does not exist: the run recorded no trajectories "
            "(set trajectory_interval_s > 0 and run again)"
        )
    out: dict[str, dict[str, NDArray[np.float64]]] = {}
    try:
        with np.load(io.BytesIO(Path(path).read_bytes()), allow_pickle=False) as z:
            for key in z.files:
                chute, name = key.rsplit("@", 1)
                whole = name in ("grain_id", "batch")
                out.setdefault(chute, {})[name] = z[key].astype(np.int64 if whole else float)
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
        raise ResultsError(f"{path} could not be read ({type(exc).__name__})") from None
    for chute, cols in out.items():
        missing = [c for c in REQUIRED_TRAJECTORY_COLUMNS if c not in cols]
        if missing:
            raise ResultsError(f"{path}: chute {chute!r} lacks columns {missing}")
    return out


def read_snapshots(path: Path) -> dict[str, dict[float, NDArray[np.float64]]]:
    """``snapshots.npz``: per chute, time -> rows (x, y, angle); empty if there is none;
    a link is refused."""
    _refuse_link(Path(path))
    out: dict[str, dict[float, NDArray[np.float64]]] = {}
    if not Path(path).is_file():
        return out
    try:
        with np.load(io.BytesIO(Path(path).read_bytes()), allow_pickle=False) as z:
            for key in z.files:
                chute, t = key.rsplit("@", 1)
                out.setdefault(chute, {})[float(t)] = z[key]
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
        raise ResultsError(f"{path} could not be read: {exc}") from None
    return out


RECORDED_FILES = ("config.toml", "exits.csv", "summary.json", "snapshots.npz", "trajectories.npz")
"""The files whose size, row count and SHA-256 a complete run's manifest records."""
REQUIRED_FILES = ("config.toml", "exits.csv", "summary.json", "snapshots.npz")
"""The files every complete run has (``trajectories.npz`` where it recorded them)."""


def file_records(run_dir: Path) -> dict[str, dict[str, Any]]:
    """Size, SHA-256 and (for a CSV) rows of the data files of ``run_dir``, for its
    manifest."""
    out = {}
    for name in RECORDED_FILES:
        path = Path(run_dir) / name
        if path.is_file():
            data = path.read_bytes()
            rec: dict[str, Any] = {"bytes": len(data), "sha256": hashlib.sha256(data).hexdigest()}
            if name.endswith(".csv"):
                rec["rows"] = data.count(b"\n") - 1  # less the header
            out[name] = rec
    return out


def check_files(run_dir: Path, manifest: dict[str, Any], complete: bool = True) -> None:
    """Every file the manifest records is there, whole and unchanged: a file cut short
    (say at a row boundary) or edited is refused, never read in part. A complete run
    (``complete``) must record every file it needs, ``config.toml`` included, and every
    data file it holds: a manifest without them is refused, so that the checks cannot
    be switched off by deleting them."""
    records = manifest.get("files")
    where = run_dir / "manifest.json"
    if records is None and not complete:
        return  # a run that has not completed records its files when it does
    if not isinstance(records, dict):
        raise ResultsError(
            f"{where}: it records no files (size and SHA-256 of each): not a complete run "
            "folder this toolkit wrote, or one whose records were taken out"
        )
    if any(name not in RECORDED_FILES or not isinstance(rec, dict)
           for name, rec in records.items()):  # fmt: skip
        raise ResultsError(f"{where}: 'files' records something that is not a run-folder file")
    present = [n for n in RECORDED_FILES if (Path(run_dir) / n).exists() or
               (Path(run_dir) / n).is_symlink()]  # fmt: skip
    unrecorded = sorted(set(REQUIRED_FILES) | set(present)) if complete else []
    missing = [n for n in unrecorded if n not in records]
    if missing:
        raise ResultsError(f"{where}: it does not record {missing}: the folder cannot be verified")
    for name, rec in records.items():
        path = regular_file_inside(Path(run_dir), Path(run_dir) / name)
        if path is None:
            raise ResultsError(f"{Path(run_dir) / name} is missing: the manifest records it")
        data = path.read_bytes()
        if len(data) != rec.get("bytes") or hashlib.sha256(data).hexdigest() != rec.get("sha256"):
            lines = data.count(b"\n") - 1
            rows = f", {lines} rows for {rec['rows']}" if "rows" in rec else ""
            raise ResultsError(
                f"{path} does not match its record in manifest.json ({len(data)} bytes for "
                f"{rec.get('bytes')}{rows}): the file is torn or was changed"
            )


def load_run(run_dir: Path, complete: bool = True) -> tuple[ExperimentConfig, dict[str, Any]]:
    """The configuration and manifest of a saved run, checked: the manifest's version,
    and every file it records, ``config.toml`` included (whole and unchanged; with
    ``complete``, every file a complete run has must be recorded). No file of the
    folder may be a link, and an error names the file, never what it holds."""
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise ResultsError(f"{run_dir} is not a folder")
    manifest = read_json(run_dir / "manifest.json")
    check_version(manifest, run_dir / "manifest.json")
    check_files(run_dir, manifest, complete)
    path = run_dir / "config.toml"
    _refuse_link(path)
    try:
        return load_config(path), manifest
    except ConfigError:
        raise ResultsError(
            f"{path} is not a configuration this toolkit reads (it fails the configuration "
            "checks; run it with chute run to see which)"
        ) from None
