"""No tunnelling: not one grain escapes through any wall, in every geometry, at the
default step, over more than 10^5 grain passages (a long run: pytest -m slow --run-slow)."""

from __future__ import annotations

import pytest

from sandbox import config as cfgmod
from sandbox.model.pool import simulate_all

GEOMETRIES = [
    {"kind": "straight"},
    {"kind": "widening"},
    {"kind": "tapered"},
    {"kind": "bent"},
    {"kind": "channelled", "channels": 10},
    {
        "kind": "polyline",
        "left": [[0.0, 0.0], [0.02, 0.4], [0.0, 1.0]],
        "right": [[0.3, 0.0], [0.26, 0.5], [0.3, 1.0]],
    },
]


@pytest.mark.slow
def test_no_grain_escapes_in_any_geometry_over_1e5_passages() -> None:
    cfg = cfgmod.from_dict(
        {
            "name": "tunnel",
            "snapshot_times_s": [],
            "trajectory_interval_s": 0.0,
            "physics": {"t_max_s": 2.4},
            # a dense continuous feed: 10^4 grains/s for 1.8 s down each chute
            "feed": {
                "kind": "continuous",
                "rate_grains_s": 1e4,
                "duration_s": 1.8,
                "v_mean_m_s": 0.5,
            },
            "chutes": GEOMETRIES,
        }
    )
    runs = simulate_all(cfg)
    passages = sum(r.exited for r in runs)
    assert passages >= 1e5
    for r in runs:
        assert r.escaped == 0, (r.chute, r.escape_positions[:5])
        assert r.entered == r.exited + r.remaining
