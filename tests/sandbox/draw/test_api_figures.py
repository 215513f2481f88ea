"""The API's figures on the user's own Axes: a legend where lines are drawn per chute,
the yield loss in percent as the command line's figure has it, tick labels that do
not run into each other on a small Axes, and one line for a chute or score that is not
there."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.figure import Figure

import sandbox

SMALL = {
    "feed": {"batches": 4},
    "score": {"frames": 4, "box_m": 0.005},
    "chutes": [
        {"kind": "straight", "width_m": 0.05, "length_m": 0.3},
        {"kind": "straight", "name": "wide", "width_m": 0.08, "length_m": 0.3},
    ],
}


@pytest.fixture(scope="module")
def result() -> sandbox.RunResult:
    return sandbox.simulate(sandbox.configure(SMALL))


def test_draw_dispersion_on_the_users_axes_has_a_legend_of_the_chutes(result) -> None:  # type: ignore[no-untyped-def]
    ax = Figure().subplots()
    sandbox.draw_dispersion(result, ax=ax)
    legend = ax.get_legend()
    assert legend is not None
    assert [t.get_text() for t in legend.get_texts()] == ["straight", "wide"]


def test_draw_scores_shows_the_yield_loss_in_percent(result) -> None:  # type: ignore[no-untyped-def]
    ax = sandbox.draw_scores(result, ax=Figure().subplots())
    assert ax.get_ylabel() == "yield loss (%)"
    heights = [b.get_height() for b in ax.patches]
    want = [100 * result.scores[n]["yield_loss"] for n in ("straight", "wide")]
    np.testing.assert_allclose(heights, want, rtol=1e-12)


def test_draw_linescan_on_a_small_axes_keeps_its_tick_labels_apart(result) -> None:  # type: ignore[no-untyped-def]
    fig = Figure(figsize=(2.5, 2.5), dpi=100)
    ax = sandbox.draw_linescan(result, "wide", ax=fig.subplots())
    fig.canvas.draw()
    boxes = [t.get_window_extent() for t in ax.get_xticklabels() if t.get_text()]
    assert len(boxes) >= 2
    for a, b in zip(boxes, boxes[1:], strict=False):
        assert a.x1 <= b.x0, [t.get_text() for t in ax.get_xticklabels()]


def test_a_chute_or_score_that_is_not_there_is_one_line(result) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(ValueError, match="chute = 'nope' is not allowed"):
        sandbox.draw_linescan(result, "nope")
    with pytest.raises(ValueError, match="key = 'nope' is not allowed"):
        sandbox.draw_scores(result, "nope")
