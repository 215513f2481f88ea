"""Running a sweep (:mod:`sandbox.app.sweep_file` is its file): every point in a run
folder of its own under ``DIR/runs/<hash>/``, in parallel (a process pool, or a Dask
cluster), resumable, with ``DIR/table.csv`` rewritten after every run.

Re-running the same sweep into the same folder skips complete runs, continues killed
or interrupted ones from their checkpoints (as ``chute run --resume``) and redoes
failed ones; a folder holding a different sweep is refused.
"""

from __future__ import annotations

import csv
import io
import multiprocessing as mp
import os
import shutil
import socket
import sys
import threading
import time
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import FIRST_COMPLETED, Executor, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..config import ExperimentConfig
from ..errors import ConfigError, ResultsError
from ..model.stop import sigterm_raises, stop_pool, submit_all, worker_started
from ..store.folder import (
    folder_inside,
    prepare_marked_folder,
    read_json,
    unlock_folder,
    write_atomic,
)
from ..store.run_folder import folder_status, holds_config
from .progress import SweepProgress
from .sweep_file import (
    Sweep,
    SweepPoint,
    config_hash,
    from_dict,
    label,
    load,
    replicate_seed,
    resolve,
    sweep_toml,
)

__all__ = [
    "COUNT_COLUMNS",
    "SCHEDULER_ENV",
    "SCORE_COLUMNS",
    "Sweep",
    "SweepOutcome",
    "SweepPoint",
    "local_pool",
    "config_hash",
    "check_scheduler",
    "dask_executor",
    "from_dict",
    "label",
    "load",
    "prepare",
    "read_table",
    "replicate_seed",
    "resolve",
    "run_point",
    "run_sweep",
    "summarise",
    "sweep_toml",
    "table_columns",
    "write_table",
]

SCHEDULER_ENV = "CHUTE_SCHEDULER"
"""Environment variable naming a Dask scheduler (``tcp://HOST:PORT``) for ``chute sweep``."""

SCORE_COLUMNS = (
    "yield_loss",
    "removal_efficiency",
    "collateral_hits",
    "collateral_hits_se",
    "p_no_collateral",
    "collateral_index",
    "c",
    "c_donnelly",
    "c_donnelly_se",
    "c_km_z",
    "m",
    "noise",
    "dispersion",
    "dispersion_noise",
    "morisita",
    "chi2_p",
    "n",
    "frames",
)
"""Scores copied from each run's ``summary.json`` into ``table.csv``."""

COUNT_COLUMNS = ("entered", "exited", "remaining", "escaped")


def _check_same_config(run_dir: Path, point: SweepPoint) -> None:
    """A run folder's configuration must be the point's: a hash names one config only."""
    if not holds_config(run_dir, point.config):
        raise ResultsError(
            f"{run_dir} holds a different configuration from sweep point {point.index} "
            "with the same hash; move that folder away"
        )


def local_pool(workers: int, *, warm: bool = False) -> ProcessPoolExecutor:
    """A process pool of ``workers`` for runs: spawned, each worker ignoring Ctrl-C (the
    parent stops it) and ending with its parent; for a caller that runs several sweeps
    on one pool (``chute optimize``), stopped with :func:`sandbox.model.stop.stop_pool`.
    With ``warm``, every worker starts and imports the simulation now, while the caller
    goes on (a spawned worker takes a second or two to be ready for its first run).

    Parameters
    ----------
    workers : int
        How many worker processes.
    warm : bool
        Start every worker now.

    Returns
    -------
    concurrent.futures.ProcessPoolExecutor
        The pool; the caller shuts it down.
    """
    pool = ProcessPoolExecutor(workers, mp_context=mp.get_context("spawn"),
                               initializer=worker_started, initargs=(os.getpid(),))  # fmt: skip
    if warm:
        submit_all(pool, [(_ready,)] * workers)
    return pool


def _ready() -> None:
    """A worker's first task: the modules a run needs, imported."""
    from . import experiment  # noqa: F401


def run_point(
    config: ExperimentConfig, run_dir: str, verbose: bool = False, resume: bool = False
) -> dict[str, Any]:
    """Run one sweep point into ``run_dir`` (a worker task), or continue it from its
    checkpoints with ``resume``: never raises for a run's own failure, which is
    returned as ``status`` and ``error``.

    Parameters
    ----------
    config : ExperimentConfig
        The point's configuration.
    run_dir : str
        Its run folder.
    verbose : bool
        Show the run's own lines and progress.
    resume : bool
        Continue the folder from its checkpoints.

    Returns
    -------
    dict
        ``status``, ``error`` (empty unless it failed) and ``wall_s``.
    """
    from .experiment import run_experiment

    start = time.perf_counter()
    try:
        run_experiment(
            config,
            Path(run_dir),
            argv=["chute", "sweep"],
            workers=1,
            show_progress=verbose,
            log=(lambda s: print(s, file=sys.stderr)) if verbose else (lambda s: None),
            resume=resume,
        )
        status, error = folder_status(Path(run_dir)), ""
    except KeyboardInterrupt:
        status, error = "interrupted", "interrupted"
    except Exception as exc:  # noqa: BLE001  # one run's failure is recorded, not fatal
        status, error = "failed", f"{type(exc).__name__}: {exc}"
    if status == "failed" and not error:
        manifest = read_json(Path(run_dir) / "manifest.json")
        error = str(manifest.get("error", ""))
    return {"status": status, "error": error, "wall_s": round(time.perf_counter() - start, 3)}


def _table_rows(
    sweep: Sweep,
    out_dir: Path,
    outcome: dict[int, dict[str, Any]],
    done: dict[int, list[dict[str, Any]]],
) -> list[dict[str, Any]]:
    """The table's rows; ``done`` keeps the rows of complete runs between calls (a
    complete run does not change), so its files are read once per sweep."""
    rows: list[dict[str, Any]] = []
    for p in sweep.points():
        if p.index in done:
            rows.extend(done[p.index])
            continue
        run_dir = point_dir(out_dir, p)
        info = outcome.get(p.index, {})
        status = folder_status(run_dir)
        base = {
            "run": p.key,
            "point": p.index,
            "replicate": p.replicate,
            "seed": p.config.seed,
            **{k: p.labels.get(k, "") for k in sweep.keys},
            "status": status,
            "wall_s": info.get("wall_s", ""),
            "error": info.get("error", ""),
        }
        summary = None
        if status == "complete":
            try:
                summary = read_json(run_dir / "summary.json")
            except ResultsError:
                summary = None
        if summary is None:
            rows.append({**base, "chute": ""})
            continue
        manifest = read_json(run_dir / "manifest.json")
        if base["wall_s"] == "":
            base["wall_s"] = manifest.get("wall_s", "")
        mine = []
        for chute, c in summary["chutes"].items():
            row = {**base, "chute": chute}
            row.update({k: c[k] for k in COUNT_COLUMNS})
            scores = c.get("scores") or {}  # null: the chute could not be scored
            row.update({k: scores.get(k, "") for k in SCORE_COLUMNS})
            if not scores:
                row["error"] = c.get("score_error", "not scored")
            mine.append(row)
        done[p.index] = mine
        rows.extend(mine)
    return rows


def table_columns(sweep: Sweep) -> list[str]:
    """Columns of ``table.csv``.

    Parameters
    ----------
    sweep : Sweep
        The resolved sweep file.

    Returns
    -------
    list of str
        The point's index, the axes, the seed, the status and the scores per chute.
    """
    return [
        "run",
        "point",
        "replicate",
        "seed",
        *sweep.keys,
        "chute",
        "status",
        "wall_s",
        "error",
        *COUNT_COLUMNS,
        *SCORE_COLUMNS,
    ]


def write_table(
    sweep: Sweep,
    out_dir: Path,
    outcome: dict[int, dict[str, Any]],
    done: dict[int, list[dict[str, Any]]] | None = None,
) -> Path:
    """Write ``table.csv`` (atomically) from the run folders as they are now (``done``:
    the rows of complete runs read by an earlier call).

    Parameters
    ----------
    sweep : Sweep
        The resolved sweep file.
    out_dir : pathlib.Path
        The sweep folder.
    outcome : dict
        Per point index, its status, error and wall time so far.
    done : dict or None
        Per point index, rows already read from its complete run folder.

    Returns
    -------
    pathlib.Path
        ``table.csv``.
    """
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=table_columns(sweep), lineterminator="\n")
    w.writeheader()
    for row in _table_rows(sweep, out_dir, outcome, {} if done is None else done):
        w.writerow({k: (repr(v) if isinstance(v, float) else v) for k, v in row.items()})
    path = out_dir / "table.csv"
    write_atomic(path, buf.getvalue())
    return path


@dataclass
class SweepOutcome:
    """What :func:`run_sweep` did."""

    total: int
    skipped: int
    complete: int
    failed: int
    interrupted: int
    table: Path
    wall_s: float
    statuses: dict[str, str] = field(default_factory=dict)


def point_dir(out_dir: Path, point: SweepPoint) -> Path:
    """The run folder of ``point`` in the sweep folder ``out_dir``, reached through no
    link (a sweep folder from someone else may link a run folder anywhere)."""
    return folder_inside(Path(out_dir), Path(out_dir) / "runs" / point.key)


def prepare(sweep: Sweep, out_dir: Path) -> None:
    """Create the sweep folder, or check that an existing one holds the same sweep; take
    its lock, so that one sweep at a time writes it.

    Parameters
    ----------
    sweep : Sweep
        The resolved sweep file.
    out_dir : pathlib.Path
        The sweep folder.

    Raises
    ------
    ResultsError
        ``out_dir`` holds another sweep, is not a sweep folder, or is locked by another
        writer.
    """
    prepare_marked_folder(out_dir, "sweep.toml", sweep_toml(sweep), "sweep", ("runs",))


def run_sweep(
    sweep: Sweep,
    out_dir: Path,
    *,
    workers: int | None = None,
    executor: Executor | None = None,
    progress: bool = True,
    verbose: bool = False,
    stream: Any = None,
) -> SweepOutcome:
    """Run every point not yet complete; write ``table.csv`` after each run finishes.

    ``executor`` (e.g. a Dask ``Client.get_executor()``) runs the points if
    given; otherwise a process pool of ``workers`` (default: the machine's
    cores), or the points one by one in this process when ``workers == 1``.

    Parameters
    ----------
    sweep : Sweep
        The resolved sweep file.
    out_dir : pathlib.Path
        The sweep folder (made, or continued).
    workers : int or None
        Processes for the points; None for the machine's cores.
    executor : concurrent.futures.Executor or None
        Runs the points instead of a pool of this machine's.
    progress : bool
        Show a progress bar.
    verbose : bool
        Show every run's own lines.
    stream : file or None
        Where the progress bar is drawn; None for standard error.

    Returns
    -------
    SweepOutcome
        How many points there were, were skipped (complete before), completed, failed
        or were interrupted; the path of ``table.csv``; the wall time.

    Raises
    ------
    ResultsError
        ``out_dir`` holds another sweep or is locked by another writer.
    KeyboardInterrupt
        Ctrl-C or SIGTERM; run the same command again to continue.
    """
    # A SIGTERM stops the sweep as an interrupt does: workers are stopped, and each
    # run they were doing is marked interrupted (and continued on the next call).
    with sigterm_raises(KeyboardInterrupt):
        try:
            return _run_sweep(sweep, Path(out_dir), workers, executor, progress, verbose, stream)
        finally:
            unlock_folder(Path(out_dir))


def _run_sweep(
    sweep: Sweep,
    out_dir: Path,
    workers: int | None,
    executor: Executor | None,
    progress: bool,
    verbose: bool,
    stream: Any,
) -> SweepOutcome:
    prepare(sweep, out_dir)
    start = time.perf_counter()
    points = sweep.points()
    todo: list[SweepPoint] = []
    resume: set[int] = set()
    for p in points:
        run_dir = point_dir(out_dir, p)
        status = folder_status(run_dir)
        if run_dir.exists() and status != "missing":
            _check_same_config(run_dir, p)
        if status == "complete":
            continue
        if status in ("running", "interrupted"):
            resume.add(p.index)  # killed or stopped: continue from its checkpoints
        elif run_dir.exists():
            shutil.rmtree(run_dir)  # a failed or half-made run is done again from scratch
        todo.append(p)
    bar = SweepProgress(len(points), len(points) - len(todo), stream) if progress else None
    outcome: dict[int, dict[str, Any]] = {}
    done: dict[int, list[dict[str, Any]]] = {}  # table rows of complete runs

    def finished(p: SweepPoint, info: dict[str, Any]) -> None:
        outcome[p.index] = info
        if bar:
            bar.finished(info["status"] == "complete")
        write_table(sweep, out_dir, outcome, done)

    write_table(sweep, out_dir, outcome, done)
    n_workers = workers if workers is not None else (os.cpu_count() or 1)
    if executor is None and (n_workers <= 1 or len(todo) <= 1):
        for p in todo:
            folder_s = str(point_dir(out_dir, p))
            finished(p, run_point(p.config, folder_s, verbose, p.index in resume))
    else:
        _run_parallel(todo, out_dir, executor, n_workers, verbose, resume, finished)
    if bar:
        bar.close()
    statuses = {p.key: folder_status(point_dir(out_dir, p)) for p in points}
    counts = {s: sum(v == s for v in statuses.values()) for s in ("complete", "interrupted")}
    return SweepOutcome(
        total=len(points),
        skipped=len(points) - len(todo),
        complete=counts["complete"],
        failed=len(points) - counts["complete"] - counts["interrupted"],
        interrupted=counts["interrupted"],
        table=out_dir / "table.csv",
        wall_s=time.perf_counter() - start,
        statuses=statuses,
    )


def _run_parallel(
    todo: Sequence[SweepPoint],
    out_dir: Path,
    executor: Executor | None,
    n_workers: int,
    verbose: bool,
    resume: set[int],
    finished: Callable[[SweepPoint, dict[str, Any]], None],
) -> None:
    own = executor is None
    pool: Executor
    if executor is None:
        pool = local_pool(min(n_workers, len(todo)))
    else:
        pool = executor
    dask = not isinstance(pool, ProcessPoolExecutor)
    extra: dict[str, Any] = {"pure": False} if dask else {}  # Dask: never merge two runs
    try:
        calls = [(run_point, p.config, str(point_dir(out_dir, p)), verbose, p.index in resume)
                 for p in todo]  # fmt: skip
        futures: dict[Future[dict[str, Any]], SweepPoint] = dict(
            zip(submit_all(pool, calls, **extra), todo, strict=True)
        )
        pending = set(futures)
        while pending:
            done, pending = wait(pending, timeout=1.0, return_when=FIRST_COMPLETED)
            for f in done:
                try:
                    info = f.result()
                except Exception as exc:  # noqa: BLE001  # a worker died: record, go on
                    info = {"status": "failed", "error": f"{type(exc).__name__}: {exc}"}
                finished(futures[f], info)
    except BaseException:
        if own and isinstance(pool, ProcessPoolExecutor):  # ours, not a Dask client's
            stop_pool(pool, wait=True)
        raise
    finally:
        if own:
            pool.shutdown(wait=True)


def check_scheduler(address: str) -> tuple[str, int]:
    """The host and port of a Dask scheduler address, ``tcp://HOST:PORT`` (the one
    scheme supported); anything else is refused with what is allowed.

    Parameters
    ----------
    address : str
        The address as given to ``--scheduler``.

    Returns
    -------
    tuple of (str, int)
        The host and the port.

    Raises
    ------
    ConfigError
        Another scheme, no port, or a port out of range.
    """
    allowed = "tcp://HOST:PORT (Dask's tcp scheme; tls://, ucx:// and inproc:// are not supported)"
    host, _, port = (
        address[len("tcp://") :].rpartition(":") if address.startswith("tcp://") else ("", "", "")
    )
    if not (host and port.isdigit() and 0 < int(port) < 65536 and "/" not in host):
        raise ConfigError(f"--scheduler {address!r} is not allowed: {allowed}")
    return host.strip("[]"), int(port)


def dask_executor(address: str, timeout_s: float = 30.0) -> tuple[Executor, Any]:
    """A ``concurrent.futures`` executor on the Dask scheduler at ``address``, and the
    client to close afterwards. Needs the optional ``dask`` extra. A scheduler that
    refuses the connection, or accepts it and never answers, is an error within
    ``timeout_s`` (and a few seconds).

    Parameters
    ----------
    address : str
        The scheduler's address, ``tcp://HOST:PORT``.
    timeout_s : float
        How long to wait for the scheduler.

    Returns
    -------
    tuple
        The executor and the ``distributed.Client`` behind it.

    Raises
    ------
    ConfigError
        A malformed address, ``dask`` not installed, or no scheduler that answers
        within ``timeout_s``.
    """
    host, port = check_scheduler(address)
    try:
        from distributed import Client
    except ImportError:
        raise ConfigError(
            f"--scheduler {address}: Dask is not installed; "
            "pip install 'chute-flow[dask]' (or dask[distributed])"
        ) from None
    try:  # fail fast on a refused connection
        socket.create_connection((host, port), timeout=min(10.0, timeout_s)).close()
    except OSError as exc:
        raise ConfigError(f"--scheduler {address}: cannot reach the scheduler ({exc})") from None
    box: dict[str, Any] = {}

    def connect() -> None:
        try:
            box["client"] = Client(address, timeout=timeout_s)
        except Exception as exc:  # noqa: BLE001  # reported below, with the address
            box["error"] = exc

    thread = threading.Thread(target=connect, name="dask-connect", daemon=True)
    thread.start()
    thread.join(timeout_s + 5.0)
    if thread.is_alive() or "error" in box:
        why = box.get("error", f"no answer within {timeout_s:g} s")
        raise ConfigError(f"--scheduler {address}: cannot reach the scheduler ({why})")
    client = box["client"]
    return client.get_executor(), client


def read_table(path: Path) -> list[dict[str, str]]:
    """Rows of a sweep's ``table.csv`` as text.

    Parameters
    ----------
    path : pathlib.Path
        A ``table.csv``.

    Returns
    -------
    list of dict
        One dict per row, column name to the text in the cell.
    """
    try:
        with Path(path).open(newline="") as fh:
            return list(csv.DictReader(fh))
    except FileNotFoundError:
        raise ResultsError(f"{path} does not exist") from None


def summarise(rows: Iterable[dict[str, str]]) -> str:
    """One line per status count, for the terminal.

    Parameters
    ----------
    rows : iterable of dict
        The rows of ``table.csv``.

    Returns
    -------
    str
        Lines such as ``complete: 12``.
    """
    rows = list(rows)
    runs = {r["run"]: r["status"] for r in rows}
    parts = [f"{sum(s == k for s in runs.values())} {k}" for k in sorted(set(runs.values()))]
    return f"{len(runs)} runs: " + ", ".join(parts)
