"""Restitution is what the user configured, per contact, not Chipmunk's product.

Oracle: for a head-on impact, e = separation speed / approach speed.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from sandbox.config import GrainConfig, PhysicsConfig
from sandbox.geometry import StraightChute
from sandbox.model import world

E_VALUES = [0.0, 0.25, 0.4, 0.9, 1.0]
GRAINS = GrainConfig()


def _physics(e_gg: float, e_gw: float) -> PhysicsConfig:
    return dataclasses.replace(
        PhysicsConfig(), restitution_grain_grain=e_gg, restitution_grain_wall=e_gw
    )


def _run_until_apart(space, bodies, steps=4000):
    for _ in range(steps):
        space.step(2e-5)
    return [np.array(b.velocity) for b in bodies]


@pytest.mark.parametrize("e", E_VALUES)
def test_disk_disk_head_on(e: float) -> None:
    # The wall restitution is set to something else to show the pairs are separate.
    space = world.make_space(_physics(e, 0.5), GRAINS, 2, gravity=False)
    a, _ = world.add_disk(space, GRAINS, 0.0, 0.0, 0.0, 0.0)
    b, _ = world.add_disk(space, GRAINS, 0.002, 0.0, -1.0, 0.0)
    va, vb = _run_until_apart(space, [a, b])
    approach = 1.0  # b moves left at 1 m/s onto a, at rest on its left
    measured = (vb[0] - va[0]) / approach  # separation speed / approach speed
    assert abs(measured - e) < 1e-3
    # and each velocity as the impact law (3.9)-(3.12) gives it
    np.testing.assert_allclose([va[0], vb[0]], [-(1 + e) / 2, -(1 - e) / 2], atol=1e-3)
    # momentum is conserved exactly in a binary impact
    assert abs(va[0] + vb[0] + 1.0) < 1e-12
    assert abs(va[1]) < 1e-12 and abs(vb[1]) < 1e-12


@pytest.mark.parametrize("e", E_VALUES)
def test_disk_wall_head_on(e: float) -> None:
    chute = StraightChute(name="box", width_m=0.01, length_m=0.02)
    space = world.make_space(_physics(0.5, e), GRAINS, 1, gravity=False)
    world.add_walls(space, chute, GRAINS)
    body, _ = world.add_disk(space, GRAINS, 0.002, 0.01, -1.0, 0.0)
    for _ in range(400):  # 8 ms: one impact on the left wall, none on the right
        space.step(2e-5)
    vx, vy = body.velocity
    assert abs(vx - e) < 1e-3
    assert abs(vy) < 1e-12


def test_shapes_alone_would_give_no_bounce() -> None:
    """Shape elasticities are 0: the measured bounce comes from the handler only."""
    space = world.make_space(_physics(0.9, 0.9), GRAINS, 2, gravity=False)
    _, sa = world.add_disk(space, GRAINS, 0.0, 0.0, 0.0, 0.0)
    _, sb = world.add_disk(space, GRAINS, 0.002, 0.0, -1.0, 0.0)
    assert sa.elasticity == 0.0 and sb.elasticity == 0.0


def _step_change_after_impact(space, body, ratio: float, raw: bool = False) -> list[float]:
    """Steps of 4 us until the impact, then the step times ``ratio`` (the contact
    persists into that step: it still overlaps), then on; the disk's x velocity after
    each step. ``raw``: without :func:`world.set_step`, Chipmunk's own warm start."""
    out, h = [], 4e-6
    for k in range(8):
        if k == 1:
            h *= ratio
        if not raw:
            world.set_step(space, h)
        space.step(h)
        out.append(float(body.velocity.x))
    return out


@pytest.mark.parametrize("ratio", [1.02, 0.95, 2.0, 0.5])
def test_a_step_change_right_after_an_impact_leaves_the_rebound_at_e(ratio: float) -> None:
    """A disk 1 um from a wall meets it at w = 1.75 m/s in a 4 us step and still overlaps
    it in the next one, whose step is ``ratio`` times longer. Chipmunk re-applies the
    impact's impulse (1 + e) w times ``ratio`` but takes back only 1 times it, so the
    disk would leave at e w + (ratio - 1)(1 + e) w (the closed form of that quirk, shown
    with the raw steps: back into the wall at e^2 w for ratio 0.5); with the exact warm
    start it leaves at e w whatever the step."""
    e, w = 0.4, 1.75
    chute = StraightChute(name="box", width_m=0.01, length_m=0.02)
    for raw in (False, True):
        space = world.make_space(_physics(0.5, e), GRAINS, 1, gravity=False)
        world.add_walls(space, chute, GRAINS)
        body, _ = world.add_disk(space, GRAINS, 0.5 * GRAINS.diameter_m + 1e-6, 0.01, -w, 0.0)
        vx = _step_change_after_impact(space, body, ratio, raw)
        assert vx[0] == pytest.approx(e * w, rel=1e-12)  # the impact itself
        if raw:  # the step after (a disk sent back into the wall meets it again)
            # the solver's clamp keeps the impulse >= 0; unclamped it reaches the
            # target Chipmunk sets from a parting speed u, -e u (here u = e w)
            left = max(e * w + (ratio - 1.0) * (1 + e) * w, -e * e * w)
            assert vx[1] == pytest.approx(left, rel=1e-9)
        else:
            assert vx[1:] == pytest.approx([e * w] * 7, rel=1e-9)


@pytest.mark.parametrize("ratio", [1.02, 0.5])
def test_a_step_change_after_a_disk_disk_impact_keeps_e_and_the_momentum(ratio: float) -> None:
    e, w = 0.4, 1.75
    space = world.make_space(_physics(e, 0.5), GRAINS, 2, gravity=False)
    a, _ = world.add_disk(space, GRAINS, 0.0, 0.0, 0.5 * w, 0.0)
    b, _ = world.add_disk(space, GRAINS, GRAINS.diameter_m + 2e-6, 0.0, -0.5 * w, 0.0)
    h = 4e-6
    for k in range(8):
        world.set_step(space, h * (ratio if k else 1.0))
        space.step(h * (ratio if k else 1.0))
    assert b.velocity.x - a.velocity.x == pytest.approx(e * w, rel=1e-9)
    assert abs(a.velocity.x + b.velocity.x) < 1e-12
