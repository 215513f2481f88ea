"""The capacity chart's title names the chute the ranking puts first: a chute whose
capacity is above every rate tried beats one whose capacity was found on the ladder."""

from __future__ import annotations

from analysis.capacity import Curve, capacity, ranked, rung
from sandbox.draw.capacity import capacity_figure, headline

RATES = (0.05, 0.1, 0.15, 0.2)


def curve(name: str, slope: float) -> Curve:
    """A chute whose yield loss is ``slope * rate`` at each rung (three replicates)."""
    rungs = {
        m: tuple(rung(r, [slope * r - 1e-4, slope * r, slope * r + 1e-4]) for r in RATES)
        for m in ("yield_loss", "collateral_index")
    }
    return Curve(name, rungs, capacity(rungs["yield_loss"], 0.01))


def test_a_capacity_above_the_ladder_is_named_the_highest() -> None:
    wide, narrow = curve("wide", 0.01), curve("narrow", 0.0782)  # 1% at 2 t/h; at 0.1278
    assert wide.capacity.rate is None and wide.capacity.censored == "above"
    assert narrow.capacity.rate is not None
    found = [narrow, wide]
    assert [c.chute for c in ranked(found)] == ["wide", "narrow"]
    title = capacity_figure(found, 0.01, "t/h").texts[0].get_text()
    assert "highest: wide, above the highest rate tried (> 0.2 t/h)" in title
    assert "narrow" not in title.splitlines()[0]


def test_two_chutes_above_the_ladder_share_the_title() -> None:
    found = [curve("a", 0.01), curve("b", 0.02), curve("c", 0.0782)]
    assert headline(found, "t/h") == "; highest: a and b, above the highest rate tried (> 0.2 t/h)"


def test_a_ladder_where_every_chute_is_below_names_no_winner() -> None:
    found = [curve("a", 1.0), curve("b", 2.0)]  # 1% reached at the lowest rate already
    assert all(c.capacity.censored == "below" for c in found)
    assert headline(found, "t/h") == ""
