"""Property-based tests (hypothesis): random valid inputs work, invalid ones fail cleanly.

Every test is derandomized (a fixed example sequence), so CI runs are repeatable.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from continuum import diagrams
from continuum.errors import ContinuumError
from continuum.riemann import solve
from sandbox import config as cfgmod
from sandbox.errors import ConfigError
from sandbox.geometry import PolylineChute
from sandbox.run import simulate_chute

from .conftest import small_config

SETTINGS = settings(
    derandomize=True, deadline=None, max_examples=40, suppress_health_check=[HealthCheck.too_slow]
)

coord = st.floats(min_value=-0.1, max_value=0.4, allow_nan=False)


@SETTINGS
@given(
    left=st.lists(coord, min_size=2, max_size=5),
    gaps=st.lists(
        st.floats(min_value=-0.05, max_value=0.3, allow_nan=False), min_size=2, max_size=5
    ),
)
def test_polyline_walls_either_build_or_raise_config_error(
    left: list[float], gaps: list[float]
) -> None:
    n = min(len(left), len(gaps))
    ys = np.linspace(0.0, 1.0, n)
    lw = tuple(zip(left[:n], ys, strict=True))
    rw = tuple(zip((a + g for a, g in zip(left[:n], gaps[:n], strict=True)), ys, strict=True))
    try:
        chute = PolylineChute(name="p", length_m=1.0, left=lw, right=rw)
    except ConfigError as exc:
        assert "chutes.p" in str(exc)
        return
    assert chute.min_width_m() > 0


@SETTINGS
@given(
    key=st.sampled_from(
        [
            ("physics", "restitution_grain_grain"),
            ("physics", "restitution_grain_wall"),
            ("physics", "dt_s"),
            ("physics", "incline_deg"),
            ("feed", "spacing_m"),
            ("feed", "delay_s"),
            ("feed", "u_fluctuation_m_s"),
            ("grains", "diameter_m"),
            ("score", "box_m"),
        ]
    ),
    value=st.one_of(
        st.floats(min_value=-10, max_value=10),
        st.sampled_from([float("nan"), float("inf"), -float("inf")]),
        st.integers(min_value=-5, max_value=5),
        st.text(max_size=3),
        st.booleans(),
    ),
)
def test_any_config_value_builds_or_raises_config_error(
    key: tuple[str, str], value: object
) -> None:
    data = cfgmod.to_dict(small_config())
    data[key[0]][key[1]] = value
    try:
        cfgmod.from_dict(data)
    except ConfigError as exc:
        assert (
            key[1] in str(exc) or key[0] in str(exc) or "feed" in str(exc) or "chutes" in str(exc)
        )


@settings(derandomize=True, deadline=None, max_examples=8)
@given(
    width=st.floats(min_value=0.01, max_value=0.05),
    spacing=st.floats(min_value=0.0012, max_value=0.004),
    e_gg=st.floats(min_value=0.0, max_value=1.0),
    e_gw=st.floats(min_value=0.0, max_value=1.0),
    batches=st.integers(min_value=1, max_value=3),
)
def test_valid_random_runs_conserve_grains(
    width: float, spacing: float, e_gg: float, e_gw: float, batches: int
) -> None:
    from sandbox.geometry import StraightChute

    base = small_config()
    try:
        cfg = dataclasses.replace(
            base,
            physics=dataclasses.replace(
                base.physics,
                restitution_grain_grain=e_gg,
                restitution_grain_wall=e_gw,
                t_max_s=0.08,
            ),
            feed=dataclasses.replace(base.feed, spacing_m=spacing, batches=batches),
            chutes=(StraightChute(name="s", width_m=width, length_m=0.1),),
        )
    except ConfigError:
        return  # e.g. a spacing that leaves no room at the walls: refused up front
    r = simulate_chute(cfg, cfg.chutes[0], np.random.default_rng(0))
    assert r.entered == r.exited + r.remaining + r.escaped
    assert r.escaped == 0


state = st.tuples(st.floats(min_value=0.0, max_value=15.0), st.sampled_from([1, -1]))


@SETTINGS
@given(left=state, right=state)
def test_every_riemann_solution_passes_its_checks(
    left: tuple[float, int], right: tuple[float, int]
) -> None:
    sol = solve(diagrams.thesis_piecewise(6.0), left, right)
    assert sol.verify() == []


@SETTINGS
@given(left=state, right=state)
def test_bad_riemann_states_raise_continuum_errors(
    left: tuple[float, int], right: tuple[float, int]
) -> None:
    d = diagrams.circle(2.0)
    try:
        sol = solve(d, left, right)
    except ContinuumError as exc:
        assert "density" in str(exc)
        assert left[0] > 2.0 or right[0] > 2.0
        return
    assert sol.verify() == []
