"""A geometry experiment end to end: simulate every chute, record, score, draw.

:func:`run_experiment` writes a run folder (see :mod:`sandbox.results`);
:func:`score_run` and :func:`render_run` work from a saved folder alone, so
``chute score`` and ``chute render`` never re-simulate.
"""

from __future__ import annotations

import datetime as _dt
import platform
import shutil
import sys
import time
from collections.abc import Callable, Sequence
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

from analysis.boxcount import discriminant
from analysis.ladder import LadderRung, dispersion_ladder
from analysis.linescan import Outline, frames_from_exits
from analysis.scores import FeedScore, score_exits

from .. import config as cfgmod
from ..config import ExperimentConfig, GrainConfig
from ..draw import animation, figures
from ..errors import ResultsError
from ..model.pool import simulate_all
from ..model.records import INVARIANT_LIMITS, ChuteResult, violations
from ..model.stop import sigterm_raises
from ..store import folder as results
from ..store.checkpoints import Checkpoints
from ..store.folder import load_run, save_figure
from .progress import ChuteProgress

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
            type_index=_type_indices(config, ex, chute.name)[keep]
            if len(config.types) > 1
            else None,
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
    k = _type_indices(config, ex, chute)
    widths = np.array([o.width_m for o in outlines])
    lengths = np.array([o.length_m for o in outlines])
    return widths[k], lengths[k], [config.types[i].name for i in k]


def _type_indices(config: ExperimentConfig, ex: dict[str, np.ndarray], chute: str) -> np.ndarray:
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
    gr = config.grains
    width, length = (gr.width_m, gr.length_m) if gr.rice else (gr.diameter_m, None)
    snaps = results.read_snapshots(run_dir / "snapshots.npz")
    drawn = figures.snapshot_figure(config.chutes, snaps, width, length)
    if drawn is not None:
        written.append(_save(drawn[0], run_dir / "snapshot.png", dpi))
    for chute in config.chutes:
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
            _mixture_sizes(config, ex, chute.name),
        )
        written.append(_save(fig, run_dir / f"linescan_{chute.name}.png", dpi))
    written.append(_save(figures.scores_figure(scores), run_dir / "scores.png", dpi))
    ladders = run_ladders(config, exits, scores)
    written.append(_save(figures.dispersion_figure(ladders), run_dir / "dispersion.png", dpi))
    return written


def _save(fig: Any, path: Path, dpi: int) -> Path:
    save_figure(fig, path, dpi)
    return path


def animate_run(
    run_dir: Path, out: Path, *, fps: int = 20, dpi: int | None = None, every: int = 1
) -> Path:
    """Write an animation of every chute of a saved run to ``out`` (.gif or .mp4), from
    its ``trajectories.npz``; the options are checked before anything is read."""
    animation.check_options(Path(out), fps, every)
    config, _ = load_run(Path(run_dir))
    traj = results.read_trajectories(Path(run_dir) / "trajectories.npz")
    return animation.animate(
        traj,
        config.chutes,
        Path(out),
        title=config.name,
        diameter_m=config.grains.diameter_m,
        fps=fps,
        dpi=60 if dpi is None else dpi,
        every=every,
    )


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
    progress = ChuteProgress([c.name for c in config.chutes]) if show_progress else None
    status = "failed"
    try:
        sims = simulate_all(config, workers, progress, checkpoints)
        if progress:
            progress.close()
        _write_records(config, out_dir, sims)
        exits = {r.chute: r.exits for r in sims}
        scores = {n: s.as_dict() for n, s in score_records(config, exits).items()}
        summary = _summary(sims, scores)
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
        if progress:
            progress.close()
        manifest.update(status=status, end=_now(), wall_s=round(time.perf_counter() - start, 3))
        results.write_json(out_dir / "manifest.json", manifest)


def _write_records(config: ExperimentConfig, out_dir: Path, sims: list[ChuteResult]) -> None:
    """The run's records: ``exits.csv``, ``snapshots.npz`` and ``trajectories.npz``."""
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


def _summary(sims: list[ChuteResult], scores: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """What ``summary.json`` holds: per chute the counts, invariants and scores."""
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
    return summary
