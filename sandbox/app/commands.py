"""The ``chute`` commands: each takes the parsed arguments, checks the command-line
options (naming the flag), calls the library and prints what the user reads."""

from __future__ import annotations

import argparse
import dataclasses
import datetime as _dt
import json
import math
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .. import config as cfgmod
from ..errors import ConfigError, ResultsError
from .optimize_cli import cmd_optimize
from .tables import compare_table, score_table

if TYPE_CHECKING:  # imported by the command that needs it, not at start-up
    from ..compare.settings import CompareSettings


def _default_out(name: str) -> Path:
    """``runs/<name>-<UTC time>``: the default output folder of every command that makes one."""
    stamp = _dt.datetime.now(_dt.UTC).strftime("%Y%m%d-%H%M%S")
    return Path("runs") / f"{name}-{stamp}"


def cmd_run(args: argparse.Namespace, argv: Sequence[str]) -> int:
    """``chute run``: one experiment into a new run folder (or ``--resume`` one), and its tables."""
    from .experiment import run_experiment
    from .scoring import ranking, scored

    if args.workers is not None and args.workers < 1:
        raise ConfigError(f"--workers = {args.workers} is not allowed: a whole number >= 1")
    if not (args.checkpoint_every > 0 and math.isfinite(args.checkpoint_every)):
        raise ConfigError(
            f"--checkpoint-every = {args.checkpoint_every} is not allowed: seconds > 0"
        )
    options = dict(
        workers=args.workers,
        show_progress=not args.quiet,
        checkpoint_every_s=args.checkpoint_every,
    )
    if args.resume is not None:
        from .experiment import resume_run

        given = [o for o, v in (("CONFIG", args.config), ("--out", args.out)) if v] + (
            ["--seed"] if args.seed is not None else []
        )
        if given:
            raise ConfigError(
                f"--resume DIR takes the folder's own configuration; drop {', '.join(given)}"
            )
        out = args.resume
        print(f"chute run: resuming {out}", file=sys.stderr)
        summary = resume_run(out, argv=["chute", *argv], **options)
    else:
        config = cfgmod.load(args.config) if args.config else cfgmod.ExperimentConfig()
        if args.seed is not None:
            config = dataclasses.replace(config, seed=args.seed)
        out = args.out or _default_out(config.name)
        args.out = out  # named again if the run is interrupted
        print(
            f"chute run: experiment {config.name!r}, seed {config.seed}, "
            f"{len(config.chutes)} chutes -> {out}",
            file=sys.stderr,
        )
        summary = run_experiment(config, out, argv=["chute", *argv], **options)
    scores = scored(summary)
    counts = summary["chutes"]
    w = max(12, *(len(n) + 2 for n in counts))  # long names keep the columns
    print(
        f"{'chute':<{w}}{'fed g/s':>9}{'t/h':>8}{'entered':>9}{'exited':>9}{'remaining':>11}"
        f"{'escaped':>9}"
    )
    for n, c in counts.items():
        print(
            f"{n:<{w}}{c['feed_rate_grains_s']:>9.0f}{c['feed_rate_t_h']:>8.3f}"
            f"{c['entered']:>9}{c['exited']:>9}{c['remaining']:>11}{c['escaped']:>9}"
        )
    if "equal_throughput" in summary:
        print(f"equal throughput: {summary['equal_throughput_means']}")
    if "throughput_warning" in summary:
        print(f"chute run: warning: {summary['throughput_warning']}", file=sys.stderr)
    print()
    print(score_table(scores, ranking(scores)))
    for n, c in counts.items():
        if c.get("scores") is None:
            print(f"{n}: not scored: {c.get('score_error', '')}")
        if c.get("snapshots_missing_s"):
            times = ", ".join(f"{t:g}" for t in c["snapshots_missing_s"])
            print(f"{n}: no snapshot at {times} s: every grain had left by {c['t_end_s']:g} s")
    print(f"\nresults in {out}")
    wrong = [f"{n}: {v}" for n, c in counts.items() for v in c["violations"]]
    if wrong:
        print("error: the run is marked failed: " + "; ".join(wrong), file=sys.stderr)
        return 1
    return 0


def cmd_score(args: argparse.Namespace, argv: Sequence[str]) -> int:
    """``chute score``: the scores of a run folder, or the discriminant of two."""
    from .scoring import score_run

    pairs = _chute_pairs(args.chutes) if args.chutes is not None else None
    scores = score_run(args.run_dir, args.other_dir, pairs)
    if args.json:
        print(json.dumps(scores, indent=2))
        return 0
    print(score_table(scores))
    for name, row in scores.items():
        if "not_like_for_like" in row:
            print(f"chute score: warning: {name}: not like for like: {row['not_like_for_like']}",
                  file=sys.stderr)  # fmt: skip
    return 0


def _chute_pairs(text: str) -> list[tuple[str, str]]:
    """``--chutes A:B,C:D`` as pairs, each name one chute's (one line where it is not)."""
    pairs = []
    for item in text.split(","):
        a, sep, b = item.strip().partition(":")
        if not (sep and a and b and ":" not in b):
            raise ConfigError(
                f"--chutes = {text!r} is not allowed: NAME_A:NAME_B pairs, comma-separated"
            )
        pairs.append((a, b))
    return pairs


def cmd_render(args: argparse.Namespace, argv: Sequence[str]) -> int:
    """``chute render``: a run folder's images drawn again, or an animation."""
    from .experiment import render_run

    if args.dpi is not None and not 10 <= args.dpi <= 1200:
        raise ConfigError(f"--dpi = {args.dpi} is not allowed: a whole number from 10 to 1200")
    if args.animate is not None:
        from .experiment import animate_run

        _check_animation_flags(args)
        print(animate_run(args.run_dir, args.animate, fps=args.fps, dpi=args.dpi, every=args.every))
        return 0
    for p in render_run(args.run_dir, dpi=args.dpi or 150):
        print(p)
    return 0


def _check_animation_flags(args: argparse.Namespace) -> None:
    """The animation's own checks name its parameters; these name the flags."""
    if not 1 <= args.fps <= 100:
        raise ConfigError(f"--fps = {args.fps} is not allowed: a whole number from 1 to 100")
    if args.every < 1:
        raise ConfigError(f"--every = {args.every} is not allowed: a whole number >= 1")


def cmd_sweep(args: argparse.Namespace, argv: Sequence[str]) -> int:
    """``chute sweep``: every point of a sweep file, in a process pool or on Dask."""
    import os

    from . import sweep as sw

    if args.workers is not None and args.workers < 1:
        raise ConfigError(f"--workers = {args.workers} is not allowed: a whole number >= 1")
    spec = sw.load(args.sweep)
    out = args.out or Path("sweeps") / spec.name
    address = args.scheduler or os.environ.get(sw.SCHEDULER_ENV)
    if address:
        sw.check_scheduler(address)  # before a word is printed or a folder made
    n = len(spec.settings) * spec.replicates
    where = f"Dask scheduler {address}" if address else "local processes"
    print(f"chute sweep: {spec.name!r}, {n} runs on {where} -> {out}", file=sys.stderr)
    client = None
    executor = None
    if address:
        executor, client = sw.dask_executor(address)
    try:
        done = sw.run_sweep(
            spec,
            out,
            workers=args.workers,
            executor=executor,
            progress=not args.quiet,
            verbose=args.verbose,
        )
    finally:
        if client is not None:
            client.close()
    print(
        f"{done.total} runs: {done.complete} complete ({done.skipped} from before), "
        f"{done.failed} failed, {done.interrupted} interrupted; {done.wall_s:.1f} s"
    )
    print(f"table: {done.table}")
    print(f"report: chute report {out}")
    if done.failed or done.interrupted:
        print(
            "error: some runs did not complete (see the status and error columns); "
            "run the same command again to redo them",
            file=sys.stderr,
        )
        return 1
    return 0


def cmd_capacity(args: argparse.Namespace, argv: Sequence[str]) -> int:
    """``chute capacity``: each chute over a ladder of feed rates, and its capacity."""
    from . import capacity as cap
    from .report import write_report

    if args.workers is not None and args.workers < 1:
        raise ConfigError(f"--workers = {args.workers} is not allowed: a whole number >= 1")
    target = cap.parse_target(args.target_loss)
    config = cfgmod.load(args.config)
    if args.rates is not None and not args.rates.strip():
        raise ConfigError("--rates = '' is not allowed: feed rates in t/h, comma-separated")
    rates = cap.parse_rates(args.rates) if args.rates else cap.default_rates(config)
    spec = cap.ladder(config, rates, args.replicates)  # every check before any work
    out = args.out or Path("sweeps") / spec.name
    n = len(spec.settings) * spec.replicates
    print(
        f"chute capacity: {config.name!r}, {len(config.chutes)} chutes x {len(rates)} rates "
        f"x {args.replicates} replicates ({n} runs) -> {out}",
        file=sys.stderr,
    )
    measure = cap.run_ladder(workers=args.workers, progress=not args.quiet)
    result = cap.run_capacity(config, rates, args.replicates, target, out, measure)
    print(cap.capacity_table(result))
    if result.curves:
        print(f"chart: {result.figure}")
        print(f"report: {write_report(out)}")
    if result.incomplete:
        print(
            f"error: {result.incomplete} runs did not complete (see {out / 'table.csv'}); "
            "run the same command again to redo them",
            file=sys.stderr,
        )
        return 1
    return 0


def cmd_validate(args: argparse.Namespace, argv: Sequence[str]) -> int:
    """``chute validate``: the validation cases, each measured figure beside the expected."""
    from ..checks.validation import run_cases

    cases = run_cases(
        quick=args.quick, say=None if args.json else lambda s: print(f"... {s}", file=sys.stderr)
    )
    if args.json:
        print(json.dumps(cases, indent=2))
    else:
        width = max(len(k) for k in cases)
        print(f"{'case':<{width}}  {'measured':>12}  {'expected':>12}  {'tolerance':>10}  result")
        for name, c in cases.items():
            print(
                f"{name:<{width}}  {c['measured']:>12.6g}  {c['expected']:>12.6g}  "
                f"{c['tolerance']:>10.3g}  {'pass' if c['pass'] else 'FAIL'}"
            )
        failed = [k for k, c in cases.items() if not c["pass"]]
        print(f"\n{len(cases) - len(failed)} of {len(cases)} cases pass")
    return 1 if any(not c["pass"] for c in cases.values()) else 0


def cmd_report(args: argparse.Namespace, argv: Sequence[str]) -> int:
    """``chute report``: the HTML report of a sweep or run folder."""
    from .report import write_report

    print(write_report(args.dir, args.out))
    return 0


def cmd_riemann(args: argparse.Namespace, argv: Sequence[str]) -> int:
    """``chute riemann``: the exact solution of a Riemann problem."""
    from continuum.wave import diagrams, riemann

    d = diagrams.named(args.diagram, args.rho_max, args.rho_t)
    sol = riemann.solve(d, riemann.parse_state(args.left), riemann.parse_state(args.right))
    problems = sol.verify()
    if args.json:
        print(json.dumps(sol.to_dict(), indent=2))
    else:
        print(f"diagram {d.name}: {sol.left.label()} | {sol.right.label()}")
        print(f"{'wave':<7}{'speed(s)':>26}   left -> right")
        for w in sol.waves:
            lo, hi = w.speed_range
            sp = f"{lo:.6g}" if w.kind == "shock" else f"{lo:.6g} .. {hi:.6g}"
            via = f"  (through {w.through})" if w.through else ""
            print(f"{w.kind:<7}{sp:>26}   {w.left.label()} -> {w.right.label()}{via}")
        if not sol.waves:
            print("(no wave: the states are equal)")
    if args.plot:
        if not (args.t > 0):
            raise ValueError(f"--t = {args.t} is not allowed: must be > 0")
        from continuum.plots import riemann_figure

        from ..store.folder import save_figure

        save_figure(riemann_figure(sol, args.t), args.plot, 150)
        print(f"wrote {args.plot}", file=sys.stderr)
    if problems:
        print("error: the solution failed its own checks: " + "; ".join(problems), file=sys.stderr)
        return 1
    return 0


def cmd_continuum(args: argparse.Namespace, argv: Sequence[str]) -> int:
    """``chute continuum``: a viscous continuum case marched into a new folder."""
    import shutil

    import numpy as np

    from continuum import case as casemod
    from continuum.plots import march_figure

    from ..store.folder import new_output_folder, save_figure, write_json, write_npz
    from .progress import MarchProgress

    case = casemod.load(args.config)
    out = new_output_folder(args.out or _default_out(f"continuum-{case.name}"))
    shutil.copyfile(args.config, out / "config.toml")
    p = case.problem
    print(
        f"chute continuum: {case.name!r}, {p.diagram.name}, {case.scheme.name} scheme, "
        f"{p.grid.cells} cells, nu = {p.nu:g} -> {out}",
        file=sys.stderr,
    )
    bar = None if args.quiet else MarchProgress()
    try:
        result = casemod.run(case, bar)
    except (ArithmeticError, ValueError, KeyboardInterrupt) as exc:
        status = "interrupted" if isinstance(exc, KeyboardInterrupt) else "failed"
        write_json(out / "summary.json", {"format_version": 1, "status": status, "error": str(exc)})
        raise
    finally:
        if bar is not None:
            bar.close()
    arrays: dict[str, Any] = {
        "x": result.x,
        "times": result.times,
        "rho": result.rho,
        "branch": result.branch,
    }
    write_npz(out / "profiles.npz", arrays)
    summary = {
        "format_version": 1,
        "status": "complete",
        "name": case.name,
        "diagram": p.diagram.name,
        "scheme": case.scheme.name,
        "cells": p.grid.cells,
        "nu": p.nu,
        "times": result.times.tolist(),
        "mass": result.mass.tolist(),
        "mass0": result.mass0,
        "entered": result.entered.tolist(),
        "mass_error": result.mass_error.tolist(),
        "steps": result.steps,
        "retries": result.retries,
        "wall_s": result.wall_s,
    }
    write_json(out / "summary.json", summary)
    save_figure(march_figure(result, p.diagram, case.name), out / "profiles.png", 150)
    err = float(np.max(np.abs(result.mass_error)))
    print(f"{result.steps} steps in {result.wall_s:.2f} s; max relative mass error {err:.2e}")
    print(f"results in {out}")
    return 0


MAX_CLASS_CELLS = 1_000_000
"""The most cells times velocity classes ``chute compare`` lets the class model take."""


def cmd_compare(args: argparse.Namespace, argv: Sequence[str]) -> int:
    """``chute compare``: a run's flow against the continuum models."""
    from ..store.folder import load_run, lock_folder, unlock_folder

    if not 4 <= args.classes <= 256:
        raise ConfigError(f"--classes = {args.classes} is not allowed: a whole number 4-256")
    if not 1 <= args.refine <= 16:
        raise ConfigError(f"--refine = {args.refine} is not allowed: a whole number 1-16")
    work = args.cells * args.refine * args.classes
    if work > MAX_CLASS_CELLS:  # the class model's cells x classes, each stepped
        raise ConfigError(
            f"--cells {args.cells} x --refine {args.refine} x --classes {args.classes} = "
            f"{work:.3g} is not allowed: at most {MAX_CLASS_CELLS:.0e} cells x classes for "
            "the class model (the defaults take 9600); lower one of them"
        )
    from ..compare.settings import CompareSettings

    # the fields' settings checked now, before any file is read
    settings = CompareSettings(
        cells=args.cells, width_m=args.width_m, kernel=args.kernel, tau0_s=args.tau0
    )
    run_dir = Path(args.run_dir)
    config, _ = load_run(run_dir)  # the manifest checks of every command
    if config.trajectory_every_grain != 1:
        raise ConfigError(
            f"{run_dir}: chute compare follows every grain of a batch, and this run recorded "
            f"the trajectories of one grain in {config.trajectory_every_grain} "
            "(trajectory_every_grain): run it again with trajectory_every_grain = 1"
        )
    # a quick look (--batches) is written beside a full comparison, never over it
    stem = "compare" if args.batches is None else f"compare_first{args.batches}"
    out_dir = run_dir if args.out is None else Path(args.out)
    if args.out is not None:
        if out_dir.is_symlink() or (out_dir.exists() and not out_dir.is_dir()):
            raise ConfigError(f"--out = {str(out_dir)!r} is not allowed: it must be a folder")
        try:
            out_dir.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ResultsError(f"--out {out_dir}: cannot make it ({exc.strerror})") from None
    lock_folder(out_dir)  # one writer: two compares never mix their files
    try:
        return _compare_into(args, run_dir, config, stem, settings, out_dir)
    finally:
        unlock_folder(out_dir)


def _compare_into(
    args: argparse.Namespace,
    run_dir: Path,
    config: Any,
    stem: str,
    settings: CompareSettings,
    out_dir: Path,
) -> int:
    """:func:`cmd_compare` once the folder is checked and the output folder locked."""
    import os

    from ..compare.batches import first_batches
    from ..compare.models import ModelOptions, ModelsComparison, compare_models
    from ..draw.compare import models_figure
    from ..model.stop import sigterm_raises
    from ..store.folder import read_trajectories, save_figure, write_json

    if not os.access(out_dir, os.W_OK):
        hint = "; --out DIR writes elsewhere" if out_dir == run_dir else ""
        raise ResultsError(
            f"{out_dir} is not writable: chute compare writes {stem}.json there{hint}"
        )
    traj = first_batches(read_trajectories(run_dir / "trajectories.npz"), args.batches)
    diagram = None
    if args.diagram:
        from continuum.wave import diagrams as dg

        diagram = dg.named(args.diagram)
        if not diagram.closed:
            raise ValueError(f"--diagram = {args.diagram!r} is not allowed: it must be closed")
    workers = min(os.cpu_count() or 1, 4)
    options = ModelOptions(args.classes, args.refine, args.particle_collisions)
    with sigterm_raises(KeyboardInterrupt):  # stops as run and sweep do
        results = compare_models(config, traj, settings, diagram, workers, options)
    out = {name: r.as_dict() for name, r in results.items()}
    summary = {"format_version": 2, "settings": dataclasses.asdict(settings), "chutes": out}
    # the figures first, the numbers last: a compare stopped between them leaves no
    # numbers without their figures
    for name, r in results.items():
        if isinstance(r, ModelsComparison):
            save_figure(models_figure(name, r), out_dir / f"{stem}_{name}.png", 150)
    write_json(out_dir / f"{stem}.json", summary)
    if args.json:
        print(json.dumps(out, indent=2, allow_nan=True))
        return 0
    print(compare_table(out))
    print(f"\nwritten: {out_dir / (stem + '.json')} and {stem}_<chute>.png")
    return 0


def cmd_export(args: argparse.Namespace, argv: Sequence[str]) -> int:
    """``chute export --vtk``: a run's trajectories and walls as VTK files for ParaView."""
    from ..store.folder import load_run, read_trajectories
    from ..store.vtk import export_vtk, outline_points

    config, _ = load_run(args.run_dir)
    traj = read_trajectories(Path(args.run_dir) / "trajectories.npz")
    out = args.out or Path(args.run_dir) / "vtk"
    gr = config.grains  # rice: the outlines too, at the nominal grain's size
    outline = outline_points(gr.length_m, gr.width_m, gr.corner_radius_m) if gr.rice else None
    for path in export_vtk(out, config.chutes, traj, outline):
        print(path)
    return 0


COMMANDS: dict[str, Callable[[argparse.Namespace, Sequence[str]], int]] = {
    "run": cmd_run,
    "score": cmd_score,
    "render": cmd_render,
    "sweep": cmd_sweep,
    "optimize": cmd_optimize,
    "capacity": cmd_capacity,
    "validate": cmd_validate,
    "report": cmd_report,
    "riemann": cmd_riemann,
    "continuum": cmd_continuum,
    "compare": cmd_compare,
    "export": cmd_export,
}
"""Each command by its name: a function of the parsed arguments and the raw ``argv``
(which ``chute run`` records in the manifest) returning the exit status."""
