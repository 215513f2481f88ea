"""Rice grains (rounded rectangles): mass and inertia from the shape, restitution, runs."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from sandbox import config as cfgmod
from sandbox.config import GrainConfig, PhysicsConfig
from sandbox.config.feedline import across_m, along_m
from sandbox.errors import ConfigError
from sandbox.geometry import StraightChute
from sandbox.model import world
from sandbox.model.run import simulate_chute

E_VALUES = [0.0, 0.25, 0.4, 0.9, 1.0]
RICE = GrainConfig(shape="rice", length_m=6e-3, width_m=2.5e-3, corner_radius_m=5e-4)


def _grid_moments(length: float, width: float, r: float, n: int = 1500) -> tuple[float, float]:
    """Area and polar second moment of the rounded rectangle by midpoint quadrature on an
    n x n grid (an independent path to the closed forms)."""
    xs = (np.arange(n) + 0.5) / n * length - 0.5 * length
    ys = (np.arange(n) + 0.5) / n * width - 0.5 * width
    x, y = np.meshgrid(xs, ys)
    a, b = 0.5 * length - r, 0.5 * width - r
    dx, dy = np.maximum(np.abs(x) - a, 0), np.maximum(np.abs(y) - b, 0)
    inside = dx * dx + dy * dy <= r * r
    cell = (length / n) * (width / n)
    return float(inside.sum() * cell), float(np.sum((x * x + y * y)[inside]) * cell)


@pytest.mark.parametrize(
    ("length", "width", "r"),
    [(6e-3, 2.5e-3, 0.0), (6e-3, 2.5e-3, 5e-4), (7.5e-3, 2e-3, 1e-3), (5e-3, 3e-3, 1.5e-3)],
)
def test_area_and_moment_match_quadrature(length: float, width: float, r: float) -> None:
    g = GrainConfig(shape="rice", length_m=length, width_m=width, corner_radius_m=r)
    area, second = _grid_moments(length, width, r)
    # midpoint quadrature of an indicator converges like 1/n at the curved edges
    assert g.area_m2 == pytest.approx(area, rel=2e-3)
    m = 1.0
    assert world.rounded_rect_moment(m, length, width, r) == pytest.approx(
        m * second / area, rel=2e-3
    )


def test_moment_limits() -> None:
    assert world.rounded_rect_moment(2.0, 6.0, 2.0, 0.0) == pytest.approx(2.0 * (36 + 4) / 12)
    r = 1.5
    assert world.rounded_rect_moment(3.0, 2 * r, 2 * r, r) == pytest.approx(3.0 * r * r / 2)


def test_mass_from_density_or_given() -> None:
    g = dataclasses.replace(RICE, density_kg_m3=1036.0, thickness_m=2.5e-3)
    assert g.mass_nominal_kg == pytest.approx(1036.0 * g.area_m2 * 2.5e-3)
    assert 1.5e-5 < g.mass_nominal_kg < 5e-5  # rice grains weigh ~2e-5 kg
    given = dataclasses.replace(RICE, mass_kg=2e-5)
    assert given.mass_nominal_kg == 2e-5
    space = world.make_space(PhysicsConfig(), given, 1, gravity=False)
    body, shape = world.add_grain(space, given, 0.0, 0.0, 0.0, 0.0, scale=1.2)
    assert body.mass == pytest.approx(2e-5 * 1.44)
    assert body.moment == pytest.approx(
        world.rounded_rect_moment(body.mass, 1.2 * 6e-3, 1.2 * 2.5e-3, 1.2 * 5e-4)
    )
    assert shape.area == pytest.approx(1.44 * given.area_m2, rel=1e-6)  # pymunk's own area


def _physics(e: float) -> PhysicsConfig:
    return dataclasses.replace(PhysicsConfig(), restitution_grain_grain=e, restitution_grain_wall=e)


def _pair(e: float, angle: float, gap_along_x: float) -> tuple[np.ndarray, np.ndarray, list]:
    space = world.make_space(_physics(e), RICE, 2, gravity=False)
    a, _ = world.add_grain(space, RICE, 0.0, 0.0, 0.0, 0.0, angle=angle)
    b, _ = world.add_grain(space, RICE, gap_along_x, 0.0, -1.0, 0.0, angle=angle)
    for _ in range(3000):
        space.step(2e-5)
    return np.array(a.velocity), np.array(b.velocity), [a.angular_velocity, b.angular_velocity]


@pytest.mark.parametrize("e", E_VALUES)
@pytest.mark.parametrize(
    ("how", "angle", "gap"), [("end-on", 0.0, 7e-3), ("side-on", math.pi / 2, 3e-3)]
)
def test_rice_rice_restitution_is_exact(e: float, how: str, angle: float, gap: float) -> None:
    va, vb, omega = _pair(e, angle, gap)
    measured = (vb[0] - va[0]) / 1.0
    assert abs(measured - e) < 1e-3, how
    np.testing.assert_allclose([va[0], vb[0]], [-(1 + e) / 2, -(1 - e) / 2], atol=1e-3)
    assert abs(va[0] + vb[0] + 1.0) < 1e-12  # momentum
    # a central impact turns nothing: spin against the scale v / L of 1 m/s over the grain
    # (with the 10 iterations of disks, end-on faces spun at 0.35 rad/s, 2e-3 of it)
    assert max(abs(w) for w in omega) * RICE.length_m / 1.0 < 1e-8


@pytest.mark.parametrize("e", E_VALUES)
def test_rice_wall_restitution_is_exact(e: float) -> None:
    chute = StraightChute(name="box", width_m=0.02, length_m=0.04)
    space = world.make_space(_physics(e), RICE, 1, gravity=False)
    world.add_walls(space, chute, RICE)
    body, _ = world.add_grain(space, RICE, 0.004, 0.02, -1.0, 0.0, angle=math.pi / 2)
    for _ in range(400):
        space.step(2e-5)
    assert abs(body.velocity.x - e) < 1e-3
    assert abs(body.angular_velocity) < 1e-9


def test_an_offset_elastic_impact_spins_and_keeps_energy() -> None:
    """Rotation is on: an off-centre hit turns the grain, and with e = 1 the kinetic energy
    (translation and rotation) and the angular momentum about the origin are kept."""
    space = world.make_space(_physics(1.0), RICE, 2, gravity=False)
    a, _ = world.add_grain(space, RICE, 0.0, 0.0, 0.0, 0.0, angle=0.0)
    b, _ = world.add_grain(space, RICE, 2e-3, 4e-3, 0.0, -1.0, angle=math.pi / 2)

    def energy() -> float:
        return sum(
            0.5 * g.mass * g.velocity.dot(g.velocity) + 0.5 * g.moment * g.angular_velocity**2
            for g in (a, b)
        )

    def ang_mom() -> float:
        return sum(
            g.mass * (g.position.x * g.velocity.y - g.position.y * g.velocity.x)
            + g.moment * g.angular_velocity
            for g in (a, b)
        )

    e0, l0 = energy(), ang_mom()
    for _ in range(2000):
        space.step(2e-5)
    assert abs(a.angular_velocity) + abs(b.angular_velocity) > 10.0  # rad/s: it spins
    assert energy() == pytest.approx(e0, rel=1e-6)
    assert ang_mom() == pytest.approx(l0, rel=1e-6, abs=1e-15)


def test_only_the_matching_handler_writes_restitution() -> None:
    """In pymunk 7 every matching handler runs: each pair type must reach only its own."""
    chute = StraightChute(name="box", width_m=0.02, length_m=0.04)
    space = world.make_space(_physics(0.5), RICE, 2, gravity=False)
    world.add_walls(space, chute, RICE)
    world.add_grain(space, RICE, 0.006, 0.01, 0.0, 0.0, angle=math.pi / 2)
    world.add_grain(space, RICE, 0.012, 0.01, -1.0, 0.0, angle=math.pi / 2)
    gg, gw = world.contact_logs(space)
    for _ in range(250):  # the grains meet (after 3.5 mm, 175 steps), apart from the walls
        space.step(2e-5)
    assert gg.calls > 0 and gw.calls == 0
    before = gg.calls
    for _ in range(700):  # the struck grain reaches the left wall, away from the other
        space.step(2e-5)
        if gw.calls:
            break
    assert gw.calls > 0 and gg.calls == before


def test_feed_extents_and_checks() -> None:
    assert across_m(RICE) == pytest.approx(2.5e-3)  # aligned with the chute
    assert along_m(RICE) == pytest.approx(6e-3)
    turned = dataclasses.replace(RICE, angle_spread_deg=60.0)
    t = math.radians(30)
    assert across_m(turned) == pytest.approx(6e-3 * math.sin(t) + 2.5e-3 * math.cos(t))
    wide = dataclasses.replace(RICE, angle_spread_deg=360.0)
    assert across_m(wide) == pytest.approx(math.hypot(6e-3, 2.5e-3))  # the diagonal
    data = cfgmod.to_dict(cfgmod.ExperimentConfig())
    data["grains"] = {"shape": "rice", "angle_spread_deg": 60.0}
    data["feed"].update(spacing_m=4e-3, spawn_y_m=4e-3, delay_s=0.05)
    with pytest.raises(ConfigError, match=r"feed\.spacing_m = 0\.004 .*widest a released rice"):
        cfgmod.from_dict(data)
    with pytest.raises(ConfigError, match="grains.width_m"):
        GrainConfig(shape="rice", length_m=2e-3, width_m=3e-3)
    with pytest.raises(ConfigError, match="grains.corner_radius_m"):
        GrainConfig(shape="rice", width_m=2e-3, corner_radius_m=1.5e-3)


def test_a_rice_run_conserves_grains_and_spins_them() -> None:
    data = cfgmod.to_dict(cfgmod.ExperimentConfig())
    data.update(snapshot_times_s=[0.1], trajectory_interval_s=0.0)
    data["grains"] = {
        "shape": "rice",
        "density_kg_m3": 1036.0,
        "thickness_m": 2.5e-3,
        "angle_spread_deg": 30.0,
        "size_spread": 0.1,
    }
    data["feed"].update(batches=4, spacing_m=6e-3, spawn_y_m=4e-3, delay_s=0.05)
    data["chutes"] = [{"kind": "straight", "width_m": 0.1, "length_m": 0.3}]
    cfg = cfgmod.from_dict(data)
    r = simulate_chute(cfg, cfg.chutes[0], np.random.default_rng(2))
    assert r.entered == r.exited > 0 and r.escaped == 0
    assert np.std(r.exits["angle"]) > 0.05  # released turned, and turned further by impacts
    assert r.invariants["energy_gain_relative"] < 1e-4
    assert r.invariants["max_overlap_fraction"] < 0.05
