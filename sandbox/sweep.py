"""Parameter sweeps: many experiments from one base configuration, run in parallel.

A sweep file (TOML) names a base configuration and the axes to vary::

    name = "e-vs-geometry"
    base = "two_chutes.toml"      # relative to the sweep file; or a [base] table; or absent
    replicates = 3                # seed replicates of every point

    [axes]                        # the cartesian product of these values
    "physics.restitution_grain_grain" = [0.1, 0.4]
    "feed.batches" = [4, 8]

or, instead of ``[axes]``, a list of points, each a table of settings::

    [[points]]
    "physics.restitution_grain_grain" = 0.1
    [[points]]
    "physics.restitution_grain_grain" = 0.4
    "feed.batches" = 4

A setting is a dotted key into the configuration (``physics.dt_s``, ``seed``),
``chutes`` (a list of chute tables replacing the base's), or
``chutes.<name>.<key>`` (one parameter of the base's chute called ``<name>``;
``*`` for every chute). Nested tables (``[axes.physics]``) mean the same as
dotted keys.

Every run is a pure function of its resolved configuration, seed inside:
replicate ``r`` has the seed drawn from ``SeedSequence(seed, spawn_key=(r,))``
(the same for every point, so that points are compared on common random
numbers). A run lives in ``DIR/runs/<hash>/`` (the hash of its resolved
configuration), with the layout of ``chute run``; ``DIR/table.csv`` lists every
run and chute with its parameters, status, wall time and scores. Re-running
the same sweep skips completed runs, continues killed or interrupted ones from
their checkpoints (as ``chute run --resume``) and redoes failed ones.
"""

from __future__ import annotations

import copy
import csv
import functools
import hashlib
import io
import json
import multiprocessing as mp
import os
import shutil
import signal
import socket
import sys
import time
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import FIRST_COMPLETED, Executor, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass, field
from itertools import product
from pathlib import Path
from typing import Any

import numpy as np
import tomli_w

from . import config as cfgmod
from . import results
from .config import ExperimentConfig
from .errors import ConfigError, ResultsError, bad
from .experiment import StatusLine, sigterm_raises, stop_pool

SCHEDULER_ENV = "CHUTE_SCHEDULER"
"""Environment variable naming a Dask scheduler (``tcp://HOST:PORT``) for ``chute sweep``."""

SCORE_COLUMNS = (
    "yield_loss",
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
_TOP = {"name", "base", "replicates", "axes", "points"}


@dataclass(frozen=True)
class SweepPoint:
    """One run of a sweep: its settings, replicate, resolved configuration and hash."""

    index: int
    settings: dict[str, Any]
    replicate: int
    config: ExperimentConfig
    key: str

    @property
    def labels(self) -> dict[str, str]:
        """The settings as short text, for tables and plots."""
        return {k: label(v) for k, v in self.settings.items()}


@dataclass(frozen=True)
class Sweep:
    """A parsed sweep: the base configuration (as plain data) and its points' settings."""

    name: str
    base: dict[str, Any]
    settings: tuple[dict[str, Any], ...]
    replicates: int
    keys: tuple[str, ...]
    source: dict[str, Any] = field(default_factory=dict)

    def points(self) -> list[SweepPoint]:
        """Every run, in order: settings outer, replicates inner."""
        return list(self._points)

    @functools.cached_property
    def _points(self) -> tuple[SweepPoint, ...]:
        # resolved and validated once: each point builds a whole configuration
        out: list[SweepPoint] = []
        for s in self.settings:
            for r in range(self.replicates):
                cfg = resolve(self.base, s, r)
                out.append(SweepPoint(len(out), s, r, cfg, config_hash(cfg)))
        return tuple(out)


def label(value: Any) -> str:
    """Short text for a setting's value: chute lists by their names."""
    if isinstance(value, list) and value and all(isinstance(v, dict) for v in value):
        return "+".join(str(v.get("name", v.get("kind", "?"))) for v in value)
    if isinstance(value, dict):
        return str(value.get("name", json.dumps(value, sort_keys=True)))
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)


def config_hash(config: ExperimentConfig) -> str:
    """16 hex digits of the SHA-256 of the resolved configuration (canonical JSON)."""
    text = json.dumps(cfgmod.to_dict(config), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def replicate_seed(seed: int, replicate: int) -> int:
    """The seed of replicate ``replicate``: an independent stream spawned from ``seed``."""
    state = np.random.SeedSequence(seed, spawn_key=(replicate,)).generate_state(1, np.uint64)
    return int(state[0] >> np.uint64(1))  # the configuration allows seeds < 2**63


def _flatten(table: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested tables as dotted keys: ``{"physics": {"dt_s": v}}`` is ``{"physics.dt_s": v}``."""
    out: dict[str, Any] = {}
    for k, v in table.items():
        if isinstance(v, dict):
            out.update(_flatten(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def _apply(data: dict[str, Any], key: str, value: Any) -> None:
    """Set one dotted setting in a configuration's plain data, in place."""
    parts = key.split(".")
    if parts[0] == "chutes":
        if len(parts) == 1:
            chutes = value if isinstance(value, list) else [value]
            if not chutes or not all(isinstance(c, dict) for c in chutes):
                raise bad(key, value, "a chute table or a list of chute tables")
            data["chutes"] = copy.deepcopy(chutes)
            return
        if len(parts) != 3:
            raise bad(key, value, "a setting 'chutes', or 'chutes.<name>.<key>'")
        name, field_ = parts[1], parts[2]
        hits = [c for c in data["chutes"] if name in ("*", c.get("name", c.get("kind")))]
        if not hits:
            names = [c.get("name", c.get("kind")) for c in data["chutes"]]
            raise bad(key, value, f"a chute of the base configuration: one of {names} or '*'")
        for c in hits:
            c[field_] = value
        return
    node = data
    for p in parts[:-1]:
        if not isinstance(node.get(p), dict):
            raise bad(key, value, f"a setting inside a known section ({p!r} is not one)")
        node = node[p]
    node[parts[-1]] = value


def resolve(base: dict[str, Any], settings: dict[str, Any], replicate: int) -> ExperimentConfig:
    """The validated configuration of one run."""
    data = copy.deepcopy(base)
    for key, value in settings.items():
        _apply(data, key, value)
    data["seed"] = replicate_seed(int(data.get("seed", 1)), replicate)
    try:
        return cfgmod.from_dict(data)
    except ConfigError as exc:
        where = ", ".join(f"{k} = {label(v)}" for k, v in settings.items())
        raise ConfigError(f"sweep point ({where}, replicate {replicate}): {exc}") from None


def from_dict(data: dict[str, Any], folder: Path | None = None) -> Sweep:
    """Parse and check a sweep (every point's configuration is built and validated)."""
    if not isinstance(data, dict):
        raise bad("sweep", data, "a table")
    unknown = sorted(set(data) - _TOP)
    if unknown:
        raise ConfigError(
            f"{unknown[0]} is not a known sweep key; allowed: " + ", ".join(sorted(_TOP))
        )
    name = data.get("name", "sweep")
    if not isinstance(name, str) or not name:
        raise bad("name", name, "a non-empty string")
    reps = data.get("replicates", 1)
    if not isinstance(reps, int) or isinstance(reps, bool) or not 1 <= reps <= 10_000:
        raise bad("replicates", reps, "a whole number from 1 to 10000")
    base_spec = data.get("base", {})
    if isinstance(base_spec, str):
        path = (folder or Path.cwd()) / base_spec
        base = cfgmod.to_dict(cfgmod.load(path))
    elif isinstance(base_spec, dict):
        base = cfgmod.to_dict(cfgmod.from_dict(base_spec))
    else:
        raise bad("base", base_spec, "a path to a configuration file or a [base] table")
    if "axes" in data and "points" in data:
        raise ConfigError(
            "a sweep has [axes] (a cartesian product) or [[points]] (a list), not both"
        )
    settings: list[dict[str, Any]]
    if "axes" in data:
        if not isinstance(data["axes"], dict) or not data["axes"]:
            raise bad("axes", data["axes"], "a table of settings, each a list of values")
        axes = _flatten(data["axes"])
        for k, v in axes.items():
            if not isinstance(v, list) or not v:
                raise bad(f"axes.{k}", v, "a non-empty list of values")
        keys = tuple(axes)
        settings = [dict(zip(keys, combo, strict=True)) for combo in product(*axes.values())]
    elif "points" in data:
        pts = data["points"]
        if not isinstance(pts, list) or not pts or not all(isinstance(p, dict) for p in pts):
            raise bad("points", pts, "a non-empty list of [[points]] tables")
        settings = [_flatten(p) for p in pts]
        keys = tuple(dict.fromkeys(k for s in settings for k in s))
    else:
        settings, keys = [{}], ()
    sweep = Sweep(name, base, tuple(settings), reps, keys, source=data)
    points = sweep.points()  # builds and validates every configuration now
    seen: dict[str, int] = {}
    for p in points:
        if p.key in seen:
            raise ConfigError(
                f"sweep points {seen[p.key]} and {p.index} resolve to the same configuration "
                f"({p.labels}); remove the duplicate"
            )
        seen[p.key] = p.index
    return sweep


def load(path: str | Path) -> Sweep:
    """Read a sweep file; a relative ``base`` path is taken from the sweep file's folder."""
    path = Path(path)
    return from_dict(cfgmod.read_toml(path, "sweep file"), path.parent)


def sweep_toml(sweep: Sweep) -> str:
    """The sweep as run: the base resolved inline, so the folder stands alone."""
    data: dict[str, Any] = {"name": sweep.name, "replicates": sweep.replicates, "base": sweep.base}
    if "axes" in sweep.source:
        data["axes"] = _flatten(sweep.source["axes"])
    elif "points" in sweep.source:
        data["points"] = list(sweep.settings)
    return tomli_w.dumps(data)


# --- running --------------------------------------------------------------------------


def run_status(run_dir: Path) -> str:
    """``complete``, ``failed``, ``interrupted``, ``running`` or ``missing``."""
    try:
        manifest = results.read_json(run_dir / "manifest.json")
    except ResultsError:
        return "missing"
    status = manifest.get("status") if isinstance(manifest, dict) else None
    return status if isinstance(status, str) else "missing"


def _check_same_config(run_dir: Path, point: SweepPoint) -> None:
    """A run folder's configuration must be the point's: a hash names one config only."""
    try:
        stored = cfgmod.load(run_dir / "config.toml")
    except ConfigError as exc:
        raise ResultsError(f"{run_dir}: unreadable config.toml ({exc})") from None
    if cfgmod.to_dict(stored) != cfgmod.to_dict(point.config):
        raise ResultsError(
            f"{run_dir} holds a different configuration from sweep point {point.index} "
            "with the same hash; move that folder away"
        )


def _init_worker() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles interrupts


def run_point(
    config: ExperimentConfig, run_dir: str, verbose: bool = False, resume: bool = False
) -> dict[str, Any]:
    """Run one sweep point into ``run_dir`` (a worker task), or continue it from its
    checkpoints with ``resume``: never raises for a run's own failure, which is
    returned as ``status`` and ``error``."""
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
        status, error = run_status(Path(run_dir)), ""
    except KeyboardInterrupt:
        status, error = "interrupted", "interrupted"
    except Exception as exc:  # noqa: BLE001  # one run's failure is recorded, not fatal
        status, error = "failed", f"{type(exc).__name__}: {exc}"
    if status == "failed" and not error:
        manifest = results.read_json(Path(run_dir) / "manifest.json")
        error = str(manifest.get("error", ""))
    return {"status": status, "error": error, "wall_s": round(time.perf_counter() - start, 3)}


class SweepProgress(StatusLine):
    """A progress bar: runs done, failed, skipped, and the time left."""

    def __init__(self, total: int, skipped: int, stream: Any = None, width: int = 30) -> None:
        super().__init__(stream)
        self.total, self.skipped = total, skipped
        self.done = self.failed = 0
        self.width = width

    def line(self) -> str:
        finished = self.skipped + self.done + self.failed
        frac = finished / self.total if self.total else 1.0
        bar = "#" * int(round(frac * self.width))
        elapsed = time.perf_counter() - self.start
        ran = self.done + self.failed
        todo = self.total - finished
        eta = f"{elapsed / ran * todo:.0f} s" if ran else "?"
        return (
            f"[{bar:<{self.width}}] {finished}/{self.total} runs "
            f"({self.skipped} already done, {self.failed} failed) "
            f"{elapsed:.0f} s, ETA {eta}"
        )

    def update(self, *, force: bool = False) -> None:
        self.show(force=force)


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
        run_dir = out_dir / "runs" / p.key
        info = outcome.get(p.index, {})
        status = run_status(run_dir)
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
                summary = results.read_json(run_dir / "summary.json")
            except ResultsError:
                summary = None
        if summary is None:
            rows.append({**base, "chute": ""})
            continue
        manifest = results.read_json(run_dir / "manifest.json")
        if base["wall_s"] == "":
            base["wall_s"] = manifest.get("wall_s", "")
        mine = []
        for chute, c in summary["chutes"].items():
            row = {**base, "chute": chute}
            row.update({k: c[k] for k in COUNT_COLUMNS})
            row.update({k: c["scores"][k] for k in SCORE_COLUMNS})
            mine.append(row)
        done[p.index] = mine
        rows.extend(mine)
    return rows


def table_columns(sweep: Sweep) -> list[str]:
    """Columns of ``table.csv``."""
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
    the rows of complete runs read by an earlier call)."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=table_columns(sweep), lineterminator="\n")
    w.writeheader()
    for row in _table_rows(sweep, out_dir, outcome, {} if done is None else done):
        w.writerow({k: (repr(v) if isinstance(v, float) else v) for k, v in row.items()})
    path = out_dir / "table.csv"
    results.write_atomic(path, buf.getvalue())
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


def prepare(sweep: Sweep, out_dir: Path) -> None:
    """Create the sweep folder, or check that an existing one holds the same sweep."""
    out_dir = Path(out_dir)
    text = sweep_toml(sweep)
    marker = out_dir / "sweep.toml"
    if marker.exists():
        if marker.read_text() != text:
            raise ResultsError(
                f"{out_dir} holds a different sweep (its sweep.toml differs); "
                "use another --out folder or the same sweep file"
            )
    else:
        if out_dir.exists() and any(out_dir.iterdir()):
            raise ResultsError(f"{out_dir} exists, is not empty and holds no sweep.toml")
        out_dir.mkdir(parents=True, exist_ok=True)
        results.write_atomic(marker, text)
    (out_dir / "runs").mkdir(exist_ok=True)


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
    """
    # A SIGTERM stops the sweep as an interrupt does: workers are stopped, and each
    # run they were doing is marked interrupted (and continued on the next call).
    with sigterm_raises(KeyboardInterrupt):
        return _run_sweep(sweep, Path(out_dir), workers, executor, progress, verbose, stream)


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
        run_dir = out_dir / "runs" / p.key
        status = run_status(run_dir)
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
            if info["status"] == "complete":
                bar.done += 1
            else:
                bar.failed += 1
            bar.update(force=True)
        write_table(sweep, out_dir, outcome, done)

    write_table(sweep, out_dir, outcome, done)
    if bar:
        bar.update(force=True)
    n_workers = workers if workers is not None else (os.cpu_count() or 1)
    if executor is None and (n_workers <= 1 or len(todo) <= 1):
        for p in todo:
            point_dir = str(out_dir / "runs" / p.key)
            finished(p, run_point(p.config, point_dir, verbose, p.index in resume))
    else:
        _run_parallel(todo, out_dir, executor, n_workers, verbose, resume, finished)
    if bar:
        bar.close()
    statuses = {p.key: run_status(out_dir / "runs" / p.key) for p in points}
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
        ctx = mp.get_context("spawn")
        pool = ProcessPoolExecutor(
            min(n_workers, len(todo)), mp_context=ctx, initializer=_init_worker
        )
    else:
        pool = executor
    extra: dict[str, Any] = {} if own else {"pure": False}  # Dask: never merge two runs
    try:
        futures: dict[Future[dict[str, Any]], SweepPoint] = {
            pool.submit(
                run_point,
                p.config,
                str(out_dir / "runs" / p.key),
                verbose,
                p.index in resume,
                **extra,
            ): p
            for p in todo
        }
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


def dask_executor(address: str) -> tuple[Executor, Any]:
    """A ``concurrent.futures`` executor on the Dask scheduler at ``address``, and the
    client to close afterwards. Needs the optional ``dask`` extra."""
    try:
        from distributed import Client
    except ImportError:
        raise ConfigError(
            f"--scheduler {address}: Dask is not installed; "
            "pip install 'chute-flow[dask]' (or dask[distributed])"
        ) from None
    if address.startswith("tcp://"):  # fail fast on a refused connection
        host, _, port = address[len("tcp://") :].rpartition(":")
        try:
            socket.create_connection((host, int(port)), timeout=10).close()
        except (OSError, ValueError) as exc:
            raise ConfigError(
                f"--scheduler {address}: cannot reach the scheduler ({exc})"
            ) from None
    try:
        client = Client(address, timeout=30)
    except OSError as exc:
        raise ConfigError(f"--scheduler {address}: cannot reach the scheduler ({exc})") from None
    return client.get_executor(), client


def read_table(path: Path) -> list[dict[str, str]]:
    """Rows of a sweep's ``table.csv`` as text."""
    try:
        with Path(path).open(newline="") as fh:
            return list(csv.DictReader(fh))
    except FileNotFoundError:
        raise ResultsError(f"{path} does not exist") from None


def summarise(rows: Iterable[dict[str, str]]) -> str:
    """One line per status count, for the terminal."""
    rows = list(rows)
    runs = {r["run"]: r["status"] for r in rows}
    parts = [f"{sum(s == k for s in runs.values())} {k}" for k in sorted(set(runs.values()))]
    return f"{len(runs)} runs: " + ", ".join(parts)
