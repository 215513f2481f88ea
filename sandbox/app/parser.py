"""The ``chute`` command line's arguments: one function per command, each adding its
sub-parser with the options and their help."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from ..compare.rules import COLLISION_RULES, DEFAULT_RULE, rules_help

DESCRIPTION = """\
Chute flow of grains: simulate grains sliding down inclined chutes (pymunk,
SI units: metres, seconds, kilograms), record every grain leaving at the
exit line, and score how uniform the exit feed is with the clustering
measures of the thesis (docs/theory.md, "Scores")."""


def parser() -> argparse.ArgumentParser:
    """The parser of every ``chute`` command."""
    p = argparse.ArgumentParser(
        prog="chute", description=DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument(
        "--version", action="version", version=f"chute {_version()}", help="print the version"
    )
    sub = p.add_subparsers(dest="command", metavar="COMMAND")

    _add_run(sub)
    _add_score(sub)
    _add_render(sub)
    _add_sweep(sub)
    _add_capacity(sub)
    _add_validate(sub)
    _add_report(sub)
    _add_riemann(sub)
    _add_continuum(sub)
    _add_compare(sub)
    _add_export(sub)
    return p


def _version() -> str:
    from importlib import metadata

    try:
        return metadata.version("chute-flow")
    except metadata.PackageNotFoundError:
        return "0+unknown"


def _add_export(sub: Any) -> None:
    x = sub.add_parser(
        "export",
        help="export a run's trajectories and walls for ParaView (VTK)",
        description="Write every chute's walls and trajectory frames (trajectories.npz) as "
        "VTK XML files for ParaView and other DEM post-processors: per chute "
        "<chute>_walls.vtu, one <chute>_NNNN.vtu per frame (grains as vertices with "
        "grain_id, batch and velocity) and <chute>.pvd, the time series to open.",
    )
    x.add_argument("run_dir", type=Path, metavar="DIR", help="run folder")
    x.add_argument(
        "--vtk", action="store_true", required=True, help="VTK XML (.vtu, .pvd): the format"
    )
    x.add_argument(
        "--out",
        type=Path,
        default=None,
        metavar="OUT",
        help="folder to write (must not exist or be empty; default DIR/vtk)",
    )


def _add_run(sub: Any) -> None:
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


def _add_score(sub: Any) -> None:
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


def _add_render(sub: Any) -> None:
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


def _add_sweep(sub: Any) -> None:
    w = sub.add_parser(
        "sweep",
        help="run a parameter sweep: many experiments, in parallel, resumable",
        description="Run every point of a sweep file (a base configuration and the axes to "
        "vary, or a list of points; see examples/sweep_*.toml and the sandbox.app.sweep_file "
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


def _add_capacity(sub: Any) -> None:
    c = sub.add_parser(
        "capacity",
        help="capacity curves: each chute over a ladder of feed rates, and its capacity",
        description="Run every chute of CONFIG (a continuous feed) at each feed rate of a "
        "ladder, with seed replicates, and give the yield loss and collateral index against "
        "throughput with replicate 95%% CIs, and each chute's capacity: the throughput at "
        "which its yield loss reaches --target-loss, interpolated between rungs, with its "
        "CI. The ladder is a sweep in DIR (resumable: the same command continues it); "
        "DIR/capacity.png, capacity.json, capacity.csv and report.html hold the answer.",
    )
    c.add_argument(
        "config", type=Path, metavar="CONFIG.toml", help="configuration (continuous feed)"
    )
    c.add_argument(
        "--target-loss",
        default="1%",
        metavar="LOSS",
        help="the yield loss the capacity is read at: '1%%' or a fraction such as 0.01 "
        "(default 1%%)",
    )
    c.add_argument(
        "--rates",
        metavar="R1,R2,...",
        help="the ladder's feed rates in t/h (default: the configured rate x 0.5, 1, 1.5, 2)",
    )
    c.add_argument(
        "--replicates", type=int, default=3, metavar="N", help="seeds per rate (default 3)"
    )
    c.add_argument(
        "--out", type=Path, metavar="DIR", help="ladder folder (default: sweeps/capacity-<name>)"
    )
    c.add_argument(
        "--workers",
        type=int,
        metavar="N",
        help="runs in parallel (default: one per core); results do not depend on it",
    )
    c.add_argument("--quiet", action="store_true", help="no progress bar")


def _add_validate(sub: Any) -> None:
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


def _add_report(sub: Any) -> None:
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


def _add_riemann(sub: Any) -> None:
    k = sub.add_parser(
        "riemann",
        help="exact solution of a Riemann problem of the continuum model",
        description="The exact entropy solution of rho_t + q(rho)_x = 0 for a jump from "
        "LEFT to RIGHT at x = 0 (docs/theory.md §5.3): its waves (shocks with their "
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


def _add_continuum(sub: Any) -> None:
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


def _add_compare(sub: Any) -> None:
    m = sub.add_parser(
        "compare",
        help="check a run's flow against the continuum models",
        description="For each chute of a run folder: start the kinetic model (the default) "
        "from each batch's grains at TAU0 and the thesis's kinematic-wave model (chutes of "
        "constant width) from its coarse-grained profile, and compare their predictions "
        "with the simulation at the later frames (L1 distance / grains, and the correlation "
        "of the fluctuations), beside three references: a constant density, the other "
        "batches' mean profile and the batch's grains in free flight. Writes compare.json "
        "and compare_<chute>.png into the run folder. The rules: docs/theory.md sections 6 "
        "and 9 (nothing is fitted to the later frames).",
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
    m.add_argument(
        "--classes",
        type=int,
        default=32,
        metavar="M",
        help="velocity classes of the kinetic model (32; see the README's convergence table)",
    )
    m.add_argument(
        "--refine",
        type=int,
        default=2,
        metavar="K",
        help="the kinetic model's cells per comparison cell (2)",
    )
    m.add_argument(
        "--particle-collisions",
        choices=tuple(COLLISION_RULES),
        default=DEFAULT_RULE,
        help=rules_help(),
    )
    m.add_argument(
        "--batches",
        type=int,
        metavar="N",
        help="compare only each chute's first N batches, N >= 2 (all): a quick look",
    )
