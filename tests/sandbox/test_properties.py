"""Property-based tests (hypothesis): random valid inputs work, invalid ones fail cleanly.

Every test is derandomized (a fixed example sequence), so CI runs are repeatable.
"""

from __future__ import annotations

import dataclasses
import math
import re

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from continuum.errors import ContinuumError
from continuum.wave import diagrams
from continuum.wave.riemann import solve
from sandbox import config as cfgmod
from sandbox.errors import ConfigError
from sandbox.geometry import CHUTE_KINDS, PolylineChute
from sandbox.model.run import simulate_chute
from tests.sandbox.helpers import small_config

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
    """A value either builds (it is then a finite number, kept as given) or is refused
    with the standard one-line message naming the key and the value; a number that is
    fine alone but fails a feed check names the feed key that cannot work."""
    data = cfgmod.to_dict(small_config())
    data[key[0]][key[1]] = value
    name = f"{key[0]}.{key[1]}"
    number = isinstance(value, int | float) and not isinstance(value, bool)
    try:
        cfg = cfgmod.from_dict(data)
    except ConfigError as exc:
        msg = str(exc)
        assert "\n" not in msg
        named = re.match(r"^(\S+) = (.+?) is not allowed: .+", msg)
        assert named, msg
        if not (number and math.isfinite(value)):  # type: ignore[arg-type]
            assert named.group(1) == name and named.group(2) == repr(value), msg
        else:
            assert named.group(1) == name or named.group(1) in CROSS_CHECKED, msg
        return
    assert number and math.isfinite(value)  # type: ignore[arg-type]
    assert getattr(getattr(cfg, key[0]), key[1]) == value


CROSS_CHECKED = ("feed.spacing_m", "feed.delay_s", "feed.spawn_y_m", "physics.dt_s")
"""The keys the feed checks name when values that are each allowed cannot work together."""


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


# --- whole configurations -------------------------------------------------------------

_KEYS = {
    name: [f.name for f in dataclasses.fields(cls)]
    for name, cls in cfgmod.SECTIONS.items()  # the real key lists
}
TOP_LEVEL = {f.name for f in dataclasses.fields(cfgmod.ExperimentConfig)}
_CHUTE_KEYS = sorted({f.name for cls in CHUTE_KINDS.values() for f in dataclasses.fields(cls)})
anything = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-(2**70), max_value=2**70),
    st.booleans(),
    st.text(max_size=4),
    st.lists(st.floats(min_value=-1, max_value=1), max_size=3),
    st.none() | st.just({}),
)


@st.composite
def whole_configs(draw: st.DrawFn) -> dict[str, object]:
    """Random configuration data: real and misspelt keys, any values, any chute kinds."""
    data: dict[str, object] = {}
    for section, keys in _KEYS.items():
        if draw(st.booleans()):
            names = draw(st.lists(st.sampled_from([*keys, "typo_key"]), max_size=4))
            data[section] = {k: draw(anything) for k in names}
    if draw(st.booleans()):
        data[draw(st.sampled_from(["seed", "name", "trajectory_interval_s", "colour"]))] = draw(
            anything
        )
    chutes = []
    for _ in range(draw(st.integers(min_value=0, max_value=3))):
        kind = draw(st.sampled_from([*CHUTE_KINDS, "spiral", None]))
        names = draw(st.lists(st.sampled_from(_CHUTE_KEYS), max_size=3))
        chutes.append({"kind": kind, **{k: draw(anything) for k in names}})
    if chutes or draw(st.booleans()):
        data["chutes"] = chutes if draw(st.integers(0, 9)) else draw(anything)
    return data


@settings(derandomize=True, deadline=None, max_examples=300)
@given(data=whole_configs())
def test_any_whole_config_builds_or_raises_config_error(data: dict[str, object]) -> None:
    """Never a traceback from deep inside: a ConfigError naming something, or a config."""
    try:
        cfg = cfgmod.from_dict(data)
    except ConfigError as exc:
        msg = str(exc)
        assert "\n" not in msg and msg == msg.strip()
        # the message opens with the key it is about, rooted in a real top-level key
        # (or, for an unknown key, the key as the data spells it)
        named = msg.split(" ", 1)[0]
        root = re.split(r"[.\[]", named, maxsplit=1)[0]
        assert root in TOP_LEVEL or root in data, msg
        if " is not a known " in msg:
            leaf = named.rsplit(".", 1)[-1]
            assert (
                leaf in data
                or any(leaf in t for t in data.values() if isinstance(t, dict))
                or (leaf in str(data.get("chutes")))
            ), msg
        else:
            assert " is not allowed: " in msg, msg
        return
    assert cfgmod.from_dict(cfgmod.to_dict(cfg)) == cfg  # what builds round-trips


@settings(derandomize=True, deadline=None, max_examples=10)
@given(
    kind=st.sampled_from(["straight", "widening", "tapered", "bent", "channelled"]),
    scale=st.floats(min_value=0.08, max_value=0.2),
    fraction=st.floats(min_value=0.3, max_value=0.8),
    e=st.floats(min_value=0.0, max_value=1.0),
)
def test_valid_random_geometries_run_and_conserve_grains(
    kind: str, scale: float, fraction: float, e: float
) -> None:
    length = 0.15
    dims: dict[str, object] = {
        "straight": {"width_m": scale},
        "widening": {
            "top_width_m": fraction * scale,
            "width_m": scale,
            "widen_start_m": 0.04,
            "widen_end_m": 0.1,
        },
        "tapered": {
            "width_m": scale,
            "outlet_width_m": fraction * scale,
            "taper_start_m": 0.04,
            "taper_end_m": 0.1,
        },
        "bent": {
            "width_m": scale,
            "shift_m": fraction * scale,
            "bend_start_m": 0.04,
            "bend_end_m": 0.1,
        },
        "channelled": {"width_m": scale, "channels": 3},
    }[kind]  # type: ignore[assignment]
    data = cfgmod.to_dict(small_config())
    data["chutes"] = [{"kind": kind, "length_m": length, **dims}]  # type: ignore[dict-item]
    data["physics"].update(restitution_grain_grain=e, restitution_grain_wall=e, t_max_s=0.06)
    data["snapshot_times_s"] = [0.03]
    cfg = cfgmod.from_dict(data)
    r = simulate_chute(cfg, cfg.chutes[0], np.random.default_rng(1))
    assert r.entered > 0
    assert r.entered == r.exited + r.remaining + r.escaped
    assert r.escaped == 0
