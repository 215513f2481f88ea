"""``optimize.html``: a study for a person to read.

The answer first (the validated best design against the base, with its interval),
then the search: the objective over the trials with the best so far, the parameters'
importances (optuna's PED-ANOVA), the objective against each parameter, the Pareto front
where there are several objectives, the best design's chute drawn beside the base's,
and the line-scan images of both.
"""

from __future__ import annotations

import base64
import html
import math
import warnings
from pathlib import Path
from typing import Any

from matplotlib.figure import Figure

from ..store.folder import regular_file_inside, write_atomic
from . import study_file as sf
from .optimize_check import best_config
from .report import _CSS, _img, _png
from .study_trials import best_trials, feasible


def _objective_label(study: sf.Study, i: int = 0) -> tuple[str, float]:
    key, direction = study.objectives[i]
    scale = 100.0 if key in sf.FRACTIONS else 1.0
    unit = " (%)" if scale == 100.0 else ""
    return f"{key.replace('_', ' ')}{unit}, {direction}d", scale


def history_figure(study: sf.Study, trials: list[Any]) -> Figure:
    """The first objective of every trial, with its standard error, and the best so far.

    Parameters
    ----------
    study : Study
        The study (its objectives and their directions).
    trials : list of optuna.trial.FrozenTrial
        Every trial of the study, in order.

    Returns
    -------
    matplotlib.figure.Figure
        The objective against the trial number.
    """
    fig = Figure(figsize=(7.5, 3.6))
    ax = fig.add_subplot()
    label, scale = _objective_label(study)
    key, direction = study.objectives[0]
    done = sorted((t for t in trials if t.state.name == "COMPLETE"), key=lambda t: t.number)
    ok = [t for t in done if feasible(t)]
    bad = [t for t in done if not feasible(t)]
    styles = (dict(fmt="o", color="tab:blue", label="feasible"),
              dict(fmt="x", color="0.6", label="breaks a constraint"))  # fmt: skip
    for group, style in zip((ok, bad), styles, strict=True):
        if group:
            se = [scale * (t.user_attrs.get(f"{key}_se") or 0.0) for t in group]
            ax.errorbar([t.number for t in group], [scale * t.values[0] for t in group],
                        yerr=se, ms=4, lw=0.8, capsize=2, **style)  # type: ignore[arg-type]  # fmt: skip
    if ok:
        pick = min if direction == "minimize" else max
        best, xs, ys = None, [], []
        for t in ok:
            best = t.values[0] if best is None else pick(best, t.values[0])
            xs.append(t.number)
            ys.append(scale * best)
        ax.step(xs, ys, where="post", color="tab:red", lw=1.5, label="best so far")
    ax.set_xlabel("trial")
    ax.set_ylabel(label)
    ax.legend(fontsize=8)
    ax.set_title("Search history (error bars: standard error over the replicates)", fontsize=10)
    fig.tight_layout()
    return fig


def importance_figure(ostudy: Any, study: sf.Study) -> Figure | None:
    """optuna's parameter importances of the first objective, or None (too few trials)."""
    import optuna

    done = [t for t in ostudy.get_trials(deepcopy=False) if t.state.name == "COMPLETE"]
    if len(study.parameters) < 2 or len(done) < 4:
        return None
    sign = 1.0 if study.objectives[0][1] == "minimize" else -1.0
    try:
        with warnings.catch_warnings():  # it says that low targets are the good ones: so
            warnings.simplefilter("ignore", UserWarning)
            imp = optuna.importance.get_param_importances(
                ostudy,
                evaluator=optuna.importance.PedAnovaImportanceEvaluator(),
                target=lambda t: sign * t.values[0],
            )
    except (ValueError, RuntimeError):
        return None
    fig = Figure(figsize=(7.5, 0.5 + 0.45 * len(imp)))
    ax = fig.add_subplot()
    names = list(imp)[::-1]
    ax.barh(names, [imp[n] for n in names], color="tab:blue")
    ax.set_xlabel("importance (PED-ANOVA: how much it sets the best designs apart)")
    ax.set_title("Which parameters matter", fontsize=10)
    fig.tight_layout()
    return fig


def slice_figure(study: sf.Study, trials: list[Any]) -> Figure:
    """The first objective against each parameter, one panel each.

    Parameters
    ----------
    study : Study
        The study (its parameters and objectives).
    trials : list of optuna.trial.FrozenTrial
        Every trial of the study, in order.

    Returns
    -------
    matplotlib.figure.Figure
        A panel per parameter.
    """
    n = len(study.parameters)
    cols = min(n, 3)
    rows = math.ceil(n / cols)
    fig = Figure(figsize=(3.2 * cols, 2.8 * rows))
    label, scale = _objective_label(study)
    done = [t for t in trials if t.state.name == "COMPLETE"]
    for i, p in enumerate(study.parameters):
        ax = fig.add_subplot(rows, cols, i + 1)
        xs = [t.params[p.key] for t in done]
        ys = [scale * t.values[0] for t in done]
        colours = [t.number for t in done]
        if p.kind == "choice":
            index = {repr(c): k for k, c in enumerate(p.choices)}
            xs = [index[repr(x)] for x in xs]
            ax.set_xticks(range(len(p.choices)), [str(c) for c in p.choices])
        ax.scatter(xs, ys, c=colours, cmap="viridis", s=14)
        if p.log:
            from matplotlib.ticker import NullFormatter

            ax.set_xscale("log")
            ax.xaxis.set_minor_formatter(NullFormatter())  # the decades only: no overlap
        ax.set_xlabel(p.key, fontsize=8)
        if i % cols == 0:
            ax.set_ylabel(label, fontsize=8)
        ax.tick_params(labelsize=7)
    fig.suptitle("The objective against each parameter (colour: trial number)", fontsize=10)
    fig.tight_layout()
    return fig


def pareto_figure(study: sf.Study, trials: list[Any]) -> Figure | None:
    """The first two objectives of the feasible trials, the Pareto front joined."""
    if len(study.objectives) < 2:
        return None
    fig = Figure(figsize=(5.5, 4.2))
    ax = fig.add_subplot()
    (lx, sx), (ly, sy) = _objective_label(study, 0), _objective_label(study, 1)
    ok = [t for t in trials if feasible(t)]
    ax.scatter([sx * t.values[0] for t in ok], [sy * t.values[1] for t in ok], s=14, c="0.6",
               label="trials")  # fmt: skip
    front = sorted(best_trials(study, trials, len(ok)), key=lambda t: t.values[0])
    ax.plot([sx * t.values[0] for t in front], [sy * t.values[1] for t in front], "o-",
            color="tab:red", label="Pareto front")  # fmt: skip
    ax.set_xlabel(lx)
    ax.set_ylabel(ly)
    ax.legend(fontsize=8)
    ax.set_title("The trade-off between the objectives", fontsize=10)
    fig.tight_layout()
    return fig


def geometry_figure(study: sf.Study, settings: dict[str, Any]) -> Figure:
    """The base design's chute and the best design's, side by side at true aspect.

    Parameters
    ----------
    study : Study
        The study whose base configuration is drawn.
    settings : dict
        The best design's parameter values (study keys to values).

    Returns
    -------
    matplotlib.figure.Figure
        Two panels: the base chute and the best design's.
    """
    fig = Figure(figsize=(7.0, 4.6))
    chutes = []
    for title, s in (("base design", {}), ("best design", settings)):
        cfg = best_config(study, s)
        chutes.append((title, next(c for c in cfg.chutes if c.name == study.chute)))
    for i, (title, chute) in enumerate(chutes):
        ax = fig.add_subplot(1, 2, i + 1)
        left, right = chute.walls()
        for wall in (left, right):
            ax.plot(wall[:, 0], wall[:, 1], color="k", lw=1.4)
        ax.axhline(chute.exit_y, color="tab:red", lw=0.8, ls="--")
        ax.invert_yaxis()
        ax.set_aspect("equal")
        ax.set_title(title, fontsize=10)
        ax.set_xlabel("x across (m)")
        if i == 0:
            ax.set_ylabel("y down the chute (m)")
    fig.tight_layout()
    return fig


def _linescan(out_dir: Path, folder: str | None, chute: str, alt: str) -> str:
    if not folder:
        return f"<p class='note'>{html.escape(alt)}: no run to show.</p>"
    run = out_dir / folder
    try:
        png = regular_file_inside(out_dir, run / f"linescan_{chute}.png")
    except Exception:  # noqa: BLE001  # a link or a file outside: not shown
        png = None
    if png is None:
        return f"<p class='note'>{html.escape(alt)}: no line-scan image in its run folder.</p>"
    return _img(base64.b64encode(png.read_bytes()).decode(), alt)


def _table(rows: list[list[str]], head: list[str]) -> str:
    out = ["<table><tr>" + "".join(f"<th>{html.escape(h)}</th>" for h in head) + "</tr>"]
    out += ["<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in r) + "</tr>" for r in rows]
    return "".join(out) + "</table>"


def _g(v: Any, scale: float = 1.0) -> str:
    return f"{scale * v:.4g}" if isinstance(v, int | float) and math.isfinite(v) else "-"


def page(study: sf.Study, ostudy: Any, trials: list[Any], check: dict[str, Any] | None,
         words: str, out_dir: Path) -> str:  # fmt: skip
    """The whole page.

    Parameters
    ----------
    study : Study
        The study file.
    ostudy : optuna.study.Study
        The stored study (for the parameter importances).
    trials : list of optuna.trial.FrozenTrial
        Every trial of the study, in order.
    check : dict or None
        The validation of the best designs (``validation.json``), or None without one.
    words : str
        The answer in words, the page's headline.
    out_dir : pathlib.Path
        The study folder, for the images the page links.

    Returns
    -------
    str
        The HTML of ``optimize.html``.
    """
    esc = html.escape
    key = study.objectives[0][0]
    scale = 100.0 if key in sf.FRACTIONS else 1.0
    done = [t for t in trials if t.state.name == "COMPLETE"]
    failed = [t for t in trials if t.state.name == "FAIL"]
    parts = [
        "<!DOCTYPE html><html><head><meta charset='utf-8'>",
        f"<title>chute optimize: {esc(study.name)}</title><style>{_CSS}</style></head><body>",
        f"<h1>Design study: {esc(study.name)}</h1>",
        f"<p class='headline'><b>{esc(words)}</b></p>",
        f"<p class='note'>{len(trials)} trials ({len(done)} run, {len(failed)} refused or "
        f"failed), {study.replicates} replicates each on common seeds, sampler "
        f"{esc(study.sampler)}, chute {esc(study.chute)}. Objectives: "
        + esc(", ".join(f"{d} {k}" for k, d in study.objectives))
        + ". Constraints: "
        + esc("; ".join(f"{c.key} in [{c.min:g}, {c.max:g}]" for c in study.constraints) or "none")
        + ".</p>",
    ]
    rows = (check or {}).get("designs", [])
    if rows:
        parts.append("<h2>The best designs on fresh seeds, paired with the base</h2>")
        table = []
        for r in rows:
            for k, s in r.get("scores", {}).items():
                if k == "feed_rate_t_h":
                    continue  # the same for every design of a study at one feed: in the words
                sc = 100.0 if k in sf.FRACTIONS else 1.0
                table.append([str(r["trial"]), k, _g(s["base_mean"], sc), _g(s["design_mean"], sc),
                              _g(s["diff"], sc), f"{_g(s['ci_low'], sc)} to {_g(s['ci_high'], sc)}",
                              _g(r["winners_curse"].get(k), sc)])  # fmt: skip
        parts.append(_table(table, ["trial", "score", "base", "design", "difference",
                                    "95% CI", "search minus fresh"]))  # fmt: skip
        parts.append(
            "<p class='note'>Shares are in per cent (differences in percentage "
            "points). 'search minus fresh': the winner's curse, how much better the "
            "design looked on the search's seeds than on fresh ones.</p>"
        )
    parts.append("<h2>Search</h2>" + _img(_png(history_figure(study, trials)), "history"))
    imp = importance_figure(ostudy, study)
    if imp is not None:
        parts.append(_img(_png(imp), "parameter importances"))
    if done:
        parts.append(_img(_png(slice_figure(study, trials)), "objective against parameters"))
    pareto = pareto_figure(study, trials)
    if pareto is not None:
        parts.append("<h2>Pareto front</h2>" + _img(_png(pareto), "Pareto front"))
    best = best_trials(study, trials, 5)
    if best:
        parts.append("<h2>Best trials in the search</h2>")
        parts.append(_table([[str(t.number), _g(t.values[0], scale),
                              _g(t.user_attrs.get(f"{key}_se"), scale),
                              "; ".join(f"{k} = {v:.4g}" if isinstance(v, float) else f"{k} = {v}"
                                        for k, v in t.params.items())] for t in best],
                            ["trial", key, "se", "parameters"]))  # fmt: skip
        top = best[0]
        parts.append("<h2>The best design beside the base</h2>")
        parts.append(_img(_png(geometry_figure(study, study.settings_of(top.params))), "chutes"))
        base_run = (check or {}).get("base_folders", [None])[0] if check else None
        val = rows[0]["folders"][0] if rows and rows[0].get("folders") else None
        best_run = val or (top.user_attrs.get("folders") or [None])[0]
        parts.append("<div style='display:flex;gap:1em'><div style='flex:1'>")
        parts.append("<h3>Base design</h3>")
        parts.append(_linescan(out_dir, base_run, study.chute, "line scan, base design"))
        parts.append("</div><div style='flex:1'><h3>Best design</h3>")
        parts.append(_linescan(out_dir, best_run, study.chute, "line scan, best design"))
        parts.append("</div></div>")
    parts.append("</body></html>")
    return "\n".join(parts)


def write_page(study: sf.Study, ostudy: Any, trials: list[Any], check: dict[str, Any] | None,
               words: str, out_dir: Path) -> Path:  # fmt: skip
    """Write ``optimize.html`` into the study folder.

    Parameters
    ----------
    study : Study
        The study file.
    ostudy : optuna.study.Study
        The stored study (for the parameter importances).
    trials : list of optuna.trial.FrozenTrial
        Every trial of the study, in order.
    check : dict or None
        The validation of the best designs (``validation.json``), or None without one.
    words : str
        The answer in words, the page's headline.
    out_dir : pathlib.Path
        The study folder.

    Returns
    -------
    pathlib.Path
        ``optimize.html``, written atomically.
    """
    out = Path(out_dir) / "optimize.html"
    write_atomic(out, page(study, ostudy, trials, check, words, Path(out_dir)))
    return out


__all__ = ["geometry_figure", "history_figure", "page", "slice_figure", "write_page"]
