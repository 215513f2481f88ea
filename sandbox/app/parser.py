"""The ``chute`` command line's commands and options, as one table (:data:`COMMANDS`):
the parser is built from it (:func:`parser`), and so is the command-line reference of
the documentation. An option said the same way by several commands (``--out``,
``--workers``, ``--quiet``, ``--json``, a run folder) is written once."""

from __future__ import annotations

import argparse
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from ..compare.rules import COLLISION_RULES, DEFAULT_RULE, rules_help

DESCRIPTION = """\
Chute flow of grains: simulate grains sliding down inclined chutes (pymunk,
SI units: metres, seconds, kilograms), record every grain leaving at the
exit line, and score how uniform the exit feed is with the clustering
measures of the thesis (docs/theory.md, "Scores")."""


@dataclass(frozen=True)
class Option:
    """One argument of a command: a positional one (``name`` without dashes) or an
    option (``name`` with them), with what argparse needs of it."""

    name: str
    help: str
    type: Callable[[str], Any] | None = None
    metavar: str | None = None
    default: Any = None
    choices: tuple[str, ...] | None = None
    flag: bool = False
    """An option without a value (``store_true``)."""
    nargs: str | None = None
    required: bool = False

    @property
    def positional(self) -> bool:
        return not self.name.startswith("-")

    def add_to(self, p: argparse.ArgumentParser) -> None:
        """Add this argument to the (sub-)parser ``p``."""
        kw: dict[str, Any] = {"help": self.help}
        if self.flag:
            kw["action"] = "store_true"
        else:
            for key in ("type", "metavar", "choices", "nargs"):
                if getattr(self, key) is not None:
                    kw[key] = getattr(self, key)
            if self.default is not None:
                kw["default"] = self.default
        if self.required:
            kw["required"] = True
        p.add_argument(self.name, **kw)


@dataclass(frozen=True)
class Command:
    """One ``chute`` command: its one-line help, its description and its arguments."""

    name: str
    help: str
    description: str
    options: tuple[Option, ...]

    def option(self, name: str) -> Option:
        """The argument called ``name`` (``--out``, ``run_dir``)."""
        return next(o for o in self.options if o.name == name)


RUN_DIR = Option("run_dir", "run folder", type=Path, metavar="DIR")
QUIET = Option("--quiet", "no progress bar", flag=True)
JSON = Option("--json", "print one JSON object instead of a table", flag=True)
WORKERS = Option(
    "--workers",
    "runs in parallel (default: one per core); results do not depend on it",
    type=int,
    metavar="N",
)
DIAGRAM_CHOICES = "{thesis,gamma,circle,FILE}"


def _out(help: str, metavar: str = "DIR") -> Option:
    return Option("--out", help, type=Path, metavar=metavar)


RUN = Command(
    "run",
    "run one experiment (the built-in default without CONFIG)",
    "Simulate the configured feed down every chute of the experiment, write the run "
    "folder (config.toml, manifest.json, exits.csv, summary.json, snapshots.npz, PNG "
    "images) and print the clustering scores per chute. Without CONFIG the built-in "
    "default experiment runs: 16 batches of 1 mm disks down the four thesis chutes "
    "(straight, widening, tapered, bent), 1 m long, inclined at 60 degrees. Configuration "
    "values are in SI units: lengths in metres (_m), times in seconds (_s), speeds in "
    "m/s, angles in degrees (_deg).",
    (
        Option("config", "experiment configuration (TOML); a run folder's config.toml "
               "reproduces that run", type=Path, metavar="CONFIG.toml", nargs="?"),
        _out("output folder, which must not exist or be empty (default: "
             "runs/<name>-<UTC time>)"),
        Option("--seed", "random seed (a whole number >= 0), overriding the configuration's",
               type=int, metavar="N"),
        replace(WORKERS, help="processes to simulate chutes in parallel (default: one per "
                "core, at most one per chute); results do not depend on it"),
        replace(QUIET, help="no progress line"),
        Option("--resume", "continue a run folder that did not complete (killed, "
               "interrupted or failed) from its checkpoints, with its own config.toml; a "
               "resumed run is continuous with the first part but not bit-identical to an "
               "unbroken one", type=Path, metavar="DIR"),
        Option("--checkpoint-every", "seconds of wall time between checkpoints of each "
               "chute (default 60)", type=float, metavar="S", default=60.0),
    ),
)  # fmt: skip

SCORE = Command(
    "score",
    "score a saved run, or compare two",
    "Scores from a run folder's exits.csv, per chute: n (grains scored), c "
    "(nearest-neighbour statistic (C.1), uncorrected; 0 random, 1 square lattice, < 0 "
    "clustered), m and noise (box-count signal (C.5) and noise (C.6), grains per box). "
    "With a second run folder DIR_B, also the discriminant d (C.7) per chute name found "
    "in both, with A = DIR: d < 0 means DIR's feed is the more uniform. The frames "
    "(images) and boxes come from each run's own config.toml: the exit width, the "
    "recorded time span cut into score.frames images, boxes of about score.box_m metres.",
    (
        replace(RUN_DIR, help="run folder (feed A)"),
        Option("other_dir", "second run folder (feed B) for the discriminant", type=Path,
               metavar="DIR_B", nargs="?"),
        Option("--chutes", "with DIR_B, compare these chutes of the two runs, a comma-"
               "separated list of NAME_A:NAME_B pairs (default: each name found in both)",
               metavar="A:B[,A:B...]"),
        replace(JSON, help="print one JSON object keyed by chute name instead of a table"),
    ),
)  # fmt: skip

RENDER = Command(
    "render",
    "re-draw a saved run's images",
    "Re-draw snapshot.png, linescan_<chute>.png and scores.png from a run folder's saved "
    "files, without simulating again.",
    (
        RUN_DIR,
        Option("--dpi", "resolution in dots per inch (default 150 for images, 60 for "
               "animations)", type=int, metavar="N"),
        Option("--animate", "instead of the images, write an animation of the flow down "
               "every chute from the stored trajectories (GIF through Pillow; MP4 needs "
               "ffmpeg on the PATH)", type=Path, metavar="FILE.gif|FILE.mp4"),
        Option("--fps", "animation frames per second (20)", type=int, metavar="N",
               default=20),
        Option("--every", "animate every K-th stored trajectory frame (default 1: all)",
               type=int, metavar="K", default=1),
    ),
)  # fmt: skip

SCHEDULER = Option("--scheduler", "run on this Dask distributed scheduler (needs the 'dask' "
                   "extra; default: the CHUTE_SCHEDULER environment variable, else a local "
                   "process pool); the workers must see DIR at the same path",
                   metavar="tcp://HOST:PORT")  # fmt: skip

SWEEP = Command(
    "sweep",
    "run a parameter sweep: many experiments, in parallel, resumable",
    "Run every point of a sweep file (a base configuration and the axes to vary, or a "
    "list of points; see examples/sweep_*.toml and the sandbox.app.sweep_file "
    "docstring). Each run goes to DIR/runs/<hash of its resolved configuration>/ with "
    "the layout of chute run; DIR/table.csv lists every run and chute with its "
    "parameters, status, wall time and scores. Re-running the same sweep into the same "
    "DIR skips completed runs and redoes failed or interrupted ones. Runs go to a "
    "process pool on this machine, or to a Dask cluster with --scheduler.",
    (
        Option("sweep", "sweep file", type=Path, metavar="SWEEP.toml"),
        _out("sweep folder (default: sweeps/<name>); re-running into it resumes the sweep"),
        WORKERS,
        SCHEDULER,
        QUIET,
        Option("--verbose", "also each run's own progress (debug)", flag=True),
    ),
)  # fmt: skip

OPTIMIZE = Command(
    "optimize",
    "design a chute and its ejector: search a family of designs with optuna",
    "Search the designs a study file describes (parameters with bounds on a base "
    "configuration, an objective such as yield_loss, constraints such as "
    "removal_efficiency >= 0.95; see examples/optimize_*.toml and the "
    "sandbox.app.study_file docstring) with optuna's samplers (TPE by default), a round "
    "of designs at a time, each the mean of its replicates on the same seeds. The study "
    "lives in DIR/study.db (SQLite) with every round's runs in DIR/rounds/; re-running "
    "the same command continues a stopped study. Then the best designs are run again on "
    "fresh seeds, paired with the base design, and DIR gets trials.csv, validation.json, "
    "best.toml (for chute run as it is) and optimize.html.",
    (
        Option("study", "study file", type=Path, metavar="STUDY.toml"),
        _out("study folder (default: studies/<name>); re-running into it continues the study"),
        WORKERS,
        SCHEDULER,
        QUIET,
        Option("--no-validate", "skip the re-run of the best designs on fresh seeds",
               flag=True),
    ),
)  # fmt: skip

CAPACITY = Command(
    "capacity",
    "capacity curves: each chute over a ladder of feed rates, and its capacity",
    "Run every chute of CONFIG (a continuous feed) at each feed rate of a ladder, with "
    "seed replicates, and give the yield loss and collateral index against throughput "
    "with replicate 95% CIs, and each chute's capacity: the throughput at which its "
    "yield loss reaches --target-loss, interpolated between rungs, with its CI. The "
    "ladder is a sweep in DIR (resumable: the same command continues it); "
    "DIR/capacity.png, capacity.json, capacity.csv and report.html hold the answer.",
    (
        Option("config", "configuration (continuous feed)", type=Path,
               metavar="CONFIG.toml"),
        Option("--target-loss", "the yield loss the capacity is read at: '1%%' or a "
               "fraction such as 0.01 (default 1%%)", metavar="LOSS", default="1%"),
        Option("--rates", "the ladder's feed rates in t/h (default: the configured rate x "
               "0.5, 1, 1.5, 2)", metavar="R1,R2,..."),
        Option("--replicates", "seeds per rate (default 3)", type=int, metavar="N",
               default=3),
        _out("ladder folder (default: sweeps/capacity-<name>)"),
        WORKERS,
        QUIET,
    ),
)  # fmt: skip

VALIDATE = Command(
    "validate",
    "run the validation cases and print each measured figure beside the expected",
    "Reproduce the thesis's checks on this machine: restitution of head-on impacts "
    "(disks and rice, grain-grain and grain-wall, e = 0 to 1), one grain between narrow "
    "walls against the difference equations (2.11-2.13) and their continuum limit (ch. "
    "2), the cluster spacing of a cosine feed (App. B, Table B.1) and escapes through "
    "the walls of every thesis chute. Exit status 1 if any case fails.",
    (
        Option("--quick", "fewer cases and a shorter escape run", flag=True),
        replace(JSON, help="print one JSON object keyed by case name: measured, expected, "
                "tolerance, pass"),
    ),
)  # fmt: skip

REPORT = Command(
    "report",
    "write an HTML report of a sweep (or of one run)",
    "A self-contained HTML report (images inline; open it in any browser) of a sweep "
    "folder or a run folder: scores per chute and setting with replicate means and 95% "
    "confidence intervals, collateral-ejection figures, the discriminant between every "
    "pair of chutes, line-scan images side by side, scores against each swept "
    "parameter, and a plain-language ranking. Also writes report.json with the same "
    "numbers.",
    (
        Option("dir", "sweep folder or run folder", type=Path, metavar="DIR"),
        _out("report file (default DIR/report.html)", "FILE.html"),
    ),
)  # fmt: skip

RIEMANN = Command(
    "riemann",
    "exact solution of a Riemann problem of the continuum model",
    "The exact entropy solution of rho_t + q(rho)_x = 0 for a jump from LEFT to RIGHT "
    "at x = 0 (docs/theory.md §5.3): its waves (shocks with their Rankine-Hugoniot "
    "speed, fans with their range of speeds) left to right. A state is a density with a "
    "branch sign: 4+ moves right (upper branch, q = +Q), 13- moves left (q = -Q). "
    "Opposite branches clash through rho_max (right-moving left state) or separate "
    "through 0.",
    (
        Option("--diagram", "fundamental diagram: thesis (6.10, rho_max 15, rho_T 6), gamma "
               "(6.11), circle (7.98) or a CSV file with columns rho,q (default thesis)",
               metavar=DIAGRAM_CHOICES, default="thesis"),
        Option("--rho-max", "jamming density of the circle", type=float, metavar="R"),
        Option("--rho-t", "rho_T of (6.10)", type=float, metavar="R", default=6.0),
        Option("--left", "left state, e.g. 5+", metavar="RHO[+|-]", required=True),
        Option("--right", "right state, e.g. 4-", metavar="RHO[+|-]", required=True),
        Option("--t", "time of the profile", type=float, metavar="T", default=1.0),
        replace(JSON, help="print the waves as one JSON object"),
        Option("--plot", "x-t diagram and profile", type=Path, metavar="FILE.png"),
    ),
)  # fmt: skip

CONTINUUM = Command(
    "continuum",
    "run a viscous continuum case (diagram, scheme, grid, conditions)",
    "March rho_t + q_x = nu rho_xx from a case file (see examples/continuum_*.toml and "
    "the continuum.case docstring) and write config.toml, profiles.npz (x, times, rho, "
    "branch), summary.json (mass balance, steps) and profiles.png to the output folder.",
    (
        Option("config", "case file", type=Path, metavar="CONFIG.toml"),
        _out("output folder, which must not exist or be empty (default: "
             "runs/continuum-<name>-<UTC time>)"),
        replace(QUIET, help="no progress line"),
    ),
)  # fmt: skip

COMPARE = Command(
    "compare",
    "check a run's flow against the continuum models",
    "For each chute of a run folder, from each batch's grains at TAU0 after its release: "
    "the particle model (the default model: the kinetic equation solved with particles "
    "that carry each grain's depth and down-chute speed), the kinetic model on velocity "
    "classes, and the thesis's kinematic-wave model from the batch's coarse-grained "
    "profile (between the walls at the batch's depth where the width varies). Their "
    "predictions are compared with the simulation at the later frames (L1 distance / "
    "grains, and the correlation of the fluctuations), beside three references: a "
    "constant density, the other batches' mean profile and the batch's grains in free "
    "flight. Writes compare.json and compare_<chute>.png into the run folder. The rules: "
    "docs/theory.md sections 6 and 9 (nothing is fitted to the later frames).",
    (
        RUN_DIR,
        replace(JSON, help="print the comparison as JSON"),
        Option("--cells", "cells across (150)", type=int, metavar="N", default=150),
        Option("--width-m", "kernel width, metres (0.002)", type=float, metavar="W",
               default=0.002),
        Option("--kernel", "the coarse-graining kernel (gaussian)",
               choices=("gaussian", "lucy"), default="gaussian"),
        Option("--diagram", "use this diagram (in its own units: densities and fluxes are "
               "scaled to its rho_max and Q_max) instead of the one fitted to the run",
               metavar=DIAGRAM_CHOICES),
        Option("--tau0", "start, s after release (0.04)", type=float, metavar="S",
               default=0.04),
        Option("--classes", "velocity classes of the kinetic model (32; see the README's "
               "convergence table)", type=int, metavar="M", default=32),
        Option("--refine", "the kinetic model's cells per comparison cell (2)", type=int,
               metavar="K", default=2),
        Option("--particle-collisions", rules_help(), choices=tuple(COLLISION_RULES),
               default=DEFAULT_RULE),
        Option("--batches", "compare only each chute's first N batches, N >= 2 (all): a "
               "quick look, written to compare_firstN.json and compare_firstN_<chute>.png "
               "beside a full comparison, never over it", type=int, metavar="N"),
        _out("write compare.json and the figures into this folder instead of the run "
             "folder (made if missing): for a run folder you cannot write to"),
    ),
)  # fmt: skip

EXPORT = Command(
    "export",
    "export a run's trajectories and walls for ParaView (VTK)",
    "Write every chute's walls and trajectory frames (trajectories.npz) as VTK XML files "
    "for ParaView and other DEM post-processors: per chute <chute>_walls.vtu, one "
    "<chute>_NNNN.vtu per frame (grains as vertices with grain_id, batch and velocity) "
    "and <chute>.pvd, the time series to open.",
    (
        RUN_DIR,
        Option("--vtk", "VTK XML (.vtu, .pvd): the format", flag=True, required=True),
        _out("folder to write (must not exist or be empty; default DIR/vtk)", "OUT"),
    ),
)  # fmt: skip

COMMANDS: dict[str, Command] = {
    c.name: c
    for c in (
        RUN,
        SCORE,
        RENDER,
        SWEEP,
        OPTIMIZE,
        CAPACITY,
        VALIDATE,
        REPORT,
        RIEMANN,
        CONTINUUM,
        COMPARE,
        EXPORT,
    )  # fmt: skip
}
"""Every ``chute`` command by name, in the order ``chute --help`` lists them."""


def parser() -> argparse.ArgumentParser:
    """The parser of every ``chute`` command, built from :data:`COMMANDS`."""
    p = argparse.ArgumentParser(
        prog="chute", description=DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument(
        "--version", action="version", version=f"chute {version()}", help="print the version"
    )
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    for c in COMMANDS.values():
        s = sub.add_parser(c.name, help=c.help, description=c.description)
        for o in c.options:
            o.add_to(s)
    return p


def version() -> str:
    """The installed toolkit's version ("0+unknown" where it is not installed)."""
    from importlib import metadata

    try:
        return metadata.version("chute-flow")
    except metadata.PackageNotFoundError:
        return "0+unknown"
