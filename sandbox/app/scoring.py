"""The scores of a run's exit records, with the run's own configuration: frames,
boxes, grain outlines, ejector (docs/theory.md §4); the ranking of chutes; and the
count statistics against box size."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from analysis.boxcount import discriminant
from analysis.ladder import LadderRung, dispersion_ladder
from analysis.linescan import Outline, frames_from_exits
from analysis.scores import FeedScore, score_exits

from ..config import ExperimentConfig, GrainConfig, to_dict
from ..config.feedline import feed_rate_grains_s, inlet_width_m
from ..errors import ConfigError, ResultsError
from ..store.folder import load_run, read_exits

LADDER_BOX_M = (0.002, 0.003, 0.005, 0.008, 0.012, 0.02, 0.03, 0.05)


"""Box sizes (metres) of the dispersion-against-box-size plot."""


def score_records(
    config: ExperimentConfig,
    exits: Mapping[str, Mapping[str, np.ndarray]],
    chutes: Sequence[str] | None = None,
) -> dict[str, FeedScore]:
    """Scores per chute: frames and boxes from the run's own configuration, for every
    chute of ``config`` (or the ``chutes`` named, each of which it must have)."""
    outline = grain_outlines(config)
    known = [c.name for c in config.chutes]
    unknown = [c for c in chutes or () if c not in known]
    if unknown:
        raise ResultsError(f"chutes {unknown} are not in the configuration (it has {known})")
    out = {}
    for chute in config.chutes:
        if chutes is not None and chute.name not in chutes:
            continue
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


def scores_or_reasons(
    config: ExperimentConfig, exits: Mapping[str, Mapping[str, np.ndarray]]
) -> tuple[dict[str, dict[str, Any]], dict[str, str]]:
    """Per chute its scores (as in ``summary.json``), or why it cannot be scored (a
    degenerate but valid run: one row released at once leaves in one instant, a feed
    that left fewer than two grains): the run keeps its records and says why."""
    scores, reasons = {}, {}
    for chute in config.chutes:
        try:
            score = score_records(config, exits, [chute.name])[chute.name].as_dict()
        except (ValueError, ResultsError) as exc:
            reasons[chute.name] = str(exc)
            continue
        scores[chute.name] = {**score, **throughput(config, chute.name)}
    return scores, reasons


THROUGHPUT_TOLERANCE = 0.03
"""Chutes whose feed rates differ by more than this fraction are flagged in the words,
``summary.json`` and ``report.json``, never ranked silently."""


SCORE_MEANINGS = {
    "yield_loss": (
        "yield loss",
        "good grains blown out with the defects, per good grain fed: at 1 t/h fed, 1% is "
        "10 kg of good grain an hour (at 5 t/h and 500 per tonne, 0.5% costs 12.5 an hour)",
        "0 is perfect; a random (Poisson) feed of the same density sets the usual level, "
        "so compare chutes at one throughput",
    ),
    "removal_efficiency": (
        "removal efficiency",
        "defects blown out, per defect: the jet footprint covers at least "
        "ejector.removal_threshold of the defect's outline",
        "1 is perfect; a shorter or narrower jet loses fewer good grains and removes fewer "
        "defects, so read it beside the yield loss",
    ),
    "collateral_index": (
        "collateral index",
        "good grains hit per defect, against the hits of a random feed at the same rate",
        "1 is a random feed; above 1 the feed is clustered (1.2: 20% more good grains lost "
        "than random), below 1 more even than random",
    ),
    "collateral_hits": (
        "hits per defect",
        "good grains inside the jet footprint of a defect, on average",
        "grows with density: compare at one throughput",
    ),
    "c_donnelly": (
        "nearest-neighbour c (edge-corrected)",
        "how close grains' nearest neighbours are against a random pattern",
        "0 random, below 0 clustered, 1 a square lattice",
    ),
    "dispersion": (
        "index of dispersion",
        "variance over mean of the box counts of the line-scan image",
        "1 random, above 1 clustered, below 1 more even",
    ),
}
"""Each score: its name, one sentence of what it means, and its scale; the terminal's
table, the report and the documentation say these words."""


def throughput(config: ExperimentConfig, chute: str) -> dict[str, float]:
    """The rate ``chute`` is fed at, grains/s and t/h: every score carries it, so that no
    two chutes are compared without it (``grains scored`` is the score's ``n``)."""
    c = next(c for c in config.chutes if c.name == chute)
    rate = feed_rate_grains_s(config.feed, config.mixture, c, config.chute_line_count(c),
                              config.chute_share(c))  # fmt: skip
    t_h = rate * config.mixture.mass_mean_kg * 3.6
    width = inlet_width_m(c, config.feed)
    return {
        "feed_rate_grains_s": rate,
        "feed_rate_t_h": t_h,
        "feed_rate_t_h_per_m": t_h / width,
        "inlet_width_m": width,
        "incline_deg": config.physics_of(c).incline_deg,
    }


def scored(summary: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    """The scores of a ``summary.json`` by chute, leaving out the chutes that could not
    be scored (``"scores": null`` with a ``score_error``)."""
    chutes = summary.get("chutes", {})
    return {n: c["scores"] for n, c in chutes.items() if c.get("scores") is not None}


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


def mixture_sizes(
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


def _type_indices(config: ExperimentConfig, ex: Mapping[str, np.ndarray], chute: str) -> np.ndarray:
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


def score_run(
    run_dir: Path, other: Path | None = None, pairs: Sequence[tuple[str, str]] | None = None
) -> dict[str, dict[str, Any]]:
    """Scores of a saved run per chute; with ``other``, the discriminant d (A =
    ``run_dir``) of each chute name found in both, or of each ``pairs`` entry ``(chute
    of A, chute of B)``, keyed ``"A:B"`` where the names differ. Where the two runs'
    feeds or grains differ, each compared chute says so (``not_like_for_like``)."""
    config, _ = load_run(run_dir)
    scores = score_records(config, read_exits(Path(run_dir) / "exits.csv"))
    out = {name: {**s.as_dict(), **throughput(config, name)} for name, s in scores.items()}
    if other is None:
        if pairs:
            raise ConfigError("--chutes pairs the chutes of two runs: give a second run folder")
        return out
    config_b, _ = load_run(other)
    scores_b = score_records(config_b, read_exits(Path(other) / "exits.csv"))
    if pairs is None:
        pairs = [(n, n) for n in scores if n in scores_b]
        if not pairs:
            raise ResultsError(
                f"{run_dir} and {other} have no chute names in common "
                f"({sorted(scores)} vs {sorted(scores_b)}): name the pairs with --chutes "
                "NAME_A:NAME_B"
            )
    for a, b in pairs:
        for name, have, where in ((a, scores, run_dir), (b, scores_b, other)):
            if name not in have:
                raise ConfigError(
                    f"--chutes = {a}:{b} is not allowed: {where} has no scored chute "
                    f"{name!r} (it has {', '.join(sorted(have))})"
                )
    unlike = unlike_runs(config, config_b)
    paired = {}
    for a, b in pairs:
        key = a if a == b else f"{a}:{b}"
        row = dict(out[a])
        row["d"] = discriminant(scores[a].signal, scores_b[b].signal)
        row["d_id"] = discriminant(scores[a].dispersion_signal, scores_b[b].dispersion_signal)
        rate_b = throughput(config_b, b)["feed_rate_grains_s"]
        rates = (row["feed_rate_grains_s"], rate_b)
        why = list(unlike)
        apart = abs(rates[0] / rates[1] - 1.0) > THROUGHPUT_TOLERANCE if rates[1] else rates[0] > 0
        if apart:
            why.append(f"feed rates {rates[0]:.4g} and {rates[1]:.4g} grains/s")
        if why:
            row["not_like_for_like"] = "; ".join(why)
        paired[key] = row
    return paired


def unlike_runs(a: ExperimentConfig, b: ExperimentConfig) -> list[str]:
    """How two runs' feeds and grains differ (empty where they do not): the sections a
    comparison of their chutes takes to be the same."""
    da, db = to_dict(a), to_dict(b)
    return [f"their [{s}] differ" for s in ("feed", "grains", "grain_types")
            if da.get(s) != db.get(s)]  # fmt: skip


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
