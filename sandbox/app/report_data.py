"""The numbers of ``chute report``: a sweep's (or one run's) records, grouped and compared.

The numbers come from each complete run's ``summary.json`` (the scores that
``chute score`` computes from the same ``exits.csv``) and are written to
``report.json`` beside the page. Runs are grouped by their *setting* (the
swept values other than the chutes and the seed) and *chute*; the replicates of
a group give a mean and a 95% confidence interval (Student's t on the
replicate values; none with one replicate). Differences between chutes at one
setting are paired by replicate: replicate ``r`` of every point has the same
seed, so the paired difference cancels the shared part of the noise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from scipy import stats

from analysis.boxcount import Signal, discriminant

from ..config.feedline import THROUGHPUT_RULES
from ..errors import ResultsError
from ..store.folder import load_run, read_exits, read_json, regular_file_inside
from ..store.run_folder import folder_status
from . import scoring, sweep
from .capacity import DEFAULT_TARGET, RATE_KEYS, capacity_numbers, curves
from .scoring import THROUGHPUT_TOLERANCE

METRICS = (
    ("yield_loss", "yield loss", "good grains ejected / good grains", 100.0, "%"),
    ("removal_efficiency", "removal", "defects removed / defects", 100.0, "%"),
    ("collateral_hits", "hits per defect", "good grains hit per defect", 1.0, ""),
    ("p_no_collateral", "P(no collateral)", "defects that hit no good grain", 1.0, ""),
    ("collateral_index", "collateral index", "hits / hits of a random feed (1 random)", 1.0, ""),
    ("c_donnelly", "c (Donnelly)", "edge-corrected nearest-neighbour c (0 random)", 1.0, ""),
    ("c_km_z", "c z vs hard-core", "(c_km - null) / null sd; < 0 clustered", 1.0, ""),
    ("dispersion", "dispersion", "variance / mean of box counts (1 random)", 1.0, ""),
    ("m", "m (C.5)", "box-count signal, grains per box", 1.0, ""),
)


"""Per metric: key in the scores, column title, meaning, display scale, unit."""

METRIC_RANGE = {
    "yield_loss": (0.0, 1.0),
    "removal_efficiency": (0.0, 1.0),
    "collateral_hits": (0.0, None),
    "p_no_collateral": (0.0, 1.0),
    "collateral_index": (0.0, None),
    "dispersion": (0.0, None),
    "m": (0.0, None),
}
"""The values a metric can take, where bounded: an interval shown is cut to them (a
Student-t interval over three replicates can reach below 0 for a yield loss)."""


LATER_METRICS = ("removal_efficiency",)
"""Metrics that run folders written before them lack: shown as not known there."""

IGNORED_KEYS = ("chutes", "seed")


@dataclass
class Record:
    """One chute of one complete run."""

    setting: tuple[tuple[str, str], ...]
    replicate: int
    chute: str
    run_dir: Path
    scores: dict[str, Any]


@dataclass
class Group:
    """The replicates of one chute at one setting."""

    setting: tuple[tuple[str, str], ...]
    chute: str
    records: list[Record] = field(default_factory=list)

    def values(self, key: str) -> np.ndarray:
        return np.array([float(r.scores[key]) for r in self.records])

    def by_replicate(self, key: str) -> dict[int, float]:
        return {r.replicate: float(r.scores[key]) for r in self.records}


def mean_ci(values: np.ndarray, level: float = 0.95) -> tuple[float, float, float]:
    """Mean and Student-t confidence interval of replicate values (nan bounds below 2)."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return math.nan, math.nan, math.nan
    m = float(np.mean(v))
    if v.size < 2:
        return m, math.nan, math.nan
    half = float(stats.t.ppf(0.5 + level / 2, v.size - 1) * np.std(v, ddof=1) / math.sqrt(v.size))
    return m, m - half, m + half


def setting_text(setting: tuple[tuple[str, str], ...]) -> str:
    """A sweep setting in words: ``key = value, ...`` (the base configuration's, none)."""
    return ", ".join(f"{k} = {v}" for k, v in setting) or "the base configuration"


def collect(folder: Path) -> tuple[list[Record], dict[str, Any]]:
    """Every complete run's per-chute scores, and facts about the folder."""
    folder = Path(folder)
    marker = regular_file_inside(folder, folder / "sweep.toml")  # never through a link
    if marker is not None:
        spec = sweep.load(marker)
        points = spec.points()
        info = {"kind": "sweep", "name": spec.name, "keys": list(spec.keys), "runs": len(points)}
        items: list[tuple[sweep.SweepPoint | None, Path]] = [
            (p, sweep.point_dir(folder, p)) for p in points
        ]
    elif (folder / "manifest.json").exists():
        if folder_status(folder) != "complete":
            load_run(folder)  # a damaged manifest says what is wrong with it
            raise ResultsError(
                f"{folder}: the run is {folder_status(folder)}, not complete: nothing to report"
            )
        info = {"kind": "run", "name": folder.name, "keys": [], "runs": 1}
        items = [(None, folder)]
    else:
        raise ResultsError(f"{folder} is neither a sweep folder (sweep.toml) nor a run folder")
    recs: list[Record] = []
    incomplete = []
    rules: set[str] = set()
    for p, run_dir in items:
        status = folder_status(run_dir)
        if status != "complete":
            incomplete.append({"run": run_dir.name, "status": status})
            continue
        config, _ = load_run(run_dir)  # the manifest and file checks
        rules.add(config.feed.throughput_rule)
        summary = read_json(run_dir / "summary.json")
        chutes = summary.get("chutes") if isinstance(summary, dict) else None
        unknown = sorted(set(chutes or ()) - {c.name for c in config.chutes})
        if unknown:
            raise ResultsError(
                f"{run_dir / 'summary.json'} names chutes {unknown} that config.toml does not have"
            )
        labels = p.labels if p is not None else {}
        setting = tuple((k, v) for k, v in labels.items() if k not in IGNORED_KEYS)
        rep = p.replicate if p is not None else 0
        recs.extend(
            Record(setting, rep, chute, run_dir, scores)
            for chute, scores in _scores(summary, run_dir / "summary.json")
        )
    if not recs:
        raise ResultsError(f"{folder} has no complete run with a scored chute to report on")
    info["incomplete"] = incomplete
    info["equal_throughput"] = [THROUGHPUT_RULES[r] for r in sorted(rules)]
    return recs, info


def _scores(summary: Any, path: Path) -> list[tuple[str, dict[str, Any]]]:
    """(chute, scores) of a summary.json, checked: every metric the report uses is a number."""
    need = {key for key, *_ in METRICS} | {"noise", "dispersion_noise", "frames"}
    need -= set(LATER_METRICS)
    if not isinstance(summary, dict) or not isinstance(summary.get("chutes"), dict):
        raise ResultsError(f"{path}: malformed, it has no table of chutes")
    out = []
    for chute, c in summary["chutes"].items():
        scores = c.get("scores") if isinstance(c, dict) else None
        if scores is None and isinstance(c, dict) and c.get("score_error"):
            continue  # a chute that could not be scored, and says why: nothing to report
        if not isinstance(scores, dict):
            raise ResultsError(f"{path}: chute {chute!r} has no scores")
        missing = sorted(need - set(scores))
        if missing:
            raise ResultsError(f"{path}: chute {chute!r} lacks the scores {missing}")
        wrong = [
            k for k in need if isinstance(scores[k], bool) or not isinstance(scores[k], int | float)
        ]
        if wrong:
            raise ResultsError(f"{path}: chute {chute!r} has non-numeric scores {sorted(wrong)}")
        later = {k: scores.get(k, math.nan) for k in LATER_METRICS}
        if any(isinstance(v, bool) or not isinstance(v, int | float) for v in later.values()):
            raise ResultsError(f"{path}: chute {chute!r} has non-numeric scores")
        out.append((str(chute), {**scores, **later}))
    return out


def group(records: list[Record]) -> list[Group]:
    """Records grouped by (setting, chute), in first-seen order."""
    out: dict[tuple[Any, str], Group] = {}
    for r in records:
        out.setdefault((r.setting, r.chute), Group(r.setting, r.chute)).records.append(r)
    return list(out.values())


def compare(best: Group, other: Group, key: str = "yield_loss") -> dict[str, Any]:
    """``best`` against ``other`` on ``key``: paired by replicate where both have it."""
    a, b = best.by_replicate(key), other.by_replicate(key)
    common = sorted(set(a) & set(b))
    diff = np.array([a[r] - b[r] for r in common])
    mean_b = float(np.mean(list(b.values())))
    d, lo, hi = mean_ci(diff) if common else (math.nan,) * 3
    return {
        "best": best.chute,
        "other": other.chute,
        "metric": key,
        "replicates": len(common),
        "mean_best": float(np.mean(list(a.values()))),
        "mean_other": mean_b,
        "difference": d,
        "difference_ci": [lo, hi],
        "relative": d / mean_b if mean_b else math.nan,
        "relative_ci": [lo / mean_b, hi / mean_b] if mean_b else [math.nan, math.nan],
    }


def sentence(c: dict[str, Any], setting: str) -> str:
    """One comparison in words."""
    rel = -100.0 * c["relative"]
    lo, hi = (100.0 * x for x in c["difference_ci"])
    text = (
        f"At {setting}, the {c['best']} chute gave {rel:.0f}% fewer collateral rejects than "
        f"the {c['other']} one (yield loss {100 * c['mean_best']:.3f}% against "
        f"{100 * c['mean_other']:.3f}%"
    )
    if c["replicates"] < 2:
        return text + "; one replicate, so no confidence interval: add replicates to the sweep)."
    text += (
        f"; difference {100 * c['difference']:+.3f} percentage points, 95% CI {lo:+.3f} to "
        f"{hi:+.3f}, paired over {c['replicates']} replicates)"
    )
    if lo <= 0 <= hi:
        text += ": not distinguishable at 95% with these replicates."
    else:
        text += "."
    return text


LADDER_KEYS = (
    ("dispersion", "index of dispersion", 1.0),
    ("morisita", "Morisita's index", 1.0),
    ("morisita_std", "standardised Morisita", 0.0),
)


"""Per count statistic on the box-size plots: key, axis title, its value for a random feed."""


def ladders(groups: list[Group]) -> dict[tuple[Any, str], list[dict[str, Any]]]:
    """Per group, the count statistics against box size: at each box size the replicate
    mean and 95% CI of each run's frame mean (from its exits, on its scored frames)."""
    by_run: dict[Path, dict[str, dict[str, Any]]] = {}
    for g in groups:
        for r in g.records:
            by_run.setdefault(r.run_dir, {})[r.chute] = r.scores
    run_lad = {}
    for run_dir, scores in by_run.items():
        config, _ = load_run(run_dir)
        exits = read_exits(run_dir / "exits.csv")
        run_lad[run_dir] = scoring.run_ladders(config, exits, scores)
    out = {}
    for g in groups:
        rungs: dict[float, dict[str, list[float]]] = {}
        for r in g.records:
            for rung in run_lad[r.run_dir][r.chute]:
                at = rungs.setdefault(rung.box_m, {k: [] for k, *_ in LADDER_KEYS})
                for k, *_ in LADDER_KEYS:
                    at[k].append(getattr(rung, k))
        out[(g.setting, g.chute)] = [
            {
                "box_m": b,
                **{
                    k: dict(zip(("mean", "lo", "hi"), mean_ci(np.array(v[k])), strict=True))
                    for k, *_ in LADDER_KEYS
                },
                "replicates": len(v["dispersion"]),
            }
            for b, v in sorted(rungs.items())
        ]
    return out


def report_numbers(
    folder: Path,
) -> tuple[
    dict[str, Any], list[Group], dict[str, Any], dict[tuple[Any, str], list[dict[str, Any]]]
]:
    """Everything the report says, as numbers: the folder's description, the groups,
    the numbers of ``report.json`` (groups, ranking per setting, pairs) and the box-count
    ladders per group."""
    records, info = collect(folder)
    groups = group(records)
    lad = ladders(groups)
    numbers: dict[str, Any] = {"folder": info, "groups": [], "pairs": [], "ranking": []}
    for g in groups:
        entry: dict[str, Any] = {
            "setting": dict(g.setting),
            "chute": g.chute,
            "replicates": len(g.records),
            "runs": [r.run_dir.name for r in g.records],
            "metrics": {},
        }
        for key, *_ in METRICS:
            m, lo, hi = mean_ci(g.values(key))
            entry["metrics"][key] = {"mean": m, "ci": [lo, hi], "values": g.values(key).tolist()}
        entry["ladder"] = lad[(g.setting, g.chute)]
        numbers["groups"].append(entry)
    cap = capacity_of(folder, info, groups)
    if cap is not None:
        numbers["capacity"] = cap
    for s in dict.fromkeys(g.setting for g in groups):
        gs = [g for g in groups if g.setting == s]
        numbers["ranking"].append(_ranking(gs, s))
        numbers["pairs"].extend(_pair(a, b, s) for i, a in enumerate(gs) for b in gs[i + 1 :])
    numbers["headline"] = headline(numbers)
    return info, groups, numbers, lad


def headline(numbers: dict[str, Any]) -> str:
    """The report's first line of findings: the chute with the least yield loss, at
    which setting where the best chute differs between settings, and "not
    distinguishable" where the 95% CI of its difference to the next chute holds 0."""
    blocks = [b for b in numbers.get("ranking", []) if b.get("order")]
    if not blocks:
        return "No setting has a complete run to rank."
    parts = []
    for b in blocks:
        best, where = b["order"][0], setting_text(tuple(b["setting"].items()))
        text = best
        if b["comparisons"]:
            c = b["comparisons"][0]
            lo, hi = c["difference_ci"]
            if c["replicates"] < 2:
                text += f" (one replicate: not told apart from {c['other']})"
            elif lo <= 0 <= hi:
                text += f" (not distinguishable from {c['other']} at 95%)"
        if b.get("throughput_differs"):
            text += " (fed at different rates)"
        parts.append((where, best, text))
    bests = {best for _, best, _ in parts}
    if len(bests) == 1 and len(parts) > 1 and all("(" not in t for _, _, t in parts):
        return f"Least yield loss: {parts[0][1]} at every setting tried ({len(parts)})."
    if len(parts) == 1:
        return f"Least yield loss: {parts[0][2]} at {parts[0][0]}."
    return "Least yield loss: " + "; ".join(f"{t} at {w}" for w, _, t in parts) + "."


def _ranking(gs: list[Group], s: tuple[tuple[str, str], ...]) -> dict[str, Any]:
    """The chutes of one setting from least to most yield loss, each compared in words
    with the first."""
    ranked = sorted(gs, key=lambda g: float(np.mean(g.values("yield_loss"))))
    rates = {g.chute: _feed_rate(g) for g in ranked}
    known = [v for v in rates.values() if math.isfinite(v) and v > 0]
    differs = bool(known) and max(known) / min(known) - 1.0 > THROUGHPUT_TOLERANCE
    comparisons = []
    for other in ranked[1:]:
        c = compare(ranked[0], other)
        c["text"] = sentence(c, setting_text(s))
        if differs:
            c["text"] = (
                f"Fed at different rates ({ranked[0].chute} {rates[ranked[0].chute]:.4g} "
                f"grains/s, {other.chute} {rates[other.chute]:.4g} grains/s), so this compares "
                "throughput as well as geometry: " + c["text"]
            )
        comparisons.append(c)
    block: dict[str, Any] = {
        "setting": dict(s),
        "order": [g.chute for g in ranked],
        "comparisons": comparisons,
    }
    block["feed_rate_grains_s"] = rates
    block["throughput_differs"] = differs
    return block


def _feed_rate(g: Group) -> float:
    """The mean feed rate (grains/s) of a group's runs; nan for folders written before
    scores carried it."""
    rates = [r.scores.get("feed_rate_grains_s") for r in g.records]
    ok = [float(v) for v in rates if isinstance(v, int | float) and not isinstance(v, bool)]
    return float(np.mean(ok)) if ok else math.nan


def _pair(a: Group, b: Group, s: tuple[tuple[str, str], ...]) -> dict[str, Any]:
    """The discriminants d (C.7) and d_ID of two chutes at one setting, paired by
    replicate, with their means and CIs."""
    ra, rb = {r.replicate: r for r in a.records}, {r.replicate: r for r in b.records}
    ds, dids, noises = [], [], []
    for rep in sorted(set(ra) & set(rb)):
        sa, sb = ra[rep].scores, rb[rep].scores
        ds.append(
            discriminant(
                Signal(sa["m"], sa["noise"], sa["frames"]),
                Signal(sb["m"], sb["noise"], sb["frames"]),
            )
        )
        dids.append(
            discriminant(
                Signal(sa["dispersion"], sa["dispersion_noise"], sa["frames"]),
                Signal(sb["dispersion"], sb["dispersion_noise"], sb["frames"]),
            )
        )
        noises.append(sa["noise"] + sb["noise"])
    return {
        "setting": dict(s),
        "a": a.chute,
        "b": b.chute,
        "d": mean_ci(np.array(ds)),
        "d_id": mean_ci(np.array(dids)),
        "words": pair_words(float(np.mean(dids))) if dids else "not known",
        "noise": float(np.mean(noises)) if noises else math.nan,
        "replicates": len(ds),
    }


def pair_words(d_id: float) -> str:
    """What a pair's discriminant on the index of dispersion says, in words: the measure
    that does not grow with the density of the feed (the thesis's d does, so between
    chutes fed at different rates its sign can say the opposite).

    >>> pair_words(-0.76), pair_words(2.5)
    ('A more uniform (within the noise)', 'B more uniform')
    """
    words = "A more uniform" if d_id < 0 else "B more uniform" if d_id > 0 else "equal"
    if not math.isfinite(d_id):
        return "not known"
    return words + (" (within the noise)" if abs(d_id) < 1 else "")


def capacity_of(folder: Path, info: dict[str, Any], groups: list[Group]) -> dict[str, Any] | None:
    """The capacity curves of a sweep with a feed-rate axis (``RATE_KEYS``), or None: a
    line per chute (and per other swept setting) over the rates each run was fed at,
    read at the target of the folder's ``capacity.json`` (``chute capacity``), else 1%."""
    key = next((k for k in info["keys"] if k in RATE_KEYS), None)
    if key is None:
        return None
    unit = RATE_KEYS[key]
    fed = "feed_rate_t_h" if unit == "t/h" else "feed_rate_grains_s"
    rows, grains_s = [], {}
    for g in groups:
        rest = tuple((k, v) for k, v in g.setting if k != key)
        name = g.chute + (f" ({setting_text(rest)})" if rest else "")
        for r in g.records:
            rate = r.scores.get(fed)
            rows.append(
                {
                    "chute": name,
                    "status": "complete",
                    "rate": rate,
                    **{m: r.scores.get(m) for m in ("yield_loss", "collateral_index")},
                }
            )
            if isinstance(rate, int | float) and isinstance(
                r.scores.get("feed_rate_grains_s"), float
            ):
                grains_s[float(rate)] = float(r.scores["feed_rate_grains_s"])
    target = _capacity_target(folder)
    found = curves(rows, "rate", target)
    if not found:
        return None
    numbers = capacity_numbers(found, target, unit, grains_s)
    numbers["key"] = key
    numbers["curves"] = found  # for the page; report.json takes the numbers above
    return numbers


def _capacity_target(folder: Path) -> float:
    """The target of the folder's ``capacity.json`` if it holds a sane one, else 1%."""
    path = regular_file_inside(folder, folder / "capacity.json")
    if path is None:
        return DEFAULT_TARGET
    try:
        target = read_json(path).get("target_loss")
    except (ResultsError, AttributeError):
        return DEFAULT_TARGET
    ok = isinstance(target, float) and 0.0 < target < 1.0
    return float(target) if ok else DEFAULT_TARGET
