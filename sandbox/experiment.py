"""A geometry experiment end to end: simulate every chute, record, score, draw.

:func:`run_experiment` writes a run folder (see :mod:`sandbox.results`);
:func:`score_run` and :func:`render_run` work from a saved folder alone, so
``chute score`` and ``chute render`` never re-simulate.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import math
import multiprocessing as mp
import os
import pickle
import platform
import shutil
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

from analysis.boxcount import discriminant
from analysis.linescan import (
    FeedScore,
    LadderRung,
    Outline,
    dispersion_ladder,
    frames_from_exits,
    score_exits,
)

from . import config as cfgmod
from . import render, results
from .config import ExperimentConfig, GrainConfig
from .errors import ResultsError
from .run import INVARIANT_LIMITS, STOP, ChuteResult, Progress, simulate_chute, violations

STATUS = ("running", "complete", "failed", "interrupted")
LADDER_BOX_M = (0.002, 0.003, 0.005, 0.008, 0.012, 0.02, 0.03, 0.05)
"""Box sizes (metres) of the dispersion-against-box-size plot."""


def versions() -> dict[str, str]:
    """Versions of Python, this toolkit and its dependencies."""
    out = {"python": platform.python_version()}
    for pkg in ("chute-flow", "pymunk", "numpy", "scipy", "matplotlib", "tomli_w"):
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            out[pkg] = "not installed"
    return out


def chute_streams(seed: int, n: int) -> list[np.random.SeedSequence]:
    """Independent random streams, one per chute, spawned from the run's seed."""
    return np.random.SeedSequence(seed).spawn(n)


_queue: Any = None


def _init_worker(queue: Any) -> None:
    global _queue
    _queue = queue
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles interrupts


class Checkpoints:
    """A run folder's ``checkpoints/``: per chute, the loop state while it runs
    (``<chute>.state.pkl``, rewritten every ``every_s`` of wall time) and its
    result once done (``<chute>.result.pkl``). Pickles: load only your own runs."""

    def __init__(self, folder: Path, every_s: float = 60.0) -> None:
        self.folder = Path(folder)
        self.every_s = every_s

    def state_path(self, chute: str) -> Path:
        return self.folder / f"{chute}.state.pkl"

    def result_path(self, chute: str) -> Path:
        return self.folder / f"{chute}.result.pkl"

    def state(self, chute: str) -> bytes | None:
        p = self.state_path(chute)
        return p.read_bytes() if p.is_file() else None

    def result(self, chute: str) -> ChuteResult | None:
        p = self.result_path(chute)
        if not p.is_file():
            return None
        r = pickle.loads(p.read_bytes())
        if not isinstance(r, ChuteResult):
            raise ResultsError(f"{p} does not hold a chute result")
        return r

    def save_state(self, chute: str, blob: bytes) -> None:
        self.folder.mkdir(exist_ok=True)
        results.write_atomic(self.state_path(chute), blob)

    def save_result(self, r: ChuteResult) -> None:
        self.folder.mkdir(exist_ok=True)
        results.write_atomic(self.result_path(r.chute), pickle.dumps(r))
        self.state_path(r.chute).unlink(missing_ok=True)


def _simulate_one(
    config: ExperimentConfig,
    index: int,
    stream: np.random.SeedSequence,
    progress: Callable[[Progress], None] | None,
    ck: Checkpoints | None,
) -> ChuteResult:
    name = config.chutes[index].name
    if ck is not None and (done := ck.result(name)) is not None:
        return done  # finished before the run was interrupted
    r = simulate_chute(
        config,
        config.chutes[index],
        np.random.default_rng(stream),
        progress=progress,
        checkpoint=(lambda blob: ck.save_state(name, blob)) if ck is not None else None,
        checkpoint_every_s=ck.every_s if ck is not None else math.inf,
        resume=ck.state(name) if ck is not None else None,
    )
    if ck is not None:
        ck.save_result(r)
    return r


def _simulate(
    config: ExperimentConfig,
    index: int,
    stream: np.random.SeedSequence,
    ck: Checkpoints | None = None,
) -> ChuteResult:
    report = _queue.put if _queue is not None else None
    return _simulate_one(config, index, stream, report, ck)


class StatusLine:
    """A status line on stderr: redrawn in place on a terminal at most twice a second,
    otherwise printed as a new line at most every 10 s. Subclasses say what
    :meth:`line` holds."""

    def __init__(self, stream: Any = None) -> None:
        self.stream = stream or sys.stderr
        self.start = time.perf_counter()
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.last = 0.0

    def line(self) -> str:
        raise NotImplementedError

    def show(self, *, force: bool = False) -> None:
        now = time.perf_counter()
        if not force and now - self.last < (0.5 if self.tty else 10.0):
            return
        self.last = now
        line = self.line()
        self.stream.write(("\r" + line + "\x1b[K") if self.tty else line + "\n")
        self.stream.flush()

    def close(self) -> None:
        if self.tty:
            self.stream.write("\n")
            self.stream.flush()


class ProgressLine(StatusLine):
    """Per chute, grains out of those planned."""

    def __init__(self, names: Sequence[str], stream: Any = None) -> None:
        super().__init__(stream)
        self.state = {n: "waiting" for n in names}

    def line(self) -> str:
        elapsed = time.perf_counter() - self.start
        return f"[{elapsed:5.0f} s] " + " | ".join(f"{n}: {s}" for n, s in self.state.items())

    def update(self, p: Progress | None = None, *, force: bool = False) -> None:
        if p is not None:
            self.state[p.chute] = f"t={p.t_s:.2f} s, out {p.exited}/{p.planned}"
        self.show(force=force)

    def done(self, name: str) -> None:
        self.state[name] = "done"
        self.show(force=True)


@contextlib.contextmanager
def sigterm_raises(exc: type[BaseException]) -> Iterator[None]:
    """Inside, a SIGTERM raises ``exc`` instead of ending the process unrecorded, and
    Ctrl-C raises KeyboardInterrupt as usual; either also stops a running chute at its
    next step (:class:`sandbox.run.StopRequest`: pymunk drops exceptions raised in its
    callbacks). In the main thread only: other threads cannot set signal handlers."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum: int, frame: Any) -> None:
        STOP.exc = exc
        raise exc

    def interrupt(signum: int, frame: Any) -> None:
        STOP.exc = KeyboardInterrupt
        raise KeyboardInterrupt

    old = signal.signal(signal.SIGTERM, handler)
    old_int = signal.getsignal(signal.SIGINT)
    if old_int is signal.default_int_handler:  # not where interrupts are ignored (workers)
        signal.signal(signal.SIGINT, interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)
        if old_int is signal.default_int_handler:
            signal.signal(signal.SIGINT, old_int)
        STOP.exc = None


def stop_pool(pool: ProcessPoolExecutor, *, wait: bool) -> None:
    """Stop a process pool now: SIGTERM to its workers (a running chute or run marks
    itself interrupted), queued work cancelled."""
    for proc in list(getattr(pool, "_processes", {}).values()):
        proc.terminate()
    pool.shutdown(wait=wait, cancel_futures=True)


def simulate_all(
    config: ExperimentConfig,
    workers: int | None = None,
    progress: ProgressLine | None = None,
    checkpoints: Checkpoints | None = None,
) -> list[ChuteResult]:
    """Simulate every chute, in parallel processes when ``workers > 1``.

    Each chute's result depends only on the configuration and its own
    stream, so serial and parallel runs give identical records. With
    ``checkpoints``, chutes checkpoint as they run and continue from what
    the folder holds (a finished chute's result, or its last state).
    """
    n = len(config.chutes)
    streams = chute_streams(config.seed, n)
    workers = min(n, os.cpu_count() or 1) if workers is None else max(1, min(workers, n))
    if workers == 1:
        out = []
        for i in range(n):
            r = _simulate_one(
                config, i, streams[i], progress.update if progress else None, checkpoints
            )
            if progress:
                progress.done(r.chute)
            out.append(r)
        return out
    ctx = mp.get_context("spawn")
    queue = ctx.Queue()
    pool = ProcessPoolExecutor(workers, mp_context=ctx, initializer=_init_worker, initargs=(queue,))
    try:
        futures: dict[Future[ChuteResult], int] = {
            pool.submit(_simulate, config, i, streams[i], checkpoints): i for i in range(n)
        }
        pending = set(futures)
        while pending:
            finished, pending = wait(pending, timeout=0.5, return_when=FIRST_COMPLETED)
            while not queue.empty():
                msg = queue.get_nowait()
                if progress:
                    progress.update(msg)
            for f in finished:
                f.result()  # raise a worker's error here
                if progress:
                    progress.done(config.chutes[futures[f]].name)
        return [f.result() for f in sorted(futures, key=futures.__getitem__)]
    except BaseException:
        stop_pool(pool, wait=False)
        raise
    finally:
        pool.shutdown(wait=True)


def score_records(
    config: ExperimentConfig, exits: dict[str, dict[str, np.ndarray]]
) -> dict[str, FeedScore]:
    """Scores per chute: frames and boxes from the run's own configuration."""
    outline = grain_outlines(config)
    out = {}
    for chute in config.chutes:
        ex = exits.get(chute.name)
        keep = ex["t"] >= config.score.t_start_s if ex is not None else None
        if ex is None or keep is None or int(np.sum(keep)) < 2:
            after = f" after score.t_start_s = {config.score.t_start_s} s" * bool(
                config.score.t_start_s
            )
            raise ResultsError(
                f"chute {chute.name!r} has fewer than 2 exit records to score{after}"
            )
        out[chute.name] = score_exits(
            ex["x"][keep],
            ex["t"][keep],
            ex["vy"][keep],
            chute.exit_width_m,
            frames=config.score.frames,
            box_m=config.score.box_m,
            radius_m=config.grains.radius_m,
            ejector=config.ejector,
            scan_speed_m_s=config.score.scan_speed_m_s,
            # the scan sees the front of a grain first: the image is the chute's mirrored in y
            angle=-ex["angle"][keep],
            outline=outline,
            touch_gap_m=config.score.touch_gap_m,
            kind=_kinds(config, ex, chute.name)[keep] if len(config.types) > 1 else None,
        )
    return out


def grain_outlines(config: ExperimentConfig) -> Outline | tuple[Outline, ...] | None:
    """How the scores see the grains: None for one type of disks (the exact disk
    formulas), one outline for one type of rice, one outline per type for a mixture."""

    def outline(t: GrainConfig) -> Outline:
        return (
            Outline(t.length_m, t.width_m, t.corner_radius_m)
            if t.rice
            else Outline.disk(0.5 * t.diameter_m)
        )

    if len(config.types) > 1:
        return tuple(outline(t) for t in config.types)
    return outline(config.grains) if config.grains.rice else None


def _mixture_sizes(
    config: ExperimentConfig, ex: dict[str, np.ndarray], chute: str
) -> tuple[np.ndarray, np.ndarray, list[str]] | None:
    """Each exit's width and length and type name, for drawing a mixture (None: one type)."""
    outlines = grain_outlines(config)
    if outlines is None or isinstance(outlines, Outline):  # one type (Outline is a tuple too)
        return None
    k = _kinds(config, ex, chute)
    widths = np.array([o.width_m for o in outlines])
    lengths = np.array([o.length_m for o in outlines])
    return widths[k], lengths[k], [config.types[i].name for i in k]


def _kinds(config: ExperimentConfig, ex: dict[str, np.ndarray], chute: str) -> np.ndarray:
    """Each exit's grain type index from its type name ("": a file from before
    mixtures, one type)."""
    names = {t.name: k for k, t in enumerate(config.types)} | {"": 0}
    unknown = sorted(set(ex["type"].tolist()) - set(names))
    if unknown:
        raise ResultsError(
            f"chute {chute!r}: exit records name grain types {unknown} that the "
            f"configuration does not have ({sorted(n for n in names if n)})"
        )
    return np.array([names[str(n)] for n in ex["type"]], dtype=np.int64)


def load_run(run_dir: Path) -> tuple[ExperimentConfig, dict[str, Any]]:
    """The configuration and manifest of a saved run, checked."""
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise ResultsError(f"{run_dir} is not a folder")
    manifest = results.read_json(run_dir / "manifest.json")
    results.check_version(manifest, run_dir / "manifest.json")
    return cfgmod.load(run_dir / "config.toml"), manifest


def score_run(run_dir: Path, other: Path | None = None) -> dict[str, dict[str, Any]]:
    """Scores of a saved run per chute; with ``other``, the discriminant d (A = run_dir)."""
    config, _ = load_run(run_dir)
    scores = score_records(config, results.read_exits(Path(run_dir) / "exits.csv"))
    out = {name: s.as_dict() for name, s in scores.items()}
    if other is not None:
        config_b, _ = load_run(other)
        scores_b = score_records(config_b, results.read_exits(Path(other) / "exits.csv"))
        common = [n for n in scores if n in scores_b]
        if not common:
            raise ResultsError(
                f"{run_dir} and {other} have no chute names in common "
                f"({sorted(scores)} vs {sorted(scores_b)})"
            )
        for name in common:
            out[name]["d"] = discriminant(scores[name].signal, scores_b[name].signal)
            out[name]["d_id"] = discriminant(
                scores[name].dispersion_signal, scores_b[name].dispersion_signal
            )
        out = {n: out[n] for n in common}
    return out


def ranking(scores: dict[str, dict[str, Any]]) -> list[str]:
    """Chutes from least to most yield loss to collateral ejection, the figure a
    sorter engineer acts on (ties: larger edge-corrected c first)."""
    return sorted(scores, key=lambda n: (scores[n]["yield_loss"], -scores[n]["c_donnelly"]))


def run_ladders(
    config: ExperimentConfig,
    exits: dict[str, dict[str, np.ndarray]],
    scores: dict[str, dict[str, Any]],
) -> dict[str, list[LadderRung]]:
    """Per chute in ``scores``, the count statistics (:class:`LadderRung`) over
    ``LADDER_BOX_M``, on the frames its scores were computed on (their span, frame count
    and scan speed)."""
    out = {}
    for chute in config.chutes:
        if chute.name not in scores:
            continue
        ex, sc = exits[chute.name], scores[chute.name]
        fr = frames_from_exits(
            ex["x"],
            ex["t"],
            sc["exit_width_m"],
            sc["frames"],
            scan_speed_m_s=sc["scan_speed_m_s"],
            t0_s=sc["t0_s"],
            t1_s=sc["t1_s"],
        )
        out[chute.name] = dispersion_ladder(fr, LADDER_BOX_M)
    return out


def render_run(
    run_dir: Path, dpi: int = 150, scores: dict[str, dict[str, Any]] | None = None
) -> list[Path]:
    """Re-draw a saved run's images from its files; returns the paths written.

    ``scores`` (as in ``summary.json``) saves scoring the records again when the
    caller has just computed them.
    """
    run_dir = Path(run_dir)
    config, _ = load_run(run_dir)
    exits = results.read_exits(run_dir / "exits.csv")
    if scores is None:
        scores = {n: s.as_dict() for n, s in score_records(config, exits).items()}
    written = []
    snaps = results.read_snapshots(run_dir / "snapshots.npz")
    p = run_dir / "snapshot.png"
    gr = config.grains
    width, length = (gr.width_m, gr.length_m) if gr.rice else (gr.diameter_m, None)
    if render.snapshot_figure(p, config.chutes, snaps, width, dpi, length) is not None:
        written.append(p)
    for chute in config.chutes:
        p = run_dir / f"linescan_{chute.name}.png"
        ex = exits[chute.name]
        render.linescan_figure(
            # the scan sees the front of a grain first: the image is the chute's mirrored in y
            p,
            chute.name,
            ex["x"],
            ex["t"],
            scores[chute.name],
            width,
            dpi,
            length,
            -ex["angle"],
            _mixture_sizes(config, ex, chute.name),
        )
        written.append(p)
    p = run_dir / "scores.png"
    render.scores_figure(p, scores, dpi)
    written.append(p)
    ladders = run_ladders(config, exits, scores)
    p = run_dir / "dispersion.png"
    render.dispersion_figure(p, ladders, dpi)
    written.append(p)
    return written


def _now() -> str:
    return _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")


class _Terminated(Exception):
    pass


def run_experiment(
    config: ExperimentConfig,
    out_dir: Path,
    *,
    argv: Sequence[str] = (),
    workers: int | None = None,
    show_progress: bool = True,
    log: Callable[[str], None] | None = None,
    checkpoint_every_s: float = 60.0,
    resume: bool = False,
) -> dict[str, Any]:
    """Simulate, record, score and draw; returns the summary written to ``summary.json``.

    ``out_dir`` must not exist or be empty, so that no earlier result is
    overwritten. ``manifest.json`` says ``running`` until the run ends as
    ``complete``, ``failed`` (with the error) or ``interrupted``. While it
    runs, each chute checkpoints into ``checkpoints/`` every
    ``checkpoint_every_s`` of wall time (removed when the run completes);
    ``resume=True`` continues a run folder that did not complete from there,
    with the folder's own ``config.toml`` (``config`` must equal it).
    """
    # A SIGTERM ends the run as "interrupted" in its manifest, never half-way silently.
    with sigterm_raises(_Terminated):
        return _run_experiment(
            config,
            Path(out_dir),
            argv,
            workers,
            show_progress,
            log,
            Checkpoints(Path(out_dir) / "checkpoints", checkpoint_every_s),
            resume,
        )


def resume_run(run_dir: Path, **kwargs: Any) -> dict[str, Any]:
    """Continue a run folder that did not complete (``chute run --resume DIR``)."""
    config, manifest = load_run(Path(run_dir))
    if manifest.get("status") == "complete":
        raise ResultsError(f"{run_dir} is complete: there is nothing to resume")
    return run_experiment(config, Path(run_dir), resume=True, **kwargs)


def _start_manifest(
    config: ExperimentConfig, out_dir: Path, argv: Sequence[str], workers: int | None, resume: bool
) -> dict[str, Any]:
    if resume:
        manifest: dict[str, Any] = results.read_json(out_dir / "manifest.json")
        if cfgmod.to_dict(cfgmod.load(out_dir / "config.toml")) != cfgmod.to_dict(config):
            raise ResultsError(f"{out_dir}: the configuration to resume is not the folder's own")
        was = manifest.get("versions", {}).get("pymunk")
        if was != versions()["pymunk"]:
            raise ResultsError(
                f"{out_dir} was run with pymunk {was}, this is {versions()['pymunk']}: "
                "its checkpoints cannot be resumed here"
            )
        manifest["resumed"] = [
            *manifest.get("resumed", []),
            {"at": _now(), "after": manifest["status"]},
        ]
        manifest.update(status="running", end=None)
        manifest.pop("error", None)
    else:
        results.new_output_folder(out_dir)
        results.write_atomic(out_dir / "config.toml", cfgmod.to_toml(config))
        manifest = {
            "format_version": results.FORMAT_VERSION,
            "status": "running",
            "command": list(argv),
            "seed": config.seed,
            "versions": versions(),
            "start": _now(),
            "end": None,
            "wall_s": None,
            "workers": workers,
        }
    results.write_json(out_dir / "manifest.json", manifest)
    return manifest


def _run_experiment(
    config: ExperimentConfig,
    out_dir: Path,
    argv: Sequence[str],
    workers: int | None,
    show_progress: bool,
    log: Callable[[str], None] | None,
    checkpoints: Checkpoints,
    resume: bool,
) -> dict[str, Any]:
    say = log or (lambda s: print(s, file=sys.stderr))
    manifest = _start_manifest(config, out_dir, argv, workers, resume)
    start = time.perf_counter()
    progress = ProgressLine([c.name for c in config.chutes]) if show_progress else None
    status = "failed"
    try:
        sims = simulate_all(config, workers, progress, checkpoints)
        if progress:
            progress.close()
        exits = {r.chute: r.exits for r in sims}
        results.write_atomic(
            out_dir / "exits.csv",
            results.exits_csv(
                config.name,
                {t.name: t.shape for t in config.types},
                ((r.chute, r.exits) for r in sims),
            ),
        )
        results.write_snapshots(out_dir / "snapshots.npz", {r.chute: r.snapshots for r in sims})
        if config.trajectory_interval_s > 0:
            results.write_trajectories(
                out_dir / "trajectories.npz", {r.chute: r.trajectories for r in sims}
            )
        scores = {n: s.as_dict() for n, s in score_records(config, exits).items()}
        summary: dict[str, Any] = {
            "chutes": {},
            "ranking": ranking(scores),
            "invariant_limits": INVARIANT_LIMITS,
        }
        for r in sims:
            summary["chutes"][r.chute] = {
                "entered": r.entered,
                "exited": r.exited,
                "remaining": r.remaining,
                "escaped": r.escaped,
                "escape_positions": r.escape_positions,
                "invariants": r.invariants,
                "violations": violations(r),
                "t_end_s": r.t_end_s,
                "steps": r.steps,
                "wall_s": round(r.wall_s, 3),
                "scores": scores[r.chute],
            }
        results.write_json(out_dir / "summary.json", summary)
        written = render_run(out_dir, scores=scores)
        say("images: " + ", ".join(p.name for p in written))
        shutil.rmtree(checkpoints.folder, ignore_errors=True)  # every result is written
        status = "complete"
        wrong = [f"{r.chute}: {v}" for r in sims for v in violations(r)]
        if wrong:
            status = "failed"
            manifest["error"] = "invariants violated: " + "; ".join(wrong)
        return summary
    except (KeyboardInterrupt, _Terminated):
        status = "interrupted"
        raise KeyboardInterrupt from None
    except BaseException as exc:
        status = "failed"
        manifest["error"] = f"{type(exc).__name__}: {exc}"
        raise
    finally:
        manifest.update(status=status, end=_now(), wall_s=round(time.perf_counter() - start, 3))
        results.write_json(out_dir / "manifest.json", manifest)
