"""Optional friction (contacts, chute base) and air drag, against closed forms."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from sandbox.config import GrainConfig, PhysicsConfig
from sandbox.errors import ConfigError
from sandbox.geometry import StraightChute
from sandbox.model import world

GRAINS = GrainConfig()
DT = 2e-5


def _slide(physics: PhysicsConfig, v0: float, t_end: float) -> tuple[np.ndarray, np.ndarray]:
    """One disk sliding down the middle of a wide chute from (speed v0) at y = 0:
    times and (y, v) samples every 100 steps."""
    space = world.make_space(physics, GRAINS, 1)
    body, _ = world.add_grain(space, GRAINS, 0.0, 0.0, 0.0, v0)
    res = world.resistance(physics)
    ts, rows = [], []
    for k in range(1, int(round(t_end / DT)) + 1):
        space.step(DT)
        if res is not None:
            res.apply(space, DT)
        if k % 100 == 0:
            ts.append(k * DT)
            rows.append((body.position.y, body.velocity.y))
    return np.array(ts), np.array(rows)


def test_air_drag_tends_to_the_terminal_speed_as_the_closed_form() -> None:
    """Thesis (2.32-2.35): from rest, v^2 = v_t^2 (1 - exp(-2 g y / v_t^2))."""
    ph = dataclasses.replace(PhysicsConfig(), air_terminal_speed_m_s=4.5)
    g = ph.g_along_m_s2
    _, yv = _slide(ph, 0.0, 1.0)
    y, v = yv[:, 0], yv[:, 1]
    exact = 4.5 * np.sqrt(1.0 - np.exp(-2.0 * g * y / 4.5**2))
    # first-order splitting: the error per unit time is O(lambda v^2 dt) ~ 1e-4 relative
    np.testing.assert_allclose(v[10:], exact[10:], rtol=1e-3)
    assert v[-1] < 4.5


def test_base_friction_is_a_constant_deceleration() -> None:
    ph = dataclasses.replace(PhysicsConfig(), base_friction=0.3)
    a = ph.g_along_m_s2 - 0.3 * 9.81 * math.cos(math.radians(60.0))
    t, yv = _slide(ph, 0.0, 0.5)
    np.testing.assert_allclose(yv[:, 1], a * t, rtol=1e-9)
    # Chipmunk moves each body with the velocity it had at the start of the step, then
    # updates the velocity: after k steps y = a dt^2 k (k - 1) / 2, tending to a t^2 / 2
    k = np.round(t / DT)
    discrete = a * DT**2 * k * (k - 1) / 2
    np.testing.assert_allclose(yv[:, 0], discrete, rtol=1e-9)
    assert yv[-1, 0] == pytest.approx(0.5 * a * t[-1] ** 2, rel=1e-3)


def test_base_friction_above_the_slope_stops_a_grain_and_holds_it() -> None:
    ph = dataclasses.replace(PhysicsConfig(), base_friction=2.5)  # tan 60 deg = 1.73
    decel = 2.5 * 9.81 * 0.5 - ph.g_along_m_s2
    t, yv = _slide(ph, 1.0, 0.5)
    stop = 1.0 / decel
    assert np.all(yv[t > stop + 1e-3, 1] == 0.0)
    assert yv[-1, 0] == pytest.approx(1.0 / (2 * decel), rel=2e-3)


@pytest.mark.parametrize(("mu", "sticks"), [(1.0, True), (0.05, False)])
def test_wall_friction_obeys_coulomb(mu: float, sticks: bool) -> None:
    """A disk (I = m r^2 / 2) hits a wall at v_n = 1, v_t = 0.3 m/s, e = 0.5. Sticking:
    the tangential impulse stops the contact point slipping, v_t' = 2/3 v_t. Sliding:
    the impulse is mu times the normal one, v_t' = v_t - mu (1 + e) v_n."""
    ph = dataclasses.replace(PhysicsConfig(), restitution_grain_wall=0.5, friction_grain_wall=mu)
    space = world.make_space(ph, GRAINS, 1, gravity=False)
    world.add_walls(space, StraightChute(name="box", width_m=0.02, length_m=0.1), GRAINS)
    body, _ = world.add_grain(space, GRAINS, 0.002, 0.05, -1.0, 0.3)
    for _ in range(300):
        space.step(DT)
    vt_expected = 0.2 if sticks else 0.3 - mu * 1.5
    assert body.velocity.x == pytest.approx(0.5, abs=1e-6)
    assert body.velocity.y == pytest.approx(vt_expected, abs=1e-6)
    # the spin: the tangential impulse m (v_t - v_t') at radius r, I = m r^2 / 2
    r = GRAINS.radius_m
    assert abs(body.angular_velocity) == pytest.approx(2 * (0.3 - vt_expected) / r, rel=1e-6)


def test_frictionless_by_default_and_bad_values_named() -> None:
    ph = PhysicsConfig()
    assert ph.friction_grain_grain == ph.friction_grain_wall == ph.base_friction == 0
    assert world.resistance(ph) is None
    with pytest.raises(ConfigError, match="physics.base_friction"):
        PhysicsConfig(base_friction=-0.1)
    with pytest.raises(ConfigError, match="physics.air_terminal_speed_m_s"):
        PhysicsConfig(air_terminal_speed_m_s=float("nan"))
