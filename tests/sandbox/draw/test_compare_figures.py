"""``compare_<chute>.png`` names the particle model's collision rule, and calls it the
default only when it is (``sandbox.draw.compare``)."""

from __future__ import annotations

from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

from sandbox.draw.compare import models_figure


def result(rule: str) -> Any:
    """A comparison of three frames and two batches, enough to draw."""
    curve = {"l1": [0.1, 0.2, 0.3], "l1_se": [0.01, 0.01, 0.01], "correlation": [0.9, 0.8, 0.7]}
    refs = ("baseline", "ensemble", "ballistic")
    d = {"times": [0.04, 0.06, 0.08], "batches": 2,
         "models": {"particles": curve, "kinetic": curve, "thesis": curve},
         **{f"l1_{k}": curve["l1"] for k in refs},
         **{f"l1_{k}_se": curve["l1_se"] for k in refs}}  # fmt: skip
    image = np.ones((3, 4))
    return SimpleNamespace(as_dict=lambda: d, kinetic=SimpleNamespace(example=(image,) * 3),
                           collisions=rule)  # fmt: skip


def labels(fig: Any) -> list[str]:
    """The image titles and both legends' entries."""
    axes = fig.axes
    out = [a.get_title() for a in axes[:3]]
    for a in axes[3:5]:
        out += [t.get_text() for t in a.get_legend().get_texts()]
    return out


def test_the_default_rule_is_called_the_default() -> None:
    got = labels(models_figure("straight", result("batch")))
    assert got.count("particle model (the default)") == 3, got


@pytest.mark.parametrize(
    ("rule", "words"),
    [("depth", "own depths"), ("disks", "hard disks"), ("forecast", "8 hard-disk gases")],
)
def test_another_rule_is_named_and_not_called_the_default(rule: str, words: str) -> None:
    got = labels(models_figure("straight", result(rule)))
    assert got.count(f"particle model ({words})") == 3, got
    assert not any("default" in s for s in got), got
