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
        default=150,
        metavar="N",
        help="image resolution in dots per inch (default 150)",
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


def _cmd_run(args: argparse.Namespace, argv: Sequence[str]) -> int:
    from .experiment import ranking, run_experiment

    config = cfgmod.load(args.config) if args.config else cfgmod.ExperimentConfig()
    if args.seed is not None:
        config = dataclasses.replace(config, seed=args.seed)
    if args.workers is not None and args.workers < 1:
        raise ConfigError(f"--workers = {args.workers} is not allowed: a whole number >= 1")
    out = args.out
    if out is None:
        stamp = _dt.datetime.now(_dt.UTC).strftime("%Y%m%d-%H%M%S")
        out = Path("runs") / f"{config.name}-{stamp}"
    print(
        f"chute run: experiment {config.name!r}, seed {config.seed}, "
        f"{len(config.chutes)} chutes -> {out}",
        file=sys.stderr,
    )
    summary = run_experiment(
        config, out, argv=["chute", *argv], workers=args.workers, show_progress=not args.quiet
    )
    scores = {n: c["scores"] for n, c in summary["chutes"].items()}
    counts = summary["chutes"]
    print(f"{'chute':<12}{'entered':>9}{'exited':>9}{'remaining':>11}{'escaped':>9}")
    for n, c in counts.items():
        print(f"{n:<12}{c['entered']:>9}{c['exited']:>9}{c['remaining']:>11}{c['escaped']:>9}")
    print()
    print(score_table(scores, ranking(scores)))
    print(f"\nresults in {out}")
    bad = [n for n, c in counts.items() if c["escaped"]]
    if bad:
        print(
            f"error: grains escaped through the walls of {bad}; the run is marked failed",
            file=sys.stderr,
        )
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

    if args.dpi < 10 or args.dpi > 1200:
        raise ConfigError(f"--dpi = {args.dpi} is not allowed: a whole number from 10 to 1200")
    for p in render_run(args.run_dir, dpi=args.dpi):
        print(p)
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
        parser.print_help()
        return 2
    except (ConfigError, ResultsError, ValueError) as exc:
        print(f"chute {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"chute {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
