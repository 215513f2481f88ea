"""What tests of every package share, with numpy alone: the repository's folders, and
exact free flight between walls (the sandbox's own helpers: ``tests/sandbox/helpers.py``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
"""The repository's root."""
EXAMPLES = ROOT / "examples"


def exact_flight(
    x: np.ndarray, u: np.ndarray, t_end: float, width: float, e_w: float
) -> tuple[np.ndarray, np.ndarray]:
    """Points on ``[0, width]`` moved exactly, event by event, for ``t_end``: at a wall
    ``u -> -e_w u``, the remaining time at the new speed. Their places and speeds."""
    pos, vel, t_left = x.copy(), u.copy(), np.full(x.size, t_end)
    for _ in range(200):
        hit_time = np.where(
            vel > 0, (width - pos) / np.where(vel > 0, vel, 1), -pos / np.where(vel < 0, vel, -1)
        )
        hits = hit_time < t_left
        if not hits.any():
            return pos + vel * t_left, vel
        pos = np.where(hits, np.where(vel > 0, width, 0.0), pos + vel * t_left)
        t_left = np.where(hits, t_left - hit_time, 0.0)
        vel = np.where(hits, -e_w * vel, vel)
    raise AssertionError("more than 200 wall strikes: the exact flight did not finish")
