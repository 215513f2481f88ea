"""``chute report``: one self-contained HTML page about a sweep (or one run), with its
numbers (:mod:`sandbox.app.report_data`) in ``report.json`` beside it; the images are
inline, so the page stands alone."""

from __future__ import annotations

import base64
import html
import io
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from ..errors import ResultsError
from ..store.folder import regular_file_inside, write_atomic
from .report_data import (
    IGNORED_KEYS,
    LADDER_KEYS,
    METRIC_RANGE,
    METRICS,
    Group,
    mean_ci,
    pair_words,
    report_numbers,
    setting_text,
)
from .scoring import SCORE_MEANINGS


def _png(fig: Figure) -> str:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    return base64.b64encode(buf.getvalue()).decode()


def _img(b64: str, alt: str) -> str:
    src = f"data:image/png;base64,{b64}"
    return f'<img alt="{html.escape(alt)}" style="max-width:100%" src="{src}">'


def _replicated(groups: list[Group]) -> bool:
    """Whether any group has the two replicates a confidence interval needs."""
    return any(len(g.records) >= 2 for g in groups)


def _what(groups: list[Group]) -> str:
    """What the points and bars of a chart are, for its title."""
    return "replicate means, 95% CI" if _replicated(groups) else "one run each, so no CI"


def _bars(m: np.ndarray, lo: np.ndarray, hi: np.ndarray, floor: float | None) -> np.ndarray:
    """Error-bar lengths (2, n) of intervals ``[lo, hi]`` about ``m``, the lower end
    raised to ``floor`` for a quantity that cannot go below it; 0 where unknown."""
    if floor is not None:
        lo = np.maximum(lo, floor)
    return np.nan_to_num(np.vstack([m - lo, hi - m]))


def _sane_limits(ax: Any, means: list[float], floor: float | None, ceiling: float | None) -> bool:
    """Fit the y axis to the means with room around them, not to intervals that a few
    replicates make wide (a 3-replicate t interval is 2.5 standard deviations either
    side); True if some interval runs past the axes and is cut."""
    v = np.array([x for x in means if math.isfinite(x)])
    if v.size == 0:
        return False
    span = max(float(v.max() - v.min()), 0.1 * max(abs(float(v.max())), 1e-12), 1e-12)
    lo, hi = float(v.min()) - 0.6 * span, float(v.max()) + 0.6 * span
    if floor is not None:
        lo = max(lo, floor)
    if ceiling is not None:
        hi = min(hi, ceiling)
    old = ax.get_ylim()
    ax.set_ylim(lo, hi)
    return bool(old[0] < lo - 1e-12 * span or old[1] > hi + 1e-12 * span)


def yield_figure(groups: list[Group]) -> Figure:
    """Yield loss per setting (groups of bars) and chute (colours): replicate means, 95% CI."""
    settings = list(dict.fromkeys(g.setting for g in groups))
    chutes = list(dict.fromkeys(g.chute for g in groups))
    width = 0.8 / len(chutes)
    fig = Figure(figsize=(max(5.5, 0.35 * len(groups) + 3), 3.9))
    ax = fig.add_subplot()
    for k, chute in enumerate(chutes):
        xs, means, errs = [], [], []
        for i, s in enumerate(settings):
            g = next((g for g in groups if g.setting == s and g.chute == chute), None)
            if g is None:
                continue
            m, lo, hi = mean_ci(g.values("yield_loss"))
            xs.append(i - 0.4 + (k + 0.5) * width)
            means.append(100 * m)
            errs.append([100 * m, 100 * lo, 100 * hi])
        e = np.array(errs, dtype=float).reshape(-1, 3).T
        err = _bars(e[0], e[1], e[2], 0.0) if _replicated(groups) else None
        ax.bar(xs, means, width * 0.95, yerr=err, capsize=3, label=chute)
    ax.set_xticks(range(len(settings)), [setting_text(s) for s in settings], fontsize=8)
    ax.set_ylabel("yield loss (%)")
    ax.set_title(f"collateral ejection: {_what(groups)} (lower is better)", fontsize=9)
    ax.legend(fontsize=8, ncols=min(4, len(chutes)))
    ax.margins(y=0.15)
    fig.tight_layout()
    return fig


def parameter_figures(groups: list[Group], keys: list[str]) -> list[tuple[str, Figure]]:
    """Scores against each numeric swept key, one line per chute and other setting."""
    out = []
    for key in keys:
        if key in IGNORED_KEYS:
            continue
        try:
            xs = {float(dict(g.setting)[key]) for g in groups if key in dict(g.setting)}
        except ValueError:
            continue
        if len(xs) < 2:
            continue
        fig = Figure(figsize=(9.5, 3.8))
        axes = fig.subplots(1, 2)
        lines: dict[tuple[Any, ...], list[tuple[float, Group]]] = {}
        for g in groups:
            s = dict(g.setting)
            rest = tuple((k, v) for k, v in g.setting if k != key)
            lines.setdefault((g.chute, rest), []).append((float(s[key]), g))
        span = (max(xs) - min(xs)) or 1.0
        for n_line, ((chute, rest), pts) in enumerate(lines.items()):
            pts.sort(key=lambda p: p[0])
            dodge = 0.008 * span * (n_line - 0.5 * (len(lines) - 1))  # error bars apart
            name = chute + (f" ({setting_text(rest)})" if rest else "")
            for ax, metric, scale in ((axes[0], "yield_loss", 100.0), (axes[1], "c_donnelly", 1)):
                st = np.array([mean_ci(g.values(metric)) for _, g in pts], dtype=float) * scale
                floor = 0.0 if metric == "yield_loss" else None
                e = _bars(st[:, 0], st[:, 1], st[:, 2], floor) if _replicated(groups) else None
                x = [p[0] + dodge for p in pts]
                ax.errorbar(x, st[:, 0], yerr=e, marker="o", capsize=3, label=name)
        axes[0].set_ylabel("yield loss (%)")
        axes[1].set_ylabel("edge-corrected c (0 random, < 0 clustered)")
        axes[1].axhline(0, color="k", lw=0.8)
        for ax in axes:
            ax.set_xlabel(key)
        axes[0].legend(fontsize=7)
        axes[0].set_ylim(bottom=0.0)
        fig.suptitle(f"scores against {key} ({_what(groups)})", fontsize=9)
        fig.tight_layout()
        out.append((key, fig))
    return out


LADDER_RANGE = {"dispersion": (0.0, None), "morisita": (0.0, None), "morisita_std": (-1.0, 1.0)}
"""The values each count statistic can take: the index of dispersion and Morisita's index
are never negative, the standardised Morisita index lies in [-1, 1]."""


def ladder_figures(
    groups: list[Group], lad: dict[tuple[Any, str], list[dict[str, Any]]]
) -> list[tuple[str, Figure]]:
    """One figure per setting: the count statistics of ``LADDER_KEYS`` against box size,
    a line per chute with the replicates' 95% CI (cut to what the statistic can take,
    and at the axes, which fit the means)."""
    out = []
    for s in dict.fromkeys(g.setting for g in groups):
        fig = Figure(figsize=(12.5, 3.8))
        axes = fig.subplots(1, len(LADDER_KEYS))
        gs = [g for g in groups if g.setting == s]
        means: dict[str, list[float]] = {key: [] for key, *_ in LADDER_KEYS}
        for n_line, g in enumerate(gs):
            rungs = lad[(g.setting, g.chute)]
            dodge = 1.0 + 0.015 * (n_line - 0.5 * (len(gs) - 1))  # error bars apart (log axis)
            b = 1e3 * np.array([r["box_m"] for r in rungs]) * dodge
            for ax, (key, *_) in zip(axes, LADDER_KEYS, strict=True):
                st = np.array([[r[key][k] for k in ("mean", "lo", "hi")] for r in rungs], float)
                floor, ceiling = LADDER_RANGE[key]
                hi = st[:, 2] if ceiling is None else np.minimum(st[:, 2], ceiling)
                e = _bars(st[:, 0], st[:, 1], hi, floor) if _replicated(gs) else None
                ax.errorbar(b, st[:, 0], yerr=e, marker="o", ms=3, capsize=2, label=g.chute)
                means[key].extend(st[:, 0].tolist())
        ticks = sorted({1e3 * r["box_m"] for g in gs for r in lad[(g.setting, g.chute)]})
        cut = False
        for ax, (key, title, random_value) in zip(axes, LADDER_KEYS, strict=True):
            ax.axhline(random_value, color="k", lw=0.8, ls="--")
            ax.set_xscale("log")
            ax.set_xticks(ticks, [f"{t:g}" for t in ticks])
            ax.minorticks_off()
            ax.set_xlabel("box size (mm)")
            ax.set_ylabel(title)
            cut |= _sane_limits(ax, [*means[key], random_value], *LADDER_RANGE[key])
        axes[0].legend(fontsize=7)
        note = "; intervals cut at the axes" if cut else ""
        fig.suptitle(
            f"{setting_text(s)}: box counts against box size ({_what(gs)}{note}); "
            "1 random, > 1 clustered",
            fontsize=9,
        )
        fig.tight_layout()
        out.append((setting_text(s), fig))
    return out


def _fmt(v: float, scale: float = 1.0) -> str:
    return "–" if not math.isfinite(v) else f"{v * scale:.4g}"


def build(folder: Path) -> tuple[str, dict[str, Any]]:
    """The report's HTML and its numbers."""
    info, groups, numbers, lad = report_numbers(folder)
    found = numbers["capacity"].pop("curves") if "capacity" in numbers else None
    return _html(folder, info, groups, numbers, lad, found), numbers


def _capacity_html(n: dict[str, Any], found: list[Any]) -> str:
    """The capacity chart and table: the answer to 'how much can each chute take'."""
    from ..draw.capacity import capacity_figure

    esc = html.escape
    unit, target = n["unit"], n["target_loss"]
    chart = capacity_figure(found, target, unit)
    parts = [
        "<h2>Capacity</h2>",
        f"<p>The throughput each chute takes before its yield loss reaches "
        f"<b>{100 * target:g}%</b>, interpolated between the feed rates tried, with its 95% "
        "CI (the rates at which the target lies inside the replicates' confidence band). "
        "Highest first.</p><table>",
        _row(["chute", f"capacity ({esc(unit)})", "95% CI"], head=True, left=1),
    ]
    for name in n["order"]:
        c = n["chutes"][name]["capacity"]
        if c["capacity"] is None:
            side = "above" if c["censored"] == "above" else "below"
            cells = [esc(name), f"{side} the rates tried", ""]
        else:
            lo, hi = c["ci"]
            low = _fmt(lo) if lo is not None else f"&lt; {_fmt(c['ladder'][0])}"
            high = _fmt(hi) if hi is not None else f"&gt; {_fmt(c['ladder'][1])}"
            cells = [esc(name), _fmt(c["capacity"]), f"{low} to {high}" if c["has_ci"] else "–"]
        parts.append(_row(cells, left=1))
    parts.append("</table>")
    parts.append(_img(_png(chart), "capacity: yield loss and collateral index against throughput"))
    head = [f"rate ({esc(unit)})", "grains/s"] + [
        f"{esc(name)}: yield loss (%)" for name in n["order"]
    ]
    parts += ["<table>", _row(head, head=True)]
    by_name = {c.chute: c for c in found}
    for k, rate in enumerate(n["rates"]):
        cells = [_fmt(rate), _fmt(n["rates_grains_s"][k]) if k < len(n["rates_grains_s"]) else "–"]
        for name in n["order"]:
            r = next((r for r in by_name[name].rungs["yield_loss"] if r.rate == rate), None)
            if r is None:
                cells.append("–")
                continue
            ci = f"<br><small>[{_fmt(max(r.lo, 0.0), 100)}, {_fmt(r.hi, 100)}]</small>"
            cells.append(_fmt(r.mean, 100) + (ci if math.isfinite(r.lo) else ""))
        parts.append(_row(cells))
    parts.append("</table><p class='note'>Replicate means; brackets: 95% CI.</p>")
    return "\n".join(parts)


_CSS = """
body{font-family:system-ui,sans-serif;margin:2em auto;max-width:72em;padding:0 1em;color:#222}
table{border-collapse:collapse;margin:1em 0;font-size:90%;display:block;overflow-x:auto}
code{overflow-wrap:anywhere}
th,td{border:1px solid #ccc;padding:.25em .6em;text-align:right}
th{background:#f2f2f2} td.l,th.l{text-align:left}
.row{display:grid;grid-template-columns:repeat(auto-fill,minmax(min(100%,30em),1fr));gap:1em}
.row figure{margin:0;min-width:0} img{max-width:100%;height:auto}
figcaption{font-size:85%;color:#555} .note{color:#555;font-size:90%}
"""


def _within(key: str, lo: float, hi: float) -> tuple[float, float]:
    """An interval cut to the values metric ``key`` can take (``METRIC_RANGE``)."""
    floor, ceiling = METRIC_RANGE.get(key, (None, None))
    if floor is not None and math.isfinite(lo):
        lo = max(lo, floor)
    if ceiling is not None and math.isfinite(hi):
        hi = min(hi, ceiling)
    return lo, hi


def _runs_text(runs: int, incomplete: int) -> str:
    """ "1 run, all complete", "6 runs, 1 not complete and left out"."""
    text = f"{runs} run" + "s" * (runs != 1)
    if not incomplete:
        return text + (", complete" if runs == 1 else ", all complete")
    return text + f", {incomplete} not complete and left out"


def _row(cells: list[str], head: bool = False, left: int = 0) -> str:
    """A table row of already-escaped cells; the first ``left`` are left-aligned."""
    tag = "th" if head else "td"
    out = [
        f"<{tag} class='l'>{c}</{tag}>" if i < left else f"<{tag}>{c}</{tag}>"
        for i, c in enumerate(cells)
    ]
    return "<tr>" + "".join(out) + "</tr>"


def _meanings_html() -> str:
    """What each score means and its scale (:data:`sandbox.app.scoring.SCORE_MEANINGS`)."""
    esc = html.escape
    rows = "".join(
        f"<tr><td>{esc(name)}</td><td>{esc(meaning)}</td><td>{esc(scale)}</td></tr>"
        for name, meaning, scale in SCORE_MEANINGS.values()
    )
    return (
        "<h2>What the numbers mean</h2><table><tr><th>score</th><th>meaning</th>"
        f"<th>scale</th></tr>{rows}</table>"
    )


def _ranking_html(n: dict[str, Any]) -> str:
    esc = html.escape
    parts = [
        "<h2>Ranking</h2><p>Chutes ranked by the yield lost to collateral ejection, "
        "the figure a sorter engineer acts on.</p><ul>"
    ]
    for block in n["ranking"]:
        order = " &lt; ".join(esc(c) for c in block["order"])
        where = esc(setting_text(tuple(block["setting"].items())))
        rates = ", ".join(
            f"{esc(c)} {v:.4g}" for c, v in block.get("feed_rate_grains_s", {}).items()
            if math.isfinite(v)
        )  # fmt: skip
        fed = f" (fed grains/s: {rates})" if rates else ""
        flag = " <b>Fed at different rates: not a like-for-like ranking.</b>" * bool(
            block.get("throughput_differs")
        )
        parts.append(f"<li><b>{where}</b>: {order}{fed}{flag}<ul>")
        parts.extend(f"<li>{esc(c['text'])}</li>" for c in block["comparisons"])
        parts.append("</ul></li>")
    parts.append("</ul>")
    return "\n".join(parts)


def _scores_html(groups: list[Group], n: dict[str, Any]) -> str:
    esc = html.escape
    head = ["setting", "chute", "replicates"]
    for _, title, meaning, _, unit in METRICS:
        text = esc(title) + (f" ({unit})" if unit else "")
        head.append(f"<span title='{esc(meaning)}'>{text}</span>")
    parts = ["<h2>Scores</h2><table>", _row(head, head=True, left=2)]
    for g, entry in zip(groups, n["groups"], strict=True):
        cells = [esc(setting_text(g.setting)), esc(g.chute), str(entry["replicates"])]
        for key, _, _, scale, _ in METRICS:
            m = entry["metrics"][key]
            lo, hi = _within(key, *m["ci"])
            ci = f"<br><small>[{_fmt(lo, scale)}, {_fmt(hi, scale)}]</small>"
            cells.append(_fmt(m["mean"], scale) + (ci if math.isfinite(lo) else ""))
        parts.append(_row(cells, left=2))
    what = "Replicate means; brackets: 95% CI." if _replicated(groups) else "One run each."
    parts.append(f"</table><p class='note'>{what} Hover a column title for its meaning.</p>")
    return "\n".join(parts)


def pairs_html(n: dict[str, Any]) -> str:
    """The report's section on the discriminant between every pair of chutes."""
    esc = html.escape
    if not n["pairs"]:
        return ""
    parts = [
        "<h2>Discriminant between chutes</h2><p>d<sub>ID</sub> = (ID<sub>A</sub> - "
        "ID<sub>B</sub>) / (noise<sub>A</sub> + noise<sub>B</sub>) on the index of "
        "dispersion of the box counts, mean over replicates: d<sub>ID</sub> &lt; 0 means A "
        "is the more uniform; |d<sub>ID</sub>| below about 1 is within the noise. The words "
        "follow d<sub>ID</sub>, which does not grow with the density of the feed. The "
        "thesis's d (C.7), on the standard deviation m of the counts, is shown beside it: m "
        "grows with density, so between feeds of different throughput d can have the "
        "other sign.</p><table>",
        _row(
            [
                "setting",
                "A",
                "B",
                "d<sub>ID</sub>",
                "in words",
                "d (thesis C.7)",
                "noise (grains per box)",
            ],
            head=True,
            left=3,
        ),  # fmt: skip
    ]
    for p in n["pairs"]:
        d_id = p["d_id"][0]
        cells = [esc(setting_text(tuple(p["setting"].items()))), esc(p["a"]), esc(p["b"])]
        cells += [_fmt(d_id), pair_words(d_id), _fmt(p["d"][0]), _fmt(p["noise"])]
        parts.append(_row(cells, left=3))
    parts.append("</table>")
    return "\n".join(parts)


def _linescans_html(groups: list[Group], limit: int = 12) -> str:
    esc = html.escape
    parts = [
        "<h2>Line-scan images</h2><p>First replicate of each setting: position across the "
        "exit against exit time, as the camera sees the feed.</p>"
    ]
    for k, s in enumerate(dict.fromkeys(g.setting for g in groups)):
        if k == limit:
            parts.append(f"<p class='note'>(settings after the first {limit} left out)</p>")
            break
        parts.append(f"<h3>{esc(setting_text(s))}</h3><div class='row'>")
        for g in (g for g in groups if g.setting == s):
            r = min(g.records, key=lambda r: r.replicate)
            png = regular_file_inside(r.run_dir, r.run_dir / f"linescan_{g.chute}.png")
            if png is not None:
                b64 = base64.b64encode(png.read_bytes()).decode()
                caption = f"<figcaption>{esc(g.chute)}</figcaption>"
                parts.append(f"<figure>{_img(b64, png.name)}{caption}</figure>")
        parts.append("</div>")
    return "\n".join(parts)


def _html(
    folder: Path,
    info: dict[str, Any],
    groups: list[Group],
    n: dict[str, Any],
    lad: dict[tuple[Any, str], list[dict[str, Any]]],
    found: list[Any] | None = None,
) -> str:
    esc = html.escape
    missing = ", ".join(f"{i['run']} ({i['status']})" for i in info["incomplete"])
    parts = [
        "<!DOCTYPE html><html><head><meta charset='utf-8'>",
        f"<title>chute report: {esc(info['name'])}</title><style>{_CSS}</style></head><body>",
        f"<h1>Chute report: {esc(info['name'])}</h1>",
        f"<p class='note'>{esc(info['kind'])} folder <code>{esc(str(folder))}</code>: "
        + _runs_text(info["runs"], len(info["incomplete"]))
        + (f": {esc(missing)}" if missing else "")
        + (
            ". Means are over seed replicates; 95% confidence intervals are Student-t over "
            "the replicates (none with one replicate).</p>"
            if _replicated(groups)
            else ". One run of each setting, so no confidence intervals: add seed "
            "replicates to the sweep for them.</p>"
        ),
        f"<p class='headline'><b>{esc(n['headline'])}</b></p>" if n.get("headline") else "",
        "<p class='note'>Equal throughput: "
        + esc("; ".join(info.get("equal_throughput", [])) or "not recorded")
        + ".</p>",
        _capacity_html(n["capacity"], found) if found else "",
        _ranking_html(n),
        _meanings_html(),
        _scores_html(groups, n),
        "<h2>Collateral ejection</h2>" + _img(_png(yield_figure(groups)), "yield loss"),
        pairs_html(n),
    ]
    figs = parameter_figures(groups, info["keys"])
    if figs:
        parts.append("<h2>Scores against the swept parameters</h2>")
        parts.extend(_img(_png(fig), f"scores against {key}") for key, fig in figs)
    parts.append(
        "<h2>Box counts against box size</h2><p class='note'>The index of dispersion and "
        "Morisita's index are 1 for a random feed at every box size; a rise with box size "
        "shows clusters of about that size, and values below 1 at grain-sized boxes come "
        "from grains not overlapping.</p>"
    )
    parts.extend(
        _img(_png(fig), f"box counts, {name}") for name, fig in ladder_figures(groups, lad)
    )
    parts.append(_linescans_html(groups))
    parts.append("</body></html>")
    return "\n".join(parts)


def write_report(folder: Path, out: Path | None = None) -> Path:
    """Write the HTML report (default ``folder/report.html``) and ``report.json`` beside it."""
    folder = Path(folder)
    if not folder.is_dir():
        raise ResultsError(f"{folder} is not a folder")
    page, numbers = build(folder)
    out = Path(out) if out is not None else folder / "report.html"
    if out.suffix.lower() not in (".html", ".htm"):
        raise ResultsError(f"--out {out}: the report is HTML; give a file name ending in .html")
    write_atomic(out, page)
    write_atomic(out.with_suffix(".json"), json.dumps(numbers, indent=2, default=float))
    return out
