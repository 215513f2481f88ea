"""Validation cases with closed forms or recurrences (REFERENCE.md sections 2-3).

Each case returns plain numbers so that the tests and ``chute validate`` share them.

- Chapter 2: one grain bouncing between the walls of a narrow vertical chute. The
  thesis's difference equations (2.11-2.13), their continuum limit, and the same
  grain in the pymunk sandbox, bounce by bounce.
"""

from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from . import world
from .config import GrainConfig, PhysicsConfig
from .geometry import StraightChute


class Bounces(NamedTuple):
    """Per bounce n = 1..N: horizontal speed just after it, vertical speed and depth at it."""

    u: NDArray[np.float64]
    v: NDArray[np.float64]
    y: NDArray[np.float64]


def difference_equations(alpha: float, e: float, u0: float, v0: float, g: float, n: int) -> Bounces:
    """(2.11-2.13): u_{k+1} = e u_k, v_{k+1} = v_k + g tau_k, y_{k+1} = y_k + v_k tau_k
    + g tau_k^2 / 2 with tau_k = alpha / u_k; the flight from the start (a wall, at
    depth 0) is the first. Returns bounces 1..n."""
    u, v, y = u0, v0, 0.0
    us, vs, ys = [], [], []
    for _ in range(n):
        tau = alpha / u
        y += v * tau + 0.5 * g * tau * tau
        v += g * tau
        u *= e
        us.append(u)
        vs.append(v)
        ys.append(y)
    return Bounces(np.array(us), np.array(vs), np.array(ys))


def continuum_limit(
    alpha: float, big_e: float, u0: float, v0: float, g: float, h: NDArray[np.float64]
) -> Bounces:
    """The continuum limit (e = 1 - E alpha, alpha -> 0) at distance travelled across h:
    u = u0 exp(-E h), v = v0 + g / (E u0) (exp(E h) - 1), and y from
    dy/dh = v / u + g alpha / (2 u^2) integrated from 0."""
    x = np.exp(big_e * np.asarray(h, dtype=float))
    u = u0 / x
    v = v0 + g / (big_e * u0) * (x - 1.0)
    y = (
        v0 / (u0 * big_e) * (x - 1.0)
        + g / (big_e * u0**2) * ((x * x - 1.0) / (2.0 * big_e) - (x - 1.0) / big_e)
        + g * alpha / (2.0 * u0**2) * (x * x - 1.0) / (2.0 * big_e)
    )
    return Bounces(u, v, y)


def bouncing_grain(
    alpha: float,
    e: float,
    u0: float,
    v0: float,
    n: int,
    *,
    g: float = 9.81,
    diameter_m: float = 1e-3,
    dt_s: float = 2e-5,
) -> Bounces:
    """One disk in the sandbox between the walls of a vertical chute whose centre line
    gap is ``alpha`` (walls ``alpha + d`` apart), wall restitution ``e``, starting
    against the left wall at depth 0 with speeds ``(u0, v0)``. A bounce is the step at
    which the horizontal velocity changes sign; its depth and vertical speed are taken
    back along the free flight to the moment the centre reached the wall's contact
    distance (a step resolves the contact only after the overlap begins)."""
    grains = GrainConfig(diameter_m=diameter_m)
    physics = dataclasses.replace(
        PhysicsConfig(),
        gravity_m_s2=g,
        incline_deg=90.0,
        dt_s=dt_s,
        restitution_grain_wall=e,
        restitution_grain_grain=e,
    )
    length = 10.0 * max(1.0, v0) + 50.0  # deep enough for n bounces of the cases used
    chute = StraightChute(name="narrow", width_m=alpha + diameter_m, length_m=length)
    space = world.make_space(physics, grains, 1)
    world.add_walls(space, chute, grains)
    r = 0.5 * diameter_m
    body, _ = world.add_grain(space, grains, r, 0.0, u0, v0)
    us: list[float] = []
    vs: list[float] = []
    ys: list[float] = []
    sign = math.copysign(1.0, u0)
    t = 0.0
    limit = 50.0 * n * alpha / (u0 * e ** (n + 1)) / dt_s  # steps: far more than needed
    steps = 0
    while len(us) < n and steps < limit:
        space.step(dt_s)
        steps += 1
        t += dt_s
        vx, vy = body.velocity
        if math.copysign(1.0, vx) != sign:
            sign = math.copysign(1.0, vx)
            # Chipmunk moves the bodies first, then finds the contact and reverses the
            # velocity: the centre is past the touching point by the old speed times the
            # time since touching.
            x, y = body.position
            wall_x = r if vx > 0 else alpha + r  # where the centre touches the wall
            back = abs(x - wall_x) / (abs(vx) / e)  # time since touching
            us.append(abs(vx))
            vs.append(vy - g * back)
            ys.append(y - vy * back + 0.5 * g * back * back)
    return Bounces(np.array(us), np.array(vs), np.array(ys))
