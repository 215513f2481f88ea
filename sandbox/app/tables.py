"""What the terminal shows: the tables of scores (``chute run``, ``chute score``) and of
the comparison with the continuum models (``chute compare``), their columns as wide as
the longest chute name needs."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from .scoring import SCORE_MEANINGS

__all__ = ["compare_table", "score_table"]


def _fmt(v: float, width: int = 9, prec: int = 4) -> str:
    return f"{v:{width}.{prec}f}" if math.isfinite(v) else f"{'-':>{width}}"


def score_table(scores: dict[str, dict[str, Any]], ranking: Sequence[str] | None = None) -> str:
    """A readable table of the scores, least collateral ejection first.

    Parameters
    ----------
    scores : dict
        Per chute, its scores as in ``summary.json`` (None for a chute not scored).
    ranking : sequence of str or None
        The chutes' order; None ranks them as the run does
        (:func:`sandbox.app.scoring.ranking`).

    Returns
    -------
    str
        The table, with a legend of what each column means.
    """
    from .scoring import ranking as rank_chutes

    names = list(ranking) if ranking is not None else rank_chutes(scores)
    has_d = any("d" in scores[n] for n in names)
    cols = [
        ("hits/def", "collateral_hits", 3),
        ("P(none)", "p_no_collateral", 3),
        ("loss %", "yield_loss", 3),
        ("removed %", "removal_efficiency", 1),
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
    w = max(12, *(len(n) + 2 for n in names)) if names else 12  # long names keep columns
    head = f"{'rank':>4}  {'chute':<{w}}{'fed g/s':>8}{'n':>6}" + "".join(
        f"{h:>{max(9, len(h) + 1)}}" for h, _, _ in cols
    )
    lines = [head, "-" * len(head)]
    head_of = {key: h for h, key, _ in cols}
    for i, n in enumerate(names, 1):
        sc = scores[n]
        vals = []
        for _, key, prec in cols:
            v = sc.get(key, float("nan"))
            percent = key in ("yield_loss", "removal_efficiency")
            vals.append(_fmt(100 * v if percent else v, max(9, len(head_of[key]) + 1), prec))
        rate = sc.get("feed_rate_grains_s", float("nan"))
        lines.append(f"{i:>4}  {n:<{w}}{_fmt(rate, 8, 0)}{sc['n']:>6d}" + "".join(vals))
    lines += [
        "Ranked by yield loss: good grains blown out with defects / good grains, for the "
        "configured [ejector]; fed g/s: the rate each chute is fed at, n: grains scored.",
        "removed %: defects whose own outline the footprint covers to the configured "
        "ejector.removal_threshold (the other side of the loss); "
        "hits/def: good grains hit per defect; P(none): defects with no collateral; index: "
        "hits / hits of a random feed (1 random, > 1 clustered).",
        "c: nearest-neighbour statistic (C.1) as in the thesis, biased up by the image edges; "
        "c_corr: edge-corrected (Donnelly), 0 random, < 0 clustered.",
        "ID: index of dispersion of the box counts (1 random, > 1 clustered); m, noise: "
        "box-count signal (C.5) and noise (C.6), which grow with density too.",
        f"What loss % costs: {SCORE_MEANINGS['yield_loss'][1]}.",
    ]
    if has_d:
        lines.append(
            "d (C.7) and d_ID (the same on ID, robust to density), A = first run: "
            "negative means the first run's feed is the more uniform."
        )
    return "\n".join(lines)


def compare_table(out: dict[str, Any]) -> str:
    """The terminal's view of ``compare.json``: per chute, L1/grains at a few times for
    each model and reference.

    Parameters
    ----------
    out : dict
        The content of ``compare.json``.

    Returns
    -------
    str
        The table, one line a row.
    """
    cols = ["particles", "classes", "thesis", "constant", "others", "free"]
    from ..compare.rules import COLLISION_RULES

    rules = {r.get("models", {}).get("particles", {}).get("collisions") for r in out.values()}
    rule = "".join(sorted({COLLISION_RULES[k].label for k in rules if k in COLLISION_RULES}))
    lines = ["L1 distance / grains (lower is better): the kinetic equation solved with "
             f"particles{rule} (the default model) and on velocity classes, the thesis model, "
             "constant density, the other batches' mean, free flight of the batch's grains; "
             "corr: the default model's pattern"]  # fmt: skip
    w = max(10, *(len(n) + 2 for n in out)) if out else 10  # long names keep the columns
    head = f"{'chute':<{w}}{'tau s':>7}" + "".join(f"{c:>10}" for c in cols) + f"{'corr':>7}"
    lines += [head, "-" * len(head)]
    for name, r in out.items():
        if "skipped" in r:
            lines.append(f"{name:<{w}}  skipped: {r['skipped']}")
            continue
        thesis = r["models"]["thesis"].get("l1")
        classes = r["models"]["kinetic"]["l1"]
        n = len(r["times"])
        for k in sorted({n // 3, (2 * n) // 3, n - 1}):
            vals = [r["l1"][k], classes[k],
                    thesis[k] if thesis and k < len(thesis) else math.nan,
                    r["l1_baseline"][k], r["l1_ensemble"][k], r["l1_ballistic"][k]]  # fmt: skip
            corr = r["models"][r["default_model"]]["correlation"][k]
            cells = "".join(f"{v:>10.3f}" if math.isfinite(v) else f"{'-':>10}" for v in vals)
            lines.append(f"{name:<{w}}{r['times'][k]:>7.2f}{cells}{corr:>7.2f}")
    return "\n".join(lines)
