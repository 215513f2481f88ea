"""``chute capacity``: each chute over a ladder of continuous feed rates, and the
throughput it takes at a target yield loss.

The ladder is a sweep (:mod:`sandbox.app.sweep_file`) on the axis ``feed.rate_t_h``
with seed replicates, in a sweep folder (resumable as ``chute sweep`` is). Its
``table.csv`` gives, per chute, rate and replicate, the yield loss and the collateral
index; :mod:`analysis.capacity` turns them into rungs with replicate 95% CIs and the
capacity at the target, interpolated with its CI (theory: ``docs/theory.md`` §8).
The numbers go to ``capacity.json`` and ``capacity.csv``, the chart to
``capacity.png``, beside the sweep's table.

Replicate ``r`` has the same seed at every rate, as in any sweep, so neighbouring
rungs share their random numbers and the curve is smoother than independent runs
would make it; the CIs are per rung all the same.
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from analysis.capacity import CURVE_METRICS, Curve, capacity, ranked, rung

from .. import config as cfgmod
from ..config import ExperimentConfig
from ..config.feedline import resolved_rate_grains_s
from ..errors import ConfigError, bad
from ..store.folder import save_figure, write_atomic
from . import sweep as sw

RATE_KEYS = {"feed.rate_t_h": "t/h", "feed.rate_grains_s": "grains/s"}
"""The sweep axes that make a capacity ladder, and their units."""

DEFAULT_TARGET = 0.01
MAX_RUNGS = 50
MAX_REPLICATES = 100

Measure = Callable[[sw.Sweep, Path], list[dict[str, str]]]
"""Runs a ladder's sweep into a folder and returns its ``table.csv`` rows (the
scoring layer; tests put a synthetic feed in its place)."""


def parse_target(text: str) -> float:
    """``--target-loss``: ``"1%"`` or a fraction such as ``"0.01"``, in (0, 1).

    >>> parse_target("1%"), parse_target("0.005")
    (0.01, 0.005)
    """
    allowed = "a yield loss above 0 and below 100%, as '1%' or as a fraction such as 0.01"
    s = str(text).strip()
    try:
        value = float(s[:-1]) / 100.0 if s.endswith("%") else float(s)
    except ValueError:
        raise ConfigError(f"--target-loss {text!r} is not allowed: {allowed}") from None
    if not (math.isfinite(value) and 0.0 < value < 1.0):
        raise ConfigError(f"--target-loss {text!r} is not allowed: {allowed}")
    return value


def parse_rates(text: str) -> list[float]:
    """``--rates``: comma-separated feed rates in t/h, each > 0, all different.

    >>> parse_rates("0.004, 0.008,0.012")
    [0.004, 0.008, 0.012]
    """
    allowed = f"2 to {MAX_RUNGS} different feed rates in t/h, each > 0, comma-separated"
    try:
        rates = [float(r) for r in str(text).split(",")]
    except ValueError:
        raise ConfigError(f"--rates {text!r} is not allowed: {allowed}") from None
    ok = all(math.isfinite(r) and 0 < r <= 1e4 for r in rates)
    if not ok or not 2 <= len(rates) <= MAX_RUNGS or len(set(rates)) != len(rates):
        raise ConfigError(f"--rates {text!r} is not allowed: {allowed}")
    return sorted(rates)


def default_rates(config: ExperimentConfig) -> list[float]:
    """The configured feed rate times 0.5, 1, 1.5 and 2 (t/h)."""
    t_h = config.feed.rate_t_h or _t_h(config, config.feed.rate_grains_s)
    return [float(f"{f * t_h:.6g}") for f in (0.5, 1.0, 1.5, 2.0)]


def _t_h(config: ExperimentConfig, grains_s: float) -> float:
    return grains_s * config.mixture.mass_mean_kg * 3600.0 / 1000.0


def ladder(config: ExperimentConfig, rates: Sequence[float], replicates: int) -> sw.Sweep:
    """The sweep of a capacity ladder: ``config`` at each rate (t/h), ``replicates``
    seeds each. The feed must be continuous."""
    if config.feed.kind != "continuous":
        raise bad(
            "feed.kind",
            config.feed.kind,
            "'continuous' for chute capacity (a ladder of feed rates in t/h); "
            "see examples/capacity.toml",
        )
    if isinstance(replicates, bool) or not isinstance(replicates, int):
        raise bad("--replicates", replicates, f"a whole number from 2 to {MAX_REPLICATES}")
    if not 2 <= replicates <= MAX_REPLICATES:
        raise ConfigError(
            f"--replicates {replicates} is not allowed: a whole number from 2 to "
            f"{MAX_REPLICATES} (the confidence intervals are over the replicates)"
        )
    base = cfgmod.to_dict(config)
    base["feed"]["rate_grains_s"] = 0.0
    base["feed"]["rate_t_h"] = float(rates[0])
    data = {
        "name": f"capacity-{config.name}",
        "replicates": replicates,
        "base": base,
        "axes": {"feed.rate_t_h": [float(r) for r in rates]},
    }
    return sw.from_dict(data)


def run_ladder(workers: int | None = None, progress: bool = True, stream: Any = None) -> Measure:
    """The real scoring layer: run the ladder's sweep and read its table."""

    def measure(spec: sw.Sweep, out_dir: Path) -> list[dict[str, str]]:
        done = sw.run_sweep(spec, out_dir, workers=workers, progress=progress, stream=stream)
        return sw.read_table(done.table)

    return measure


def curves(rows: Iterable[Mapping[str, Any]], key: str, target: float) -> list[Curve]:
    """Per chute (and per other swept setting, named in the chute's label), the rungs of
    each score in ``CURVE_METRICS`` over the rates in column ``key``, from the rows of a
    sweep's ``table.csv`` (complete runs only), and the yield-loss capacity at
    ``target``."""
    values: dict[str, dict[float, dict[str, list[float]]]] = {}
    for row in rows:
        if row.get("status") != "complete" or not row.get("chute"):
            continue
        rate = _number(row.get(key))
        if rate is None:
            continue
        at = values.setdefault(row["chute"], {}).setdefault(
            rate, {m: [] for m, *_ in CURVE_METRICS}
        )
        for m, *_ in CURVE_METRICS:
            v = _number(row.get(m))
            if v is not None:
                at[m].append(v)
    out = []
    for chute, by_rate in values.items():
        rates = sorted(by_rate)
        rungs = {m: tuple(rung(r, by_rate[r][m]) for r in rates) for m, *_ in CURVE_METRICS}
        out.append(Curve(chute, rungs, capacity(rungs["yield_loss"], target)))
    return out


def _number(text: Any) -> float | None:
    try:
        v = float(text)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


@dataclass(frozen=True)
class CapacityResult:
    """What :func:`run_capacity` found and wrote."""

    folder: Path
    target: float
    curves: list[Curve]
    grains_s: dict[float, float]
    incomplete: int
    figure: Path | None


def run_capacity(
    config: ExperimentConfig,
    rates: Sequence[float],
    replicates: int,
    target: float,
    out_dir: Path,
    measure: Measure | None = None,
) -> CapacityResult:
    """Run (or continue) the ladder into ``out_dir`` and write its capacity files."""
    from ..draw.capacity import capacity_figure

    spec = ladder(config, rates, replicates)
    out_dir = Path(out_dir)
    rows = (measure or run_ladder())(spec, out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    # the table's rate column is short text; the exact rate is the point's own
    exact = {p.index: repr(p.config.feed.rate_t_h) for p in spec.points()}
    rows = [{**r, "feed.rate_t_h": exact.get(int(r.get("point") or -1), "")} for r in rows]
    found = curves(rows, "feed.rate_t_h", target)
    grains_s = {float(r): resolved_rate_grains_s(p.config.feed, p.config.mixture)
                for p in spec.points() for r in [p.config.feed.rate_t_h]}  # fmt: skip
    incomplete = len({r["run"] for r in rows if r.get("status") != "complete"})
    numbers = capacity_numbers(found, target, "t/h", grains_s)
    numbers["incomplete_runs"] = incomplete
    write_atomic(out_dir / "capacity.json", json.dumps(numbers, indent=2))
    write_atomic(out_dir / "capacity.csv", capacity_csv(found, grains_s))
    figure = None
    if found:
        figure = out_dir / "capacity.png"
        save_figure(capacity_figure(found, target, "t/h"), figure, 110)
    return CapacityResult(out_dir, target, found, grains_s, incomplete, figure)


def capacity_numbers(
    found: Sequence[Curve], target: float, unit: str, grains_s: Mapping[float, float]
) -> dict[str, Any]:
    """The numbers of ``capacity.json``."""
    return {
        "target_loss": target,
        "unit": unit,
        "rates": sorted(grains_s),
        "rates_grains_s": [grains_s[r] for r in sorted(grains_s)],
        "chutes": {c.chute: c.as_dict(unit) for c in found},
        "order": [c.chute for c in ranked(found)],
    }


def capacity_csv(found: Sequence[Curve], grains_s: Mapping[float, float]) -> str:
    """One row per chute and rate: each score's mean and CI."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    head = ["chute", "rate_t_h", "rate_grains_s", "replicates"]
    for m, *_ in CURVE_METRICS:
        head += [m, f"{m}_lo", f"{m}_hi"]
    w.writerow(head)
    for c in found:
        for k, r in enumerate(c.rungs["yield_loss"]):
            row: list[Any] = [c.chute, repr(r.rate), repr(grains_s.get(r.rate, math.nan))]
            row.append(r.replicates)
            for m, *_ in CURVE_METRICS:
                q = c.rungs[m][k]
                row += [repr(q.mean), repr(q.lo), repr(q.hi)]
            w.writerow(row)
    return buf.getvalue()


def capacity_table(result: CapacityResult) -> str:
    """The terminal's table: yield loss per rate and chute, then each capacity."""
    found = ranked(result.curves)
    if not found:
        return "no complete run: no capacity to give"
    cell = 26
    head = f"{'t/h':>10}{'grains/s':>10}  " + "".join(f"{c.chute:<{cell}}" for c in found)
    lines = ["yield loss (%) at each feed rate: replicate mean [95% CI]", head, "-" * len(head)]
    for k, r in enumerate(found[0].rungs["yield_loss"]):
        cells = []
        for c in found:
            q = c.rungs["yield_loss"][k] if k < len(c.rungs["yield_loss"]) else None
            text = "-" if q is None else f"{100 * q.mean:.3f} [{_pct(q.lo)}, {_pct(q.hi)}]"
            cells.append(f"{text:<{cell}}")
        g = result.grains_s.get(r.rate, math.nan)
        lines.append(f"{r.rate:>10.4g}{g:>10.0f}  " + "".join(cells))
    lines.append("")
    lines.append(f"capacity at {100 * result.target:g}% yield loss (highest first):")
    lines.extend(f"  {c.chute:<14}{c.capacity.text('t/h')}" for c in found)
    return "\n".join(lines)


def _pct(v: float) -> str:
    return "-" if not math.isfinite(v) else f"{100 * max(v, 0.0):.3f}"
