"""A run folder's life, in one place: created new (or taken up again to resume), its
files written, its chutes checkpointed, finished with a status and the record of its
files, and verified when it is read back. ``chute run``, every run of a sweep and
``RunResult.save`` go through :class:`RunFolder`; the file formats are
:mod:`sandbox.store.folder`'s.

The protocol:

1. :meth:`RunFolder.create` makes the folder (it must not exist or be empty), takes its
   lock, writes ``config.toml`` and a ``manifest.json`` that says ``running``; or
   :meth:`RunFolder.resume` takes the lock of a folder that did not complete, checks
   that the configuration is its own and its pymunk the same, and marks it
   ``running`` again with the time it was resumed.
2. :meth:`RunFolder.write_records` and :meth:`RunFolder.write_summary` write the data
   files (each through a temporary file and a rename); ``RunFolder.checkpoints`` holds
   each chute's checkpoints.
3. :meth:`RunFolder.record_files` records the data files (size, rows, SHA-256) once
   they are all written, :meth:`RunFolder.drop_checkpoints` removes the checkpoints,
   and :meth:`RunFolder.finish` writes the manifest with its status (``complete``,
   ``failed`` with the error, or ``interrupted``), end time and wall time;
   :meth:`RunFolder.release` (or leaving a ``with`` block) lets the lock go.
4. :func:`verify` reads a folder back: the manifest's version and every data file it
   records, whole and unchanged.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import hashlib
import platform
import shutil
from collections.abc import Iterator, Mapping, Sequence
from importlib import metadata
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np

from .. import config as cfgmod
from ..config import ExperimentConfig
from ..errors import ConfigError, ResultsError
from ..model.stop import signals_held
from . import folder
from .checkpoints import Checkpoints

STATUS = ("running", "complete", "failed", "interrupted")
"""What a manifest's ``status`` may say."""

Columns = Mapping[str, np.ndarray] | np.ndarray
"""Records as columns by name: a dict of arrays, or a numpy structured array."""


def versions() -> dict[str, str]:
    """Versions of Python, this toolkit and its dependencies.

    Returns
    -------
    dict
        Package name to version (``python`` for the interpreter; ``not installed``
        for one that is not).
    """
    out = {"python": platform.python_version()}
    for pkg in ("chute-flow", "pymunk", "numpy", "scipy", "matplotlib", "tomli_w"):
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            out[pkg] = "not installed"
    return out


def now() -> str:
    """The time now (UTC, to the second), as manifests record it."""
    return _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")


def new_manifest(
    config: ExperimentConfig, status: str, command: Sequence[str], *, workers: int | None = None
) -> dict[str, Any]:
    """A run folder's ``manifest.json`` as it starts: format, status, command, seed,
    versions and start time (the end, wall time and data files are added later).

    Parameters
    ----------
    config : ExperimentConfig
        The run's configuration.
    status : str
        Its status, one of :data:`STATUS`.
    command : sequence of str
        The command line.
    workers : int or None
        The worker processes asked for.

    Returns
    -------
    dict
        The manifest.
    """
    return {
        "format_version": folder.FORMAT_VERSION,
        "status": status,
        "command": list(command),
        "seed": config.seed,
        "versions": versions(),
        "start": now(),
        "end": None,
        "wall_s": None,
        "workers": workers,
    }


def folder_status(run_dir: Path) -> str:
    """What a run folder's manifest says of it: one of :data:`STATUS`, ``missing`` (no
    readable manifest, or no status in it) or ``unknown`` (a status this toolkit does
    not write, never echoed: the folder may come from someone else).

    Parameters
    ----------
    run_dir : pathlib.Path
        A folder, which need not exist.

    Returns
    -------
    str
        The status.
    """
    try:
        manifest = folder.read_json(Path(run_dir) / "manifest.json")
    except ResultsError:
        return "missing"
    status = manifest.get("status") if isinstance(manifest, dict) else None
    if not isinstance(status, str):
        return "missing"
    return status if status in STATUS else "unknown"


def holds_config(run_dir: Path, config: ExperimentConfig) -> bool:
    """The run folder's ``config.toml`` is ``config`` (a :class:`~sandbox.ResultsError` if it
    cannot be read).

    Parameters
    ----------
    run_dir : pathlib.Path
        A run folder.
    config : ExperimentConfig
        The configuration to compare with.

    Returns
    -------
    bool
        Whether the folder's configuration equals ``config``.

    Raises
    ------
    ResultsError
        The folder's ``config.toml`` is missing, a link or not a configuration.
    """
    path = folder.regular_file_inside(Path(run_dir), Path(run_dir) / "config.toml")
    if path is None:
        raise ResultsError(f"{run_dir}: it has no config.toml")
    try:
        stored = cfgmod.load(path)
    except ConfigError:
        raise ResultsError(
            f"{path} is not a configuration this toolkit reads (it fails the configuration checks)"
        ) from None
    return cfgmod.to_dict(stored) == cfgmod.to_dict(config)


def verify(run_dir: Path) -> tuple[ExperimentConfig, dict[str, Any]]:
    """The configuration and manifest of a saved run, checked: the manifest's version,
    and every data file it records (whole and unchanged).

    Parameters
    ----------
    run_dir : pathlib.Path
        A run folder.

    Returns
    -------
    tuple of (ExperimentConfig, dict)
        The configuration and the manifest.

    Raises
    ------
    ResultsError
        A manifest of another version, a file missing, changed, torn or a link.
    """
    return folder.load_run(Path(run_dir))


@contextlib.contextmanager
def _unlocked_on_error(path: Path) -> Iterator[None]:
    """The folder's lock let go where what is inside fails: no half-made start holds it."""
    try:
        yield
    except BaseException:
        folder.unlock_folder(path)
        raise


class RunFolder:
    """One run folder being written, holding its lock (see the module docstring)."""

    def __init__(self, path: Path, manifest: dict[str, Any], checkpoint_every_s: float) -> None:
        self.path = Path(path)
        self.manifest = manifest
        self.checkpoints = Checkpoints(self.path / "checkpoints", checkpoint_every_s)

    # -- 1. the start ------------------------------------------------------------------
    @classmethod
    def create(
        cls,
        path: Path,
        config: ExperimentConfig,
        command: Sequence[str] = (),
        *,
        workers: int | None = None,
        checkpoint_every_s: float = 60.0,
    ) -> RunFolder:
        """A new run folder at ``path`` (which must not exist or be empty), locked, with
        ``config.toml`` and a manifest that says ``running``.

        Parameters
        ----------
        path : pathlib.Path
            The folder.
        config : ExperimentConfig
            The run's configuration.
        command : sequence of str
            The command line, for the manifest.
        workers : int or None
            The worker processes asked for.
        checkpoint_every_s : float
            Wall time between a chute's checkpoints.

        Returns
        -------
        RunFolder
            The folder, its lock held.

        Raises
        ------
        ResultsError
            ``path`` exists and is not empty, or another writer holds it.
        """
        status = folder_status(Path(path)) if Path(path).is_dir() else "missing"
        if status in ("running", "interrupted", "failed"):
            raise ResultsError(
                f"output folder {path} holds a run that did not complete ({status}): continue "
                f"it with chute run --resume {path}, or choose another --out"
            )
        path = folder.new_output_folder(Path(path))
        with _unlocked_on_error(path):
            text = cfgmod.to_toml(config)
            folder.write_atomic(path / "config.toml", text)
            manifest = new_manifest(config, "running", command, workers=workers)
            manifest["config_sha256"] = hashlib.sha256(text.encode()).hexdigest()
            run = cls(path, manifest, checkpoint_every_s)
            run.write_manifest()
        return run

    @classmethod
    def resume(
        cls, path: Path, config: ExperimentConfig, *, checkpoint_every_s: float = 60.0
    ) -> RunFolder:
        """The run folder at ``path``, which did not complete, taken up again: locked,
        its configuration checked to be ``config`` and its pymunk this one, and marked
        ``running`` with the time it was resumed.

        Parameters
        ----------
        path : pathlib.Path
            The folder.
        config : ExperimentConfig
            The configuration to continue under: the folder's own.
        checkpoint_every_s : float
            Wall time between a chute's checkpoints.

        Returns
        -------
        RunFolder
            The folder, its lock held.

        Raises
        ------
        ResultsError
            A folder that is not a run folder, a ``config.toml`` changed since the run
            began, another configuration or pymunk, or another writer holding it.
        """
        path = Path(path)
        folder.lock_folder(path)  # not while another command writes it
        with _unlocked_on_error(path):
            manifest: dict[str, Any] = folder.read_json(path / "manifest.json")
            folder.check_version(manifest, path / "manifest.json")
            started = manifest.get("config_sha256")
            now_sha = hashlib.sha256(folder.regular_bytes(path, "config.toml")).hexdigest()
            if not isinstance(started, str) or started != now_sha:
                raise ResultsError(
                    f"{path}/config.toml is not the configuration the run started under (its "
                    "SHA-256 differs from the manifest's): a run is resumed only as it began"
                )
            if not holds_config(path, config):
                raise ResultsError(f"{path}: the configuration to resume is not the folder's own")
            was, this = manifest.get("versions", {}).get("pymunk"), versions()["pymunk"]
            if was != this:
                raise ResultsError(
                    f"{path} was run with pymunk {was}, this is {this}: its checkpoints "
                    "cannot be resumed here"
                )
            manifest["resumed"] = [*manifest.get("resumed", []),
                                   {"at": now(), "after": manifest["status"]}]  # fmt: skip
            manifest.update(status="running", end=None)
            manifest.pop("error", None)
            manifest.pop("files", None)  # recorded again when the run completes
            run = cls(path, manifest, checkpoint_every_s)
            run.write_manifest()
        return run

    # -- 2. the files ------------------------------------------------------------------
    def write_records(
        self,
        config: ExperimentConfig,
        exits: Mapping[str, Columns],
        snapshots: Mapping[str, dict[float, np.ndarray]],
        trajectories: Mapping[str, Columns],
    ) -> None:
        """A run's records: ``exits.csv``, ``snapshots.npz`` and (when the configuration
        records them) ``trajectories.npz``; ``exits`` and ``trajectories`` per chute as
        columns by name (a dict, or a structured array).

        Parameters
        ----------
        config : ExperimentConfig
            The run's configuration (whether it records trajectories).
        exits : mapping
            Per chute, its exit records.
        snapshots : mapping
            Per chute, time to an array of rows ``x, y, angle``.
        trajectories : mapping
            Per chute, its trajectory records.
        """
        shapes = {t.name: t.shape for t in config.types}
        folder.write_atomic(
            self.path / "exits.csv", folder.exits_csv(config.name, shapes, list(exits.items()))
        )
        folder.write_snapshots(self.path / "snapshots.npz", dict(snapshots))
        if config.trajectory_interval_s > 0:
            cols = {c: {n: a[n] for n in folder.column_names(a)} for c, a in trajectories.items()}
            folder.write_trajectories(self.path / "trajectories.npz", cols)

    def write_summary(self, summary: dict[str, Any]) -> None:
        """``summary.json``.

        Parameters
        ----------
        summary : dict
            The content of ``summary.json``.
        """
        folder.write_json(self.path / "summary.json", summary)

    def write_manifest(self) -> None:
        """``manifest.json`` as it stands; a stop that comes meanwhile waits for it."""
        with signals_held():
            folder.write_json(self.path / "manifest.json", self.manifest)

    def record_files(self) -> None:
        """Record every file now written (size, rows, SHA-256) in the manifest, and write
        it: every read checks them (the run's own images are drawn from the folder)."""
        self.manifest["files"] = folder.file_records(self.path)
        self.write_manifest()

    def drop_checkpoints(self) -> None:
        """Remove the chutes' checkpoints: every result is written."""
        shutil.rmtree(self.checkpoints.folder, ignore_errors=True)

    # -- 3. the end --------------------------------------------------------------------
    def finish(self, status: str, *, error: str | None = None, wall_s: float | None = None) -> None:
        """Write the manifest with ``status`` (one of :data:`STATUS`), the end time, the
        wall time and, for a failure, the error.

        Parameters
        ----------
        status : str
            One of :data:`STATUS`.
        error : str or None
            The error, for a failure.
        wall_s : float or None
            The run's wall time (seconds).

        Raises
        ------
        ValueError
            A status not in :data:`STATUS`.
        """
        if status not in STATUS:
            raise ValueError(f"status = {status!r} is not allowed: one of {', '.join(STATUS)}")
        if error is not None:
            self.manifest["error"] = error
        self.manifest.update(status=status, end=now())
        if wall_s is not None:
            self.manifest["wall_s"] = wall_s
        self.write_manifest()

    def release(self) -> None:
        """Let the folder's lock go (nothing if it is not held)."""
        folder.unlock_folder(self.path)

    def __enter__(self) -> RunFolder:
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.release()


__all__ = [
    "STATUS",
    "RunFolder",
    "folder_status",
    "holds_config",
    "new_manifest",
    "verify",
    "versions",
]
