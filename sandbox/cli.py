"""The ``chute`` command line (also ``python -m sandbox``)."""

from __future__ import annotations

import argparse
import dataclasses
import datetime as _dt
import json
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from . import config as cfgmod
from .errors import ConfigError, ResultsError

DESCRIPTION = """\
Chute flow of grains: simulate grains sliding down inclined chutes (pymunk,
SI units: metres, seconds, kilograms), record every grain leaving at the
exit line, and score how uniform the exit feed is with the clustering
measures of the thesis (REFERENCE.md section 4)."""


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="chute", description=DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    sub = p.add_subparsers(dest="command", metavar="COMMAND")

    r = sub.add_parser(
        "run",
        help="run one experiment (the built-in default without CONFIG)",
        description="Simulate the configured feed down every chute of the experiment, write "
        "the run folder (config.toml, manifest.json, exits.csv, summary.json, snapshots.npz, "
        "PNG images) and print the clustering scores per chute. Without CONFIG the built-in "
        "default experiment runs: 16 batches of 1 mm disks down the four thesis chutes "
        "(straight, widening, tapered, bent), 1 m long, inclined at 60 degrees. Configuration "
        "values are in SI units: lengths in metres (_m), times in seconds (_s), speeds in "
        "m/s, angles in degrees (_deg).",
    )
    r.add_argument(
        "config",
        nargs="?",
        type=Path,
        metavar="CONFIG.toml",
        help="experiment configuration (TOML); a run folder's config.toml reproduces that run",
    )
    r.add_argument(
        "--out",
        type=Path,
        metavar="DIR",
        help="output folder, which must not exist or be empty (default: runs/<name>-<UTC time>)",
    )
    r.add_argument(
        "--seed",
        type=int,
        metavar="N",
        help="random seed (a whole number >= 0), overriding the configuration's",
    )
    r.add_argument(
        "--workers",
        type=int,
        metavar="N",
        help="processes to simulate chutes in parallel (default: one per core, "
        "at most one per chute); results do not depend on it",
    )
    r.add_argument("--quiet", action="store_true", help="no progress line")
    r.add_argument(
        "--resume",
        type=Path,
        metavar="DIR",
        help="continue a run folder that did not complete (killed, interrupted or failed) "
        "from its checkpoints, with its own config.toml; a resumed run is continuous with "
        "the first part but not bit-identical to an unbroken one",
    )
    r.add_argument(
        "--checkpoint-every",
        type=float,
        default=60.0,
        metavar="S",
        help="seconds of wall time between checkpoints of each chute (default 60)",
    )

    s = sub.add_parser(
        "score",
        help="score a saved run, or compare two",
        description="Scores from a run folder's exits.csv, per chute: n (grains scored), c "
        "(nearest-neighbour statistic (C.1), uncorrected; 0 random, 1 square lattice, < 0 "
        "clustered), m and noise (box-count signal (C.5) and noise (C.6), grains per box). "
        "With a second run folder DIR_B, also the discriminant d (C.7) per chute name found "
        "in both, with A = DIR: d < 0 means DIR's feed is the more uniform. The frames "
        "(images) and boxes come from each run's own config.toml: the exit width, the "
        "recorded time span cut into score.frames images, boxes of about score.box_m metres.",
    )
    s.add_argument("run_dir", type=Path, metavar="DIR", help="run folder (feed A)")
    s.add_argument(
        "other_dir",
        type=Path,
        nargs="?",
        metavar="DIR_B",
        help="second run folder (feed B) for the discriminant",
    )
    s.add_argument(
        "--json",
        action="store_true",
        help="print one JSON object keyed by chute name instead of a table",
    )

    d = sub.add_parser(
        "render",
        help="re-draw a saved run's images",
        description="Re-draw snapshot.png, linescan_<chute>.png and scores.png "
        "from a run folder's saved files, without simulating again.",
    )
    d.add_argument("run_dir", type=Path, metavar="DIR", help="run folder")
    d.add_argument(
        "--dpi",
        type=int,
        metavar="N",
        help="resolution in dots per inch (default 150 for images, 60 for animations)",
    )
    d.add_argument(
        "--animate",
        type=Path,
        metavar="FILE.gif|FILE.mp4",
        help="instead of the images, write an animation of the flow down every chute from "
        "the stored trajectories (GIF through Pillow; MP4 needs ffmpeg on the PATH)",
    )
    d.add_argument(
        "--fps", type=int, default=20, metavar="N", help="animation frames per second (20)"
    )
    d.add_argument(
        "--every",
        type=int,
        default=1,
        metavar="K",
        help="animate every K-th stored trajectory frame (default 1: all)",
    )

    w = sub.add_parser(
        "sweep",
        help="run a parameter sweep: many experiments, in parallel, resumable",
        description="Run every point of a sweep file (a base configuration and the axes to "
        "vary, or a list of points; see examples/sweep_*.toml and the sandbox.sweep "
        "docstring). Each run goes to DIR/runs/<hash of its resolved configuration>/ with "
        "the layout of chute run; DIR/table.csv lists every run and chute with its "
        "parameters, status, wall time and scores. Re-running the same sweep into the same "
        "DIR skips completed runs and redoes failed or interrupted ones. Runs go to a "
        "process pool on this machine, or to a Dask cluster with --scheduler.",
    )
    w.add_argument("sweep", type=Path, metavar="SWEEP.toml", help="sweep file")
    w.add_argument(
        "--out",
        type=Path,
        metavar="DIR",
        help="sweep folder (default: sweeps/<name>); re-running into it resumes the sweep",
    )
    w.add_argument(
        "--workers",
        type=int,
        metavar="N",
        help="runs in parallel (default: one per core); results do not depend on it",
    )
    w.add_argument(
        "--scheduler",
        metavar="tcp://HOST:PORT",
        help="run on this Dask distributed scheduler (needs the 'dask' extra; default: "
        "the CHUTE_SCHEDULER environment variable, else a local process pool); the "
        "workers must see DIR at the same path",
    )
    w.add_argument("--quiet", action="store_true", help="no progress bar")
    w.add_argument("--verbose", action="store_true", help="also each run's own progress (debug)")

    v = sub.add_parser(
        "validate",
        help="run the validation cases and print each measured figure beside the expected",
        description="Reproduce the thesis's checks on this machine: restitution of head-on "
        "impacts (disks and rice, grain-grain and grain-wall, e = 0 to 1), one grain between "
        "narrow walls against the difference equations (2.11-2.13) and their continuum "
        "limit (ch. 2), the cluster spacing of a cosine feed (App. B, Table B.1) and "
        "escapes through the walls of every thesis chute. Exit status 1 if any case fails.",
    )
    v.add_argument("--quick", action="store_true", help="fewer cases and a shorter escape run")
    v.add_argument(
        "--json",
        action="store_true",
        help="print one JSON object keyed by case name: measured, expected, tolerance, pass",
    )

    e = sub.add_parser(
        "report",
        help="write an HTML report of a sweep (or of one run)",
        description="A self-contained HTML report (images inline; open it in any browser) of "
        "a sweep folder or a run folder: scores per chute and setting with replicate means "
        "and 95%% confidence intervals, collateral-ejection figures, the discriminant "
        "between every pair of chutes, line-scan images side by side, scores against each "
        "swept parameter, and a plain-language ranking. Also writes report.json with the "
        "same numbers.",
    )
    e.add_argument("dir", type=Path, metavar="DIR", help="sweep folder or run folder")
    e.add_argument(
        "--out", type=Path, metavar="FILE.html", help="report file (default DIR/report.html)"
    )

    k = sub.add_parser(
        "riemann",
        help="exact solution of a Riemann problem of the continuum model",
        description="The exact entropy solution of rho_t + q(rho)_x = 0 for a jump from "
        "LEFT to RIGHT at x = 0 (REFERENCE.md section 5): its waves (shocks with their "
        "Rankine-Hugoniot speed, fans with their range of speeds) left to right. A state is "
        "a density with a branch sign: 4+ moves right (upper branch, q = +Q), 13- moves "
        "left (q = -Q). Opposite branches clash through rho_max (right-moving left state) or "
        "separate through 0.",
    )
    k.add_argument(
        "--diagram",
        default="thesis",
        metavar="{thesis,gamma,circle,FILE}",
        help="fundamental diagram: thesis (6.10, rho_max 15, rho_T 6), gamma (6.11), circle "
        "(7.98) or a CSV file with columns rho,q (default thesis)",
    )
    k.add_argument("--rho-max", type=float, metavar="R", help="jamming density of the circle")
    k.add_argument("--rho-t", type=float, default=6.0, metavar="R", help="rho_T of (6.10)")
    k.add_argument("--left", required=True, metavar="RHO[+|-]", help="left state, e.g. 5+")
    k.add_argument("--right", required=True, metavar="RHO[+|-]", help="right state, e.g. 4-")
    k.add_argument("--t", type=float, default=1.0, metavar="T", help="time of the profile")
    k.add_argument("--json", action="store_true", help="print the waves as one JSON object")
    k.add_argument("--plot", type=Path, metavar="FILE.png", help="x-t diagram and profile")

    c = sub.add_parser(
        "continuum",
        help="run a viscous continuum case (diagram, scheme, grid, conditions)",
        description="March rho_t + q_x = nu rho_xx from a case file (see "
        "examples/continuum_*.toml and the continuum.case docstring) and write "
        "config.toml, profiles.npz (x, times, rho, branch), summary.json (mass balance, "
        "steps) and profiles.png to the output folder.",
    )
    c.add_argument("config", type=Path, metavar="CONFIG.toml", help="case file")
    c.add_argument(
        "--out",
        type=Path,
        metavar="DIR",
        help="output folder, which must not exist or be empty "
        "(default: runs/continuum-<name>-<UTC time>)",
    )
    c.add_argument("--quiet", action="store_true", help="no progress line")

    m = sub.add_parser(
        "compare",
        help="check a run's flow against the continuum model",
        description="For each chute of constant width in a run folder: coarse-grain every "
        "batch's across-chute density and flux from trajectories.npz, fit a closed "
        "fundamental diagram to them, start the continuum model from each batch's profile "
        "at TAU0 and compare its predictions with the simulation at the later frames (L1 "
        "distance / mass, against a constant-density baseline), and check the thesis's "
        "cluster and void positions (App. B). Writes compare.json and compare_<chute>.png "
        "into the run folder. See sandbox/compare.py for the rules (nu is fitted on the "
        "first frame after TAU0 only).",
    )
    m.add_argument("run_dir", type=Path, metavar="DIR", help="run folder")
    m.add_argument("--json", action="store_true", help="print the comparison as JSON")
    m.add_argument("--cells", type=int, default=150, metavar="N", help="cells across (150)")
    m.add_argument(
        "--width-m", type=float, default=0.002, metavar="W", help="kernel width, metres (0.002)"
    )
    m.add_argument("--kernel", default="gaussian", choices=("gaussian", "lucy"))
    m.add_argument(
        "--diagram",
        metavar="{thesis,gamma,circle,FILE}",
        help="use this diagram (in its own units: densities and fluxes are scaled to its "
        "rho_max and Q_max) instead of the one fitted to the run",
    )
    m.add_argument(
        "--tau0", type=float, default=0.04, metavar="S", help="start, s after release (0.04)"
    )
    return p


def _fmt(v: float, width: int = 9, prec: int = 4) -> str:
    return f"{v:{width}.{prec}f}" if math.isfinite(v) else f"{'-':>{width}}"


def score_table(scores: dict[str, dict[str, Any]], ranking: Sequence[str] | None = None) -> str:
    """A readable table of the scores, least collateral ejection first."""
    from .experiment import ranking as rank_chutes

    names = list(ranking) if ranking is not None else rank_chutes(scores)
    has_d = any("d" in scores[n] for n in names)
    cols = [
        ("hits/def", "collateral_hits", 3),
        ("P(none)", "p_no_collateral", 3),
        ("loss %", "yield_loss", 3),
        ("index", "collateral_index", 3),
        ("c", "c", 3),
        ("c_corr", "c_donnelly", 3),
        ("+-se", "c_donnelly_se", 3),
        ("ID", "dispersion", 3),
        ("m", "m", 3),
        ("noise", "noise", 3),
    ]
    if has_d:
        cols += [("d", "d", 2), ("d_ID", "d_id", 2)]
    head = f"{'rank':>4}  {'chute':<12}{'n':>6}" + "".join(f"{h:>9}" for h, _, _ in cols)
    lines = [head, "-" * len(head)]
    for i, n in enumerate(names, 1):
        sc = scores[n]
        vals = []
        for _, key, prec in cols:
            v = sc.get(key, float("nan"))
            vals.append(_fmt(100 * v if key == "yield_loss" else v, prec=prec))
        lines.append(f"{i:>4}  {n:<12}{sc['n']:>6d}" + "".join(vals))
    lines += [
        "Ranked by yield loss: good grains blown out with defects / good grains, for the "
        "configured [ejector].",
        "hits/def: good grains hit per defect; P(none): defects with no collateral; index: "
        "hits / hits of a random feed (1 random, > 1 clustered).",
        "c: nearest-neighbour statistic (C.1) as in the thesis, biased up by the image edges; "
        "c_corr: edge-corrected (Donnelly), 0 random, < 0 clustered.",
        "ID: index of dispersion of the box counts (1 random, > 1 clustered); m, noise: "
        "box-count signal (C.5) and noise (C.6), which grow with density too.",
    ]
    if has_d:
        lines.append(
            "d (C.7) and d_ID (the same on ID, robust to density), A = first run: "
            "negative means the first run's feed is the more uniform."
        )
    return "\n".join(lines)


def _default_out(name: str) -> Path:
    """``runs/<name>-<UTC time>``: the default output folder of every command that makes one."""
    stamp = _dt.datetime.now(_dt.UTC).strftime("%Y%m%d-%H%M%S")
    return Path("runs") / f"{name}-{stamp}"


def _cmd_run(args: argparse.Namespace, argv: Sequence[str]) -> int:
    from .experiment import ranking, run_experiment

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
        print(
            f"chute run: experiment {config.name!r}, seed {config.seed}, "
            f"{len(config.chutes)} chutes -> {out}",
            file=sys.stderr,
        )
        summary = run_experiment(config, out, argv=["chute", *argv], **options)
    scores = {n: c["scores"] for n, c in summary["chutes"].items()}
    counts = summary["chutes"]
    print(f"{'chute':<12}{'entered':>9}{'exited':>9}{'remaining':>11}{'escaped':>9}")
    for n, c in counts.items():
        print(f"{n:<12}{c['entered']:>9}{c['exited']:>9}{c['remaining']:>11}{c['escaped']:>9}")
    print()
    print(score_table(scores, ranking(scores)))
    print(f"\nresults in {out}")
    wrong = [f"{n}: {v}" for n, c in counts.items() for v in c["violations"]]
    if wrong:
        print("error: the run is marked failed: " + "; ".join(wrong), file=sys.stderr)
        return 1
    return 0


def _cmd_score(args: argparse.Namespace) -> int:
    from .experiment import score_run

    scores = score_run(args.run_dir, args.other_dir)
    if args.json:
        print(json.dumps(scores, indent=2))
    else:
        print(score_table(scores))
    return 0


def _cmd_render(args: argparse.Namespace) -> int:
    from .experiment import render_run

    if args.dpi is not None and not 10 <= args.dpi <= 1200:
        raise ConfigError(f"--dpi = {args.dpi} is not allowed: a whole number from 10 to 1200")
    if args.animate is not None:
        from .animate import animate_run

        print(animate_run(args.run_dir, args.animate, fps=args.fps, dpi=args.dpi, every=args.every))
        return 0
    for p in render_run(args.run_dir, dpi=args.dpi or 150):
        print(p)
    return 0


def _cmd_sweep(args: argparse.Namespace) -> int:
    import os

    from . import sweep as sw

    if args.workers is not None and args.workers < 1:
        raise ConfigError(f"--workers = {args.workers} is not allowed: a whole number >= 1")
    spec = sw.load(args.sweep)
    out = args.out or Path("sweeps") / spec.name
    address = args.scheduler or os.environ.get(sw.SCHEDULER_ENV)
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
    if done.failed or done.interrupted:
        print(
            "error: some runs did not complete (see the status and error columns); "
            "run the same command again to redo them",
            file=sys.stderr,
        )
        return 1
    return 0


def _cmd_validate(args: argparse.Namespace) -> int:
    from .validation import run_cases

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


def _cmd_report(args: argparse.Namespace) -> int:
    from .report import write_report

    print(write_report(args.dir, args.out))
    return 0


def _cmd_riemann(args: argparse.Namespace) -> int:
    from continuum import diagrams, riemann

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

        from .render import save_figure

        save_figure(riemann_figure(sol, args.t), args.plot, 150)
        print(f"wrote {args.plot}", file=sys.stderr)
    if problems:
        print("error: the solution failed its own checks: " + "; ".join(problems), file=sys.stderr)
        return 1
    return 0


def _cmd_continuum(args: argparse.Namespace) -> int:
    import shutil

    import numpy as np

    from continuum import case as casemod
    from continuum.plots import march_figure

    from .render import save_figure
    from .results import new_output_folder, write_json, write_npz

    case = casemod.load(args.config)
    out = new_output_folder(args.out or _default_out(f"continuum-{case.name}"))
    shutil.copyfile(args.config, out / "config.toml")
    p = case.problem
    print(
        f"chute continuum: {case.name!r}, {p.diagram.name}, {case.scheme.name} scheme, "
        f"{p.grid.cells} cells, nu = {p.nu:g} -> {out}",
        file=sys.stderr,
    )
    bar = None if args.quiet else _Progress()
    try:
        result = casemod.run(case, bar)
    except (ArithmeticError, ValueError, KeyboardInterrupt) as exc:
        status = "interrupted" if isinstance(exc, KeyboardInterrupt) else "failed"
        write_json(out / "summary.json", {"format_version": 1, "status": status, "error": str(exc)})
        raise
    finally:
        if bar is not None:
            bar.done()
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


class _Progress:
    """A one-line progress display on stderr (only when it is a terminal)."""

    def __init__(self) -> None:
        import time

        self._t0 = time.perf_counter()
        self._last = 0.0
        self._tty = sys.stderr.isatty()

    def __call__(self, t: float, t_end: float) -> None:
        import time

        now = time.perf_counter()
        if not self._tty or now - self._last < 0.2:
            return
        self._last = now
        frac = t / t_end if t_end > 0 else 1.0
        print(
            f"\r  t = {t:.4g} / {t_end:.4g} ({100 * frac:5.1f}%), {now - self._t0:.1f} s",
            end="",
            file=sys.stderr,
        )

    def done(self) -> None:
        if self._tty:
            print(file=sys.stderr)


def _cmd_compare(args: argparse.Namespace) -> int:
    from .compare import CompareSettings, compare_run, public
    from .render import compare_figure, save_figure
    from .results import read_trajectories, write_json

    run_dir = Path(args.run_dir)
    config = cfgmod.load(run_dir / "config.toml")
    traj = read_trajectories(run_dir / "trajectories.npz")
    settings = CompareSettings(
        cells=args.cells, width_m=args.width_m, kernel=args.kernel, tau0_s=args.tau0
    )
    diagram = None
    if args.diagram:
        from continuum import diagrams as dg

        diagram = dg.named(args.diagram)
        if not diagram.closed:
            raise ValueError(f"--diagram = {args.diagram!r} is not allowed: it must be closed")
    results = compare_run(config, traj, settings, diagram)
    out = {name: public(r) for name, r in results.items()}
    summary = {"format_version": 1, "settings": dataclasses.asdict(settings), "chutes": out}
    write_json(run_dir / "compare.json", summary)
    for name, r in results.items():
        if "skipped" not in r:
            save_figure(compare_figure(name, r), run_dir / f"compare_{name}.png", 150)
    if args.json:
        print(json.dumps(out, indent=2, allow_nan=True))
        return 0
    print(f"{'chute':<10}{'nu m2/s':>10}{'batches':>8}   L1/mass at tau (s): continuum | constant")
    for name, r in out.items():
        if "skipped" in r:
            print(f"{name:<10}  skipped: {r['skipped']}")
            continue
        pts = "  ".join(
            f"{t:.2f}: {a:.3f}|{b:.3f}"
            for t, a, b in list(zip(r["times"], r["l1"], r["l1_baseline"], strict=True))[1::3]
        )
        print(f"{name:<10}{r['nu_m2_s']:>10.2e}{r['batches']:>8}   {pts}")
        c, v = r["clusters"], r["voids"]
        print(
            f"{'':<10}clusters: {c['predicted_per_batch']:.1f} predicted, "
            f"{c['observed_per_batch']:.1f} observed per batch, "
            f"{100 * c['matched_fraction']:.0f}% of predictions matched; voids: "
            f"{v['predicted_per_batch']:.1f} / {v['observed_per_batch']:.1f}, "
            f"{100 * v['matched_fraction']:.0f}%"
        )
    print(f"\nwritten: {run_dir / 'compare.json'} and compare_<chute>.png")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = _parser()
    args = parser.parse_args(argv)
    try:
        if args.command == "run":
            return _cmd_run(args, argv)
        if args.command == "score":
            return _cmd_score(args)
        if args.command == "render":
            return _cmd_render(args)
        if args.command == "riemann":
            return _cmd_riemann(args)
        if args.command == "continuum":
            return _cmd_continuum(args)
        if args.command == "compare":
            return _cmd_compare(args)
        if args.command == "sweep":
            return _cmd_sweep(args)
        if args.command == "report":
            return _cmd_report(args)
        if args.command == "validate":
            return _cmd_validate(args)
        parser.print_help()
        return 2
    except (ConfigError, ResultsError, ValueError, ArithmeticError) as exc:
        print(f"chute {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"chute {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
