"""The depth-blind start (``sandbox.compare.kinetic.depth_blind_start``, theory §9.10): each
grain keeps its place and speed across the chute, the depths and down-chute speeds are
dealt out again among the grains, in pairs, with no two grains closer than a diameter."""

from __future__ import annotations

import numpy as np
import pytest

from sandbox.compare.kinetic import depth_blind_start

D = 1e-3


def row(n: int = 60, seed: int = 3) -> dict[str, np.ndarray]:
    """A batch as it is at tau0: a row across the chute 1.5 d apart, spread in depth by
    about a diameter, each grain with its own speeds."""
    rng = np.random.default_rng(seed)
    return {"x": np.arange(n) * 1.5 * D, "y": rng.normal(0.0, D, n),
            "vx": rng.normal(0.0, 0.03, n), "vy": rng.normal(0.39, 0.03, n)}  # fmt: skip


def min_distance(g: dict[str, np.ndarray]) -> float:
    r = np.c_[g["x"], g["y"]]
    d = np.hypot(*(r[:, None, :] - r[None, :, :]).transpose(2, 0, 1))
    return float(d[np.triu_indices(len(r), 1)].min())


def test_the_depths_are_dealt_again_in_pairs_and_the_rest_is_kept() -> None:
    g = row()
    out = depth_blind_start(g, D, batch=7, member=0)
    np.testing.assert_array_equal(out["x"], g["x"])
    np.testing.assert_array_equal(out["vx"], g["vx"])
    # (y, vy) travel together: the new pairs are the old pairs, in another order
    old = sorted(zip(g["y"], g["vy"], strict=True))
    new = sorted(zip(out["y"], out["vy"], strict=True))
    assert new == old
    moved = np.count_nonzero(out["y"] != g["y"])
    assert moved >= 50, moved  # a random dealing of 60 leaves about one in place
    assert min_distance(out) >= D


def test_a_grain_dealt_too_close_to_another_is_dealt_again() -> None:
    # grains 0.7 d apart across the chute, at depths 0 and 4 d by turns: a dealing is
    # apart only if it keeps the turns, one in 126 for ten grains
    n = 10
    y = np.where(np.arange(n) % 2, 4.0 * D, 0.0) + np.arange(n) * 0.01 * D
    g = {"x": np.arange(n) * 0.7 * D, "y": y, "vx": np.zeros(n), "vy": np.arange(n, dtype=float)}
    assert min_distance(g) >= D
    for member in range(20):
        out = depth_blind_start(g, D, batch=1, member=member)
        assert min_distance(out) >= D
        deep = out["y"] > D
        assert np.array_equal(deep, np.arange(n) % 2 == 1) or np.array_equal(
            deep, np.arange(n) % 2 == 0
        )


def test_the_same_batch_and_member_give_the_same_start_and_other_members_others() -> None:
    g = row()
    a = depth_blind_start(g, D, batch=7, member=3)
    b = depth_blind_start(g, D, batch=7, member=3)
    c = depth_blind_start(g, D, batch=7, member=4)
    d = depth_blind_start(g, D, batch=8, member=3)
    np.testing.assert_array_equal(a["y"], b["y"])
    assert not np.array_equal(a["y"], c["y"]) and not np.array_equal(a["y"], d["y"])


def test_a_batch_with_no_dealing_that_keeps_its_grains_apart_is_refused() -> None:
    # two grains half a diameter apart across the chute and half a diameter in depth:
    # either dealing leaves them within a diameter
    g = {"x": np.array([0.0, 0.5 * D]), "y": np.array([0.0, 0.5 * D]),
         "vx": np.zeros(2), "vy": np.zeros(2)}  # fmt: skip
    with pytest.raises(ValueError, match="no dealing of its 2 depths"):
        depth_blind_start(g, D, batch=5, member=0)
