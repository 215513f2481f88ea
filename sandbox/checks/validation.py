"""Validation cases with closed forms or recurrences (docs/theory.md §2, §3, §7).

Each case returns plain numbers so that the tests and ``chute validate`` share them.

- Chapter 2: one grain bouncing between the walls of a narrow vertical chute. The
  thesis's difference equations (2.11-2.13), their continuum limit, and the same
  grain in the pymunk sandbox, bounce by bounce.
- Restitution of head-on impacts, disks and rice, grain-grain and grain-wall.
- Appendix A: the speed passed on along a line of disks, ((1 + e) / 2)^n.
- Appendix B: the cluster spacing of a cosine feed (Table B.1).
- Escapes through the walls of every thesis chute and a channelled one.

:func:`run_cases` runs them all for ``chute validate``.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from collections.abc import Callable
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from ..config import ExperimentConfig, FeedConfig, GrainConfig, PhysicsConfig
from ..geometry import ChannelledChute, StraightChute, thesis_chutes
from ..model import world
from ..model.pool import simulate_all
from ..model.run import simulate_chute
from ..model.step import step_rule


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
    chute = StraightChute(name="narrow", width_m=alpha + diameter_m, length_m=length, large=True)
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


# --- restitution ------------------------------------------------------------------------


def head_on(e: float, pair: str) -> float:
    """Measured restitution (separation / approach speed) of one head-on impact at 1 m/s:
    ``disk-disk``, ``disk-wall``, ``rice-rice end-on``, ``rice-rice side-on``,
    ``rice-wall``. The other pair type's restitution is set to 0.5, so a wrong handler
    would show."""
    rice = pair.startswith("rice")
    grains = GrainConfig(shape="rice") if rice else GrainConfig()
    wall = pair.endswith("wall")
    physics = dataclasses.replace(
        PhysicsConfig(),
        restitution_grain_grain=0.5 if wall else e,
        restitution_grain_wall=e if wall else 0.5,
    )
    space = world.make_space(physics, grains, 2, gravity=False)
    angle = 0.0 if pair.endswith("end-on") else 0.5 * math.pi
    if wall:
        world.add_walls(space, StraightChute(name="box", width_m=0.02, length_m=0.04), grains)
        half = 0.5 * (grains.width_m if rice else grains.diameter_m)
        body, _ = world.add_grain(space, grains, half + 2e-3, 0.02, -1.0, 0.0, angle=angle)
        for _ in range(400):
            space.step(2e-5)
        return float(body.velocity.x)
    gap = 7e-3 if pair.endswith("end-on") else 3e-3
    a, _ = world.add_grain(space, grains, 0.0, 0.0, 0.0, 0.0, angle=angle)
    b, _ = world.add_grain(space, grains, gap, 0.0, -1.0, 0.0, angle=angle)
    for _ in range(3000):
        space.step(2e-5)
    return float(b.velocity.x - a.velocity.x)


RESTITUTION_PAIRS = ("disk-disk", "disk-wall", "rice-rice end-on", "rice-rice side-on", "rice-wall")


# --- thesis App. B ----------------------------------------------------------------------


def cluster_spacing(x: NDArray[np.float64], diameter: float) -> float:
    """Median distance between the centroids of touching groups (gaps below 1.05
    diameters) of two or more grains along a row."""
    xs = np.sort(x)
    breaks = np.flatnonzero(np.diff(xs) > 1.05 * diameter)
    groups = np.split(xs, breaks + 1)
    centres = np.array([g.mean() for g in groups if g.size >= 2])
    return float(np.median(np.diff(centres))) if centres.size >= 2 else math.nan


APPB_A_M_S = 0.01
"""The amplitude A of the App. B cosine feed (m/s)."""


def _appendix_b_row(
    m: int, e: float, spacing_m: float, times_s: tuple[float, ...]
) -> dict[float, NDArray[np.float64]]:
    """The App. B row's grain positions x (sorted) at ``times_s``."""
    config = ExperimentConfig(
        name="appb",
        snapshot_times_s=times_s,
        trajectory_interval_s=0.0,
        physics=dataclasses.replace(
            PhysicsConfig(),
            restitution_grain_grain=e,
            restitution_grain_wall=e,
            t_max_s=max(times_s) + 0.01,
        ),
        feed=FeedConfig(
            batches=1,
            spacing_m=spacing_m,
            u_distribution="cosine",
            u_fluctuation_m_s=APPB_A_M_S,
            u_wavelength_m=m * spacing_m,
            v_fluctuation_m_s=0.0,
        ),
        chutes=(StraightChute(name="row", width_m=0.3, length_m=1.0),),
    )
    res = simulate_chute(config, config.chutes[0], np.random.default_rng(0))
    return {t: np.sort(res.snapshots[t][:, 0]) for t in times_s}


def appendix_b_spacing(m: int, e: float = 0.01, spacing_m: float = 0.002) -> float:
    """Thesis App. B / Table B.1: 150 disks 2 mm apart across a 0.3 m chute with
    u = A cos(2 pi x / (m d)), A = 0.01 m/s, no vertical fluctuation, restitution ``e``;
    the cluster spacing along the row at t = 0.29 s (expected m d as e -> 0)."""
    x = _appendix_b_row(m, e, spacing_m, (0.29,))[0.29]
    return cluster_spacing(x, GrainConfig().diameter_m)


class Rebound(NamedTuple):
    """App. B at m = 2 with e > 0: the two grains of each cluster after they met."""

    gap_m: float
    """Median surface gap between the two grains of a cluster."""
    gap_expected_m: float
    """The thesis's s = e (u1 - u2) (t - t_meet) = 2 e A (t - t_meet)."""
    intact: float
    """Fraction of clusters whose two grains are still moving apart from their meeting
    (1: clustered; 0: each has met the next cluster's grain at the void between them
    and turned back)."""
    e_lost: float
    """The restitution above which, by this time, every cluster has dissolved into
    the voids: the gap reaches the void's half-wavelength, 2 e A (t - t_meet) = lambda / 2."""


def appendix_b_rebound(e: float, t_s: float, spacing_m: float = 0.002) -> Rebound:
    """Thesis App. B, the loss of clustering as e rises: with m = 2 neighbours move at
    +A and -A, meet at t_meet = (spacing - d) / 2A and rebound at e (u1 - u2) = 2 e A, so
    at time t they are s = 2 e A (t - t_meet) apart; the cluster dissolves once s
    reaches lambda / 2 (the rebounding grains meet the next cluster's at the void):
    at the thesis's t = 0.29 s that is e > 0.42, its "~0.4". The rebounds go on: at
    e = 0.9 the grains have turned at the voids and met again at the sites by 0.29 s
    (``intact`` reads 1 again), so the criterion holds for the first dissolution."""
    d = GrainConfig().diameter_m
    later = t_s + 1e-3  # 1 ms on: which way each grain is moving
    rows = _appendix_b_row(2, e, spacing_m, (t_s, later))
    x = rows[t_s]
    moved = rows[later] - x  # the row keeps its order: grains cannot pass in 1-D
    k = x.size // 2  # clusters: grains 2j and 2j + 1 met at the root between them
    partner = x[1 : 2 * k : 2] - x[0 : 2 * k : 2] - d
    apart = (moved[0 : 2 * k : 2] < 0) & (moved[1 : 2 * k : 2] > 0)  # still rebounding
    inner = slice(2, k - 2)  # clusters away from the walls
    t_meet = (spacing_m - d) / (2 * APPB_A_M_S)
    return Rebound(
        gap_m=float(np.median(partner[inner])),
        gap_expected_m=2 * e * APPB_A_M_S * max(t_s - t_meet, 0.0),
        intact=float(np.mean(apart[inner])),
        e_lost=spacing_m / (2 * APPB_A_M_S * (t_s - t_meet)),
    )


# --- all cases, for ``chute validate`` ---------------------------------------------------


def _case(measured: float, expected: float, tolerance: float, **extra: object) -> dict[str, object]:
    ok = bool(abs(measured - expected) <= tolerance)
    return {"measured": measured, "expected": expected, "tolerance": tolerance, "pass": ok, **extra}


def escapes(quick: bool) -> tuple[int, int, dict[str, int], dict[str, float]]:
    """Grains escaping through any wall of the thesis's chutes and a channelled one at the
    default step: (escapes, grain passages, escapes per chute, the 99th percentile of
    grain-grain approach speeds per chute)."""
    base = ExperimentConfig()
    config = dataclasses.replace(
        base,
        snapshot_times_s=(),
        trajectory_interval_s=0.0,
        feed=dataclasses.replace(base.feed, batches=4 if quick else 16),
        chutes=(*thesis_chutes(), ChannelledChute(name="channelled", channels=10)),
    )
    runs = simulate_all(config, workers=None)
    return (
        sum(r.escaped for r in runs),
        sum(r.exited for r in runs),
        {r.chute: r.escaped for r in runs},
        {r.chute: r.invariants["p99_approach_grain_grain_m_s"] for r in runs},
    )


def run_cases(
    quick: bool = False, say: Callable[[str], None] | None = None
) -> dict[str, dict[str, object]]:
    """Every validation case: ``measured``, ``expected``, ``tolerance``, ``pass``."""
    out: dict[str, dict[str, object]] = {}
    note = say or (lambda s: None)
    note("restitution: head-on impacts at 1 m/s")
    with warnings.catch_warnings():  # e = 1 is a case here, not a user's choice
        warnings.filterwarnings("ignore", "physics.restitution_", UserWarning)
        for pair in RESTITUTION_PAIRS if not quick else RESTITUTION_PAIRS[:3]:
            for e in (0.0, 0.25, 0.4, 0.9, 1.0):
                out[f"restitution {pair} e={e:g}"] = _case(head_on(e, pair), e, 1e-3)
    note("chapter 2: one grain between narrow walls")
    d = difference_equations(0.1, 0.9, 1.0, 0.0, 9.81, 10)
    c = continuum_limit(0.1, 1.0, 1.0, 0.0, 9.81, np.array([1.0]))
    out["chapter 2 continuum limit, v after 10 bounces at alpha = 0.1"] = _case(
        float(abs(d.v[-1] - c.v[0]) / c.v[0]), 0.02, 0.01, note="thesis: about 2%"
    )
    sim = bouncing_grain(0.1, 0.9, 1.0, 0.0, 10)
    dt = 2e-5
    bound = float(2 * 10 * d.v[-1] * dt)
    out["chapter 2 sandbox depth at bounce 10 vs the recurrences (m)"] = _case(
        float(abs(sim.y[-1] - d.y[-1])), 0.0, bound, note="bound: two steps of flight per bounce"
    )
    out["chapter 2 sandbox speed after each bounce vs e^n u0 (relative)"] = _case(
        float(np.max(np.abs(sim.u / d.u - 1))), 0.0, 1e-9
    )
    note("appendix A: the leftmost moving disk after n head-on collisions")
    for e in (0.1, 0.4, 0.9):
        speeds = appendix_a(e, 20)
        expected = ((1 + e) / 2) ** np.arange(1, 21)
        worst = float(np.max(np.abs(speeds / expected - 1))) if len(speeds) == 20 else math.inf
        out[f"appendix A speed after 20 collisions vs ((1+e)/2)^n, e={e:g} (relative)"] = _case(
            worst, 0.0, 1e-6
        )
    note("appendix B: cluster spacing of a cosine feed, e = 0.01")
    observed = {2: 0.0039, 3: 0.0057, 4: 0.0075}
    for m in (2, 3, 4) if not quick else (2, 4):
        out[f"appendix B cluster spacing m={m} (m)"] = _case(
            appendix_b_spacing(m), m * 0.002, 0.05 * m * 0.002, thesis_observed=observed[m]
        )
    note("appendix B: clusters rebound at 2 e A and dissolve once the gap reaches lambda / 2")
    for e in (0.1, 0.4):
        r = appendix_b_rebound(e, 0.2)
        out[f"appendix B cluster gap at 0.2 s, e={e:g} (m)"] = _case(
            r.gap_m, r.gap_expected_m, 0.01 * r.gap_expected_m, formula="2 e A (t - t_meet)"
        )
    for e in (0.3, 0.4, 0.45, 0.6) if not quick else (0.4, 0.45):
        r = appendix_b_rebound(e, 0.29)
        out[f"appendix B clusters intact at 0.29 s, e={e:g} (lost above {r.e_lost:.3g})"] = _case(
            r.intact, 1.0 if e < r.e_lost else 0.0, 0.0
        )
    note("escapes through the walls at the default step" + (" (quick: 4 batches)" if quick else ""))
    escaped, passages, per_chute, p99 = escapes(quick)
    out[f"escapes through any wall, in {passages} grain passages"] = _case(
        float(escaped), 0.0, 0.0, passages=passages, per_chute=per_chute
    )
    if not quick:
        note("oblique impacts at each chute's 99th-percentile approach speed, default step")
        base = ExperimentConfig()
        rule = step_rule(base, base.chutes[0])
        assert rule is not None  # the default step adapts
        for chute, speed in p99.items():
            dt = rule.contact_step(speed)  # the step a contact forming at this speed gets
            out[f"oblique impact error at {chute}'s p99 approach {speed:.2g} m/s"] = _case(
                oblique_error(speed, dt), 0.0, 0.01, v_rel_dt_over_d=speed * dt / 1e-3
            )
    return out


# --- thesis App. A ----------------------------------------------------------------------


def appendix_a(
    e: float, n: int = 20, u0: float = 1.0, flight_s: float = 2e-3
) -> NDArray[np.float64]:
    """Thesis App. A (a code test): disks at rest on a line, the right-most moving left at
    ``u0``. Returns the speed of the leftmost moving disk after each of its ``n``
    collisions, to compare with ((1 + e) / 2)^k u0.

    The free gap before the k-th collision is ``flight_s`` times the speed expected
    then, so that every flight takes the same time (the front slows geometrically).
    The appendix follows the leftmost moving particle only: in a free chain the
    strikers, left behind at (1 - e) / 2 of their speed, catch up with each other and,
    for e below about 0.8, push on the front within twenty collisions; so each striker
    is taken out of the world as soon as its contact with the struck disk is over."""
    grains = GrainConfig()
    physics = dataclasses.replace(PhysicsConfig(), restitution_grain_grain=e)
    space = world.make_space(physics, grains, n + 1, gravity=False)
    d = grains.diameter_m
    r = 0.5 * (1.0 + e)
    xs = [0.0]  # the moving disk on the right, then leftwards
    for k in range(n):
        xs.append(xs[-1] - d - flight_s * u0 * r**k)
    bodies = [world.add_grain(space, grains, x, 0.0, 0.0, 0.0) for x in reversed(xs)]
    bodies[n][0].velocity = (-u0, 0.0)
    striker = n
    speeds: list[float] = []
    steps = 0
    limit = 10 * n * int(flight_s / 2e-5) + 1000
    while striker > 0 and steps < limit:
        space.step(2e-5)
        steps += 1
        front, _ = bodies[striker - 1]
        back, back_shape = bodies[striker]
        apart = front.position.x < back.position.x - d * (1 + 1e-9)
        if front.velocity.x < 0 and apart:  # struck, and the contact is over
            speeds.append(-front.velocity.x)
            world.remove(space, back, back_shape)
            striker -= 1
    return np.array(speeds)


# --- oblique impacts --------------------------------------------------------------------


def oblique_error(
    v_rel: float,
    dt: float,
    *,
    e: float = 0.4,
    offsets: tuple[float, ...] = (0.3, 0.6, 0.9),
    phases: int = 8,
    touching_normal: bool = True,
) -> float:
    """Worst error of an oblique frictionless disk-disk impact in the sandbox against the
    hard-disk law (3.9)-(3.12) with the normal at the moment of touching: |v' - v'_exact|
    / v_rel over impact offsets b / d and over where within a step the touching falls.
    The contact is found only once the disks overlap, so the normal Chipmunk uses is
    off by an angle of order v_rel dt / d (``touching_normal = False``: a first-order
    error); the sandbox turns it to the touching normal, which makes the impact exact."""
    grains = GrainConfig()
    d = grains.diameter_m
    physics = dataclasses.replace(
        PhysicsConfig(), restitution_grain_grain=e, dt_s=dt, touching_normal=touching_normal
    )
    worst = 0.0
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", "physics.restitution_", UserWarning)
        for b_frac in offsets:
            b = b_frac * d
            n = np.array([math.sqrt(d * d - b * b), b]) / d  # from A to B at touching
            w = np.array([-v_rel, 0.0])
            wn = float(w @ n)
            exact_a, exact_b = 0.5 * (1 + e) * wn * n, w - 0.5 * (1 + e) * wn * n
            for k in range(phases):
                space = world.make_space(physics, grains, 2, gravity=False)
                a, _ = world.add_grain(space, grains, 0.0, 0.0, 0.0, 0.0)
                x0 = n[0] * d + 0.5 * d + v_rel * dt * (k / phases)
                bb, _ = world.add_grain(space, grains, x0, b, -v_rel, 0.0)
                for _ in range(int(2.0 * d / (v_rel * dt)) + 20):
                    space.step(dt)
                err = max(
                    float(np.hypot(*(np.array(a.velocity) - exact_a))),
                    float(np.hypot(*(np.array(bb.velocity) - exact_b))),
                )
                worst = max(worst, err / v_rel)
    return worst
