"""A geometry experiment end to end: simulate every chute, record, score, draw.

:func:`run_experiment` writes a run folder (see :mod:`sandbox.store.folder`);
:func:`sandbox.app.scoring.score_run` and :func:`render_run` work from a saved folder alone, so
``chute score`` and ``chute render`` never re-simulate.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..config import ExperimentConfig
from ..config.feedline import THROUGHPUT_RULES
from ..draw import animation, figures
from ..errors import ResultsError
from ..model.pool import simulate_all
from ..model.records import INVARIANT_LIMITS, ChuteResult, violations
from ..model.run import planned_grains
from ..model.stop import STOP, Terminated, signals_held, sigterm_raises
from ..store import folder
from ..store.folder import load_run, save_figure
from ..store.run_folder import Columns, RunFolder
from .progress import ChuteProgress
from .scoring import (
    THROUGHPUT_TOLERANCE,
    mixture_sizes,
    ranking,
    run_ladders,
    scored,
    scores_or_reasons,
    throughput,
)

__all__ = [
    "animate_run",
    "render_run",
    "resume_run",
    "run_experiment",
    "summarise",
    "write_run_folder",
]

LADDER_BOX_M = (0.002, 0.003, 0.005, 0.008, 0.012, 0.02, 0.03, 0.05)
"""Box sizes (metres) of the dispersion-against-box-size plot."""


def render_run(
    run_dir: Path, dpi: int = 150, scores: dict[str, dict[str, Any]] | None = None
) -> list[Path]:
    """Re-draw a saved run's images from its files; returns the paths written.

    ``scores`` (as in ``summary.json``) saves scoring the records again when the
    caller has just computed them.

    Parameters
    ----------
    run_dir : pathlib.Path
        A complete run folder.
    dpi : int
        Resolution of the PNGs.
    scores : dict or None
        Per chute, the scores as in ``summary.json``; None scores the records again.

    Returns
    -------
    list of pathlib.Path
        The images written, in the order they were drawn.

    Raises
    ------
    ResultsError
        A run folder that is not whole (a file missing, changed or a link).
    """
    run_dir = Path(run_dir)
    config, _ = load_run(run_dir)
    exits = folder.read_exits(run_dir / "exits.csv")
    if scores is None:
        scores, _ = scores_or_reasons(config, exits)
    written = []
    gr = config.grains
    width, length = (gr.width_m, gr.length_m) if gr.rice else (gr.diameter_m, None)
    snaps = folder.read_snapshots(run_dir / "snapshots.npz")
    kinds = [
        (t.name, t.width_m if t.rice else t.diameter_m, t.length_m if t.rice else None)
        for t in config.types
    ]
    drawn = figures.snapshot_figure(config.chutes, snaps, width, length, kinds)
    if drawn is not None:
        written.append(_save(drawn[0], run_dir / "snapshot.png", dpi))
    for chute in config.chutes:
        if chute.name not in scores:
            continue  # no frames to draw: summary.json says why it was not scored
        ex = exits[chute.name]
        fig = figures.linescan_figure(
            chute.name,
            ex["x"],
            ex["t"],
            scores[chute.name],
            width,
            length,
            # the scan sees the front of a grain first: the image is the chute's mirrored in y
            -ex["angle"],
            mixture_sizes(config, ex, chute.name),
        )
        written.append(_save(fig, run_dir / f"linescan_{chute.name}.png", dpi))
    if scores:
        written.append(_save(figures.scores_figure(scores), run_dir / "scores.png", dpi))
        ladders = run_ladders(config, exits, scores)
        path = run_dir / "dispersion.png"
        written.append(_save(figures.dispersion_figure(ladders), path, dpi))
    return written


def _save(fig: Any, path: Path, dpi: int) -> Path:
    save_figure(fig, path, dpi)
    return path


def animate_run(
    run_dir: Path, out: Path, *, fps: int = 20, dpi: int | None = None, every: int = 1
) -> Path:
    """Write an animation of every chute of a saved run to ``out`` (.gif or .mp4), from
    its ``trajectories.npz``; the options are checked before anything is read.

    Parameters
    ----------
    run_dir : pathlib.Path
        A saved run folder with ``trajectories.npz``.
    out : pathlib.Path
        The file to write; its suffix (``.gif`` or ``.mp4``) chooses the format.
    fps : int
        Frames per second of the animation.
    dpi : int or None
        Resolution of the frames; None for matplotlib's default.
    every : int
        Draw every ``every``-th recorded trajectory frame.

    Returns
    -------
    pathlib.Path
        ``out``, written.

    Raises
    ------
    ConfigError
        An option out of range, before anything is read.
    ResultsError
        A run folder that is not whole, or one with no trajectories.
    """
    animation.check_options(Path(out), fps, every)
    config, _ = load_run(Path(run_dir))
    traj = folder.read_trajectories(Path(run_dir) / "trajectories.npz")
    return animation.animate(
        traj,
        config.chutes,
        Path(out),
        title=config.name,
        diameter_m=config.grains.diameter_m,
        fps=fps,
        dpi=animation.ANIMATION_DPI if dpi is None else dpi,
        every=every,
    )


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

    Parameters
    ----------
    config : ExperimentConfig
        The experiment.
    out_dir : pathlib.Path
        The run folder to write (or, with ``resume``, to continue).
    argv : sequence of str
        The command line, recorded in the manifest.
    workers : int or None
        Processes for the chutes; None for one per chute up to the machine's cores.
    show_progress : bool
        Show a progress bar per chute on the terminal.
    log : callable or None
        Where the lines of the run go; None prints them on standard error.
    checkpoint_every_s : float
        Wall time between a chute's checkpoints.
    resume : bool
        Continue ``out_dir`` from its checkpoints.

    Returns
    -------
    dict
        The summary written to ``summary.json``.

    Raises
    ------
    ResultsError
        ``out_dir`` not empty (or, with ``resume``, not a run of ``config``).
    KeyboardInterrupt
        Ctrl-C or SIGTERM; the manifest then says ``interrupted``.
    """
    # A SIGTERM ends the run as "interrupted" in its manifest, never half-way silently.
    with sigterm_raises(Terminated):
        if resume:
            run = RunFolder.resume(out_dir, config, checkpoint_every_s=checkpoint_every_s)
        else:
            run = RunFolder.create(out_dir, config, argv, workers=workers,
                                   checkpoint_every_s=checkpoint_every_s)  # fmt: skip
        with run:
            return _run_experiment(config, run, workers, show_progress, log)


def resume_run(run_dir: Path, **kwargs: Any) -> dict[str, Any]:
    """Continue a run folder that did not complete (``chute run --resume DIR``).

    Parameters
    ----------
    run_dir : pathlib.Path
        A run folder whose manifest says ``running``, ``interrupted`` or ``failed``.
    **kwargs
        Passed to :func:`run_experiment` (``workers``, ``show_progress``, ``log``,
        ``checkpoint_every_s``).

    Returns
    -------
    dict
        The summary written to ``summary.json``.

    Raises
    ------
    ResultsError
        A complete run folder, or one that cannot be read.
    """
    config, manifest = load_run(Path(run_dir), complete=False)
    if manifest.get("status") == "complete":
        raise ResultsError(f"{run_dir} is complete: there is nothing to resume")
    return run_experiment(config, Path(run_dir), resume=True, **kwargs)


def _run_experiment(
    config: ExperimentConfig,
    run: RunFolder,
    workers: int | None,
    show_progress: bool,
    log: Callable[[str], None] | None,
) -> dict[str, Any]:
    say = log or (lambda s: print(s, file=sys.stderr))
    start = time.perf_counter()
    progress = None
    if show_progress:
        progress = ChuteProgress({c.name: planned_grains(config, c) for c in config.chutes})
    status: str | None = None  # None: ended by an exception before it was classed
    error = None
    try:
        sims = simulate_all(config, workers, progress, run.checkpoints)
        if progress:
            progress.close()
        exits = {r.chute: r.exits for r in sims}
        run.write_records(config, exits, {r.chute: r.snapshots for r in sims},
                          {r.chute: r.trajectories for r in sims})  # fmt: skip
        scores, reasons = scores_or_reasons(config, exits)
        summary = summarise(sims, scores, reasons, config)
        run.write_summary(summary)
        run.record_files()  # checked on every read
        written = render_run(run.path, scores=scores)
        say("images: " + ", ".join(p.name for p in written))
        run.drop_checkpoints()
        status = "complete"
        wrong = [f"{r.chute}: {v}" for r in sims for v in violations(r)]
        if wrong:
            status, error = "failed", "invariants violated: " + "; ".join(wrong)
        return summary
    except BaseException as exc:
        # a signal's stop, also one that surfaced as another error (a file being written
        # when it came raises its own as it closes): interrupted, not failed
        if isinstance(exc, KeyboardInterrupt | Terminated) or STOP.exc is not None:
            status = "interrupted"
            raise KeyboardInterrupt from None
        status, error = "failed", f"{type(exc).__name__}: {exc}"
        raise
    finally:
        # a second signal (``timeout`` sends one to the process and one to its group)
        # waits until the manifest says how the run ended
        with signals_held():
            if status is None:  # a stop that came while the exception was being classed
                status = "interrupted" if STOP.exc is not None else "failed"
            if progress:
                progress.close()
            run.finish(status, error=error, wall_s=round(time.perf_counter() - start, 3))


def write_run_folder(
    config: ExperimentConfig,
    out_dir: Path,
    exits: Mapping[str, Columns],
    snapshots: Mapping[str, dict[float, np.ndarray]],
    trajectories: Mapping[str, Columns],
    summary: dict[str, Any],
    *,
    images: bool = False,
    command: Sequence[str] = (),
) -> Path:
    """A complete run folder from records already in memory (the layout of
    ``chute run``, through the same :class:`~sandbox.store.run_folder.RunFolder`):
    ``config.toml``, ``manifest.json``, the records, ``summary.json``, and with
    ``images`` the PNGs. ``out_dir`` must not exist or be empty.

    Parameters
    ----------
    config : ExperimentConfig
        The experiment the records are of.
    out_dir : pathlib.Path
        The folder to write.
    exits : mapping
        Per chute, its exit records as columns.
    snapshots : mapping
        Per chute, its snapshots: time to an array of rows ``x, y, angle``.
    trajectories : mapping
        Per chute, its trajectory records as columns.
    summary : dict
        The content of ``summary.json``.
    images : bool
        Also draw the run's PNGs.
    command : sequence of str
        The command line, recorded in the manifest.

    Returns
    -------
    pathlib.Path
        ``out_dir``, complete.

    Raises
    ------
    ResultsError
        ``out_dir`` exists and is not empty.
    """
    with RunFolder.create(out_dir, config, command) as run:
        run.write_records(config, exits, snapshots, trajectories)
        run.write_summary(summary)
        run.record_files()
        run.manifest["end"] = run.manifest["start"]
        wall_s = sum(c.get("wall_s", 0.0) for c in summary["chutes"].values())
        if images:  # drawn from the folder itself, as chute render does
            run.manifest.update(wall_s=wall_s)
            run.write_manifest()
            render_run(run.path, scores=scored(summary))
            run.finish("complete", wall_s=wall_s)
        else:
            run.manifest.update(status="complete", wall_s=wall_s)
            run.write_manifest()
        return run.path


def summarise(
    sims: list[ChuteResult],
    scores: dict[str, dict[str, Any]],
    reasons: dict[str, str],
    config: ExperimentConfig,
) -> dict[str, Any]:
    """What ``summary.json`` holds: per chute the feed rate (grains/s and t/h), the
    counts, invariants and scores (null, with ``score_error`` saying why, for a chute
    that cannot be scored), and the snapshot times asked for that the run did not
    reach; and, when the chutes' feed rates differ by more than
    ``sandbox.app.scoring.THROUGHPUT_TOLERANCE``, a ``throughput_warning``.

    Parameters
    ----------
    sims : list of ChuteResult
        Every chute's result, in the configuration's order.
    scores : dict
        Per scored chute, its scores (:meth:`analysis.FeedScore.as_dict`).
    reasons : dict
        Per chute that could not be scored, why.
    config : ExperimentConfig
        The experiment the results are of.

    Returns
    -------
    dict
        The content of ``summary.json``.
    """
    fed = {r.chute: throughput(config, r.chute) for r in sims}
    rule = config.feed.throughput_rule
    summary: dict[str, Any] = {
        "chutes": {},
        "ranking": ranking(scores),
        "invariant_limits": INVARIANT_LIMITS,
        "equal_throughput": rule,
        "equal_throughput_means": THROUGHPUT_RULES[rule],
    }
    # what the rule makes equal: grains/s per chute, or per metre of inlet width
    per = "feed_rate_grains_s" if rule != "per_width" else "feed_rate_t_h_per_m"
    rates = {n: f[per] for n, f in fed.items()}
    spread = max(rates.values()) / min(rates.values()) - 1.0 if min(rates.values()) > 0 else 0.0
    if spread > THROUGHPUT_TOLERANCE:
        unit = "grains/s" if per == "feed_rate_grains_s" else "t/h per m of inlet"
        summary["throughput_warning"] = (
            "the chutes are fed at different rates ("
            + ", ".join(f"{n} {v:.4g} {unit}" for n, v in rates.items())
            + "): a ranking compares their throughput as well as their geometry; set "
            'feed.equal_throughput = "per_chute" (or "per_width") and feed.count = 0 to '
            "compare them at one rate"
        )
    for r in sims:
        summary["chutes"][r.chute] = {
            **fed[r.chute],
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
            "scores": scores.get(r.chute),
        }
        if r.chute not in scores:
            summary["chutes"][r.chute]["score_error"] = (reasons or {}).get(r.chute, "")
        missing = [t for t in config.snapshot_times_s if t not in r.snapshots]
        if missing:  # asked for, but the run had ended (every grain out) before them
            summary["chutes"][r.chute]["snapshots_missing_s"] = missing
    return summary
