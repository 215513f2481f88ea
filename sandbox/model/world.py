"""The one module that turns geometry and settings into pymunk objects.

SI units throughout (metres, seconds, kilograms), in the chute plane: ``x``
across, ``y`` down the chute, gravity ``g sin(incline)`` along ``+y``.

Restitution is set per contact on the arbiter in ``pre_solve`` handlers, one
per pair of grain types and one per grain type with the walls (a single type:
one grain-grain and one grain-wall handler): Chipmunk would otherwise
use the product of the two shapes' elasticities, which is not what users
configure. Shapes carry elasticity 0, so a contact that no handler reached
would show up as a dead stop in the restitution tests.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pymunk
import pymunk.batch
from numpy.typing import NDArray

from ..config import GrainConfig, Mixture, PhysicsConfig
from ..geometry import Chute

GRAIN = 1
"""Collision type of the first grain type's shapes."""
WALL = 2
"""Collision type of every wall segment."""
_MORE_TYPES = 100
"""Grain type k > 0 has collision type ``_MORE_TYPES + k``."""


def collision_type(type_index: int) -> int:
    """The collision type of grain type ``type_index`` (0: the first)."""
    return GRAIN if type_index == 0 else _MORE_TYPES + type_index


def type_index_of(shape: pymunk.Shape) -> int:
    """The grain type of a grain's shape (inverse of :func:`collision_type`)."""
    ct = int(shape.collision_type)
    return 0 if ct == GRAIN else ct - _MORE_TYPES


GRAIN_CATEGORY = 0b01
WALL_CATEGORY = 0b10
"""Shape-filter categories, so that queries can ask for grains only; every pair
still collides (the masks are all ones)."""
_GRAINS_ONLY = pymunk.ShapeFilter(mask=GRAIN_CATEGORY)


def place_is_free(space: pymunk.Space, x: float, y: float, reach_m: float) -> bool:
    """No grain (walls are not asked) lies within ``reach_m`` of the point (x, y)."""
    return space.point_query_nearest((x, y), reach_m, _GRAINS_ONLY) is None


APPROACH_LO = 1e-4
APPROACH_BINS = 200
_APPROACH_STEP = math.log(1e2 / APPROACH_LO) / APPROACH_BINS
"""Approach speeds are counted in 200 log-spaced bins from 1e-4 to 100 m/s."""


class Contacts:
    """What the restitution handlers saw: the deepest overlap of any contact (metres) and
    the fastest normal approach of a pair as it met (m/s).

    The handlers run only for touching pairs (a few thousand calls in a default
    run), so reading the contact depths there is nearly free.
    """

    def __init__(
        self, e: float, mu: float = 0.0, touching_normal: bool = False, dt: float = 0.0
    ) -> None:
        self.e = e
        self.mu = mu
        self.touching_normal = touching_normal
        """Disk-disk pairs: turn each new contact's normal to where the disks touched."""
        self.dt = dt
        self.coef = 1.0
        """This step over the last (Chipmunk's ``dt_coef``; 0 at the first step), set by
        :func:`set_step`; 1 leaves the warm start as Chipmunk does it."""
        self.max_depth_m = 0.0
        self.max_approach_m_s = 0.0
        self.approaches = np.zeros(APPROACH_BINS + 2, dtype=np.int64)  # a histogram
        self.calls = 0

    def count_approach(self, w: float) -> None:
        """Add one approach speed (m/s) to the log-spaced histogram."""
        k = int(math.log(w / APPROACH_LO) / _APPROACH_STEP) + 1 if w > APPROACH_LO else 0
        self.approaches[min(k, APPROACH_BINS + 1)] += 1

    def approach_quantile(self, q: float) -> float:
        """The ``q`` quantile of the approach speeds (upper bin edge: 7% resolution)."""
        total = int(self.approaches.sum())
        if total == 0:
            return 0.0
        k = int(np.searchsorted(np.cumsum(self.approaches), q * total))
        return APPROACH_LO * math.exp(_APPROACH_STEP * k)


def _touching_normal(arbiter: pymunk.Arbiter, dt: float) -> None:
    """Turn a new disk-disk contact's normal to where the disks touched.

    Chipmunk finds a contact only once the disks overlap, up to ``v_rel dt`` deep,
    and takes the normal along the line of centres there: off by an angle of order
    ``v_rel dt / d`` in an oblique impact, which makes the rebound first-order wrong
    in the step. The disks moved in a straight line over the step (positions are
    integrated with the velocities Chipmunk still holds in ``pre_solve``, and gravity
    moves both alike), so the touching instant is ``tau`` back along the relative
    velocity ``w``, where ``|r - w tau| = reach``, and the normal there is
    ``(r - w tau) / reach``: the rebound is then the hard-disk law's to round-off.
    Pairs that overlapped before this step (``tau > dt``) keep Chipmunk's normal."""
    sa, sb = arbiter.shapes
    a, b = arbiter.bodies
    reach = sa.radius + sb.radius  # disks: the sum of the two radii
    rx, ry = b.position.x - a.position.x, b.position.y - a.position.y
    wx, wy = b.velocity.x - a.velocity.x, b.velocity.y - a.velocity.y
    rw, ww, rr = rx * wx + ry * wy, wx * wx + wy * wy, rx * rx + ry * ry
    if rw >= 0 or ww == 0 or rr >= reach * reach:
        return
    tau = (rw + math.sqrt(rw * rw + ww * (reach * reach - rr))) / ww
    if not 0 < tau <= dt:
        return
    nx, ny = (rx - wx * tau) / reach, (ry - wy * tau) / reach
    ps = arbiter.contact_point_set
    ps.normal = pymunk.Vec2d(nx, ny)
    # the contact points with it: on each disk's outline along the normal, so that the
    # impulse passes through both centres (points left where Chipmunk put them would
    # put a lever arm under it and spin the disks)
    p = ps.points[0]
    p.point_a = a.position + pymunk.Vec2d(nx, ny) * sa.radius
    p.point_b = b.position - pymunk.Vec2d(nx, ny) * sb.radius
    arbiter.contact_point_set = ps


def _exact_warm_start(arbiter: pymunk.Arbiter, k: float) -> None:
    """Make the warm start of a contact that persists from the last step exactly its
    last impulse, whatever the step: apply ``k = 1 - dt/dt_prev`` of it now.

    Chipmunk warm-starts such a contact with its accumulated impulse times
    ``dt/dt_prev``, but goes on accumulating from the unscaled impulse. When the pair
    parts in this step, the solver's clamp at zero takes back only the unscaled part,
    and ``(dt/dt_prev - 1)`` of the last impulse stays on the bodies: a disk leaving a
    wall at ``e w`` after its impact left at ``e w + 0.02 (1 + e) w`` when the next step
    was 2% longer (on the bent chute, +0.049 m/s on 0.70, a rise of 1.7e-4 of the
    kinetic energy of the last grains on the chute), at ``(1 + e) w`` more when it was
    twice as long, and into the wall when it was half. Applied here, in ``pre_solve``,
    before the warm start, the rebound is ``e w`` whatever the steps (to round-off), and
    a contact that stays closed converges to the same impulse as before. Two contact
    points (polygons) share the arbiter's total, applied at their mean point
    (``docs/theory.md`` §3.5)."""
    j = arbiter.total_impulse  # the last step's, which the warm start re-applies
    if j.x == 0.0 and j.y == 0.0:
        return
    a, b = arbiter.bodies
    points = arbiter.contact_point_set.points
    if not points:
        return
    pa = sum((p.point_a for p in points), pymunk.Vec2d(0.0, 0.0)) / len(points)
    pb = sum((p.point_b for p in points), pymunk.Vec2d(0.0, 0.0)) / len(points)
    if a.body_type == pymunk.Body.DYNAMIC:
        a.apply_impulse_at_world_point(j * k, pa)
    if b.body_type == pymunk.Body.DYNAMIC:
        b.apply_impulse_at_world_point(-j * k, pb)


def set_restitution(arbiter: pymunk.Arbiter, space: pymunk.Space, log: Contacts) -> None:
    """Chipmunk's pre-solve callback: the contact's restitution and friction of its pair
    of materials (``log``), set per contact."""
    arbiter.restitution = log.e
    arbiter.friction = log.mu
    log.calls += 1
    if not arbiter.is_first_contact:
        if log.coef != 1.0:
            _exact_warm_start(arbiter, 1.0 - log.coef)
    else:  # the normal speed at which the pair met
        if log.touching_normal:
            _touching_normal(arbiter, log.dt)
        a, b = arbiter.bodies
        n = arbiter.normal
        w = (b.velocity.x - a.velocity.x) * n.x + (b.velocity.y - a.velocity.y) * n.y
        log.count_approach(abs(w))
        if abs(w) > log.max_approach_m_s:
            log.max_approach_m_s = abs(w)
    for p in arbiter.contact_point_set.points:
        if -p.distance > log.max_depth_m:
            log.max_depth_m = -p.distance


HASH_CELL_SIZES = 4.0
"""The spatial hash's cell, in grain sizes. Chipmunk clears every cell of its table and
inserts each shape into every cell its box touches, each step: with one-size cells a
disk touches about 4 cells, with 4-size cells about 1.6, and a monolayer this dilute
(about 1% of the chute covered) has few shapes per cell to test either way. On the
continuous feed of 10^4 disks/s of ``benchmarks/sandbox_scale.py`` (4300 on the chute)
the mean pymunk step was 1.06 ms with one-size cells and ten cells per planned grain,
about 0.55 ms with this and :data:`HASH_CELLS_PER_GRAIN` (2-8 sizes measured alike);
the four default chutes ran 25-45% faster with the same exit records at seeds 1-5
but one (the bent chute at seed 5). Where many contacts are solved at once Chipmunk's
order follows the hash's cells, so a jam (the narrowing of ``examples/two_chutes.toml``)
or a cluster can come out as a different, equally valid realisation."""
HASH_CELLS_PER_GRAIN = 2
"""Cells of the spatial hash's table per grain in the space at once (the clearing of
every cell each step made pymunk's advice of ten per grain the larger cost)."""


def make_space(
    physics: PhysicsConfig,
    grains: GrainConfig | Mixture,
    n_grains_hint: int,
    *,
    gravity: bool = True,
) -> pymunk.Space:
    """A space with a spatial hash sized to the grains and restitution handlers.

    ``grains``: one grain type, or a mixture; each pair of types (and each type with
    the walls) gets its own handler with its own restitution, so exactly one
    handler writes any contact.

    ``n_grains_hint``: about the most grains in the space at once. The hash cell is
    :data:`HASH_CELL_SIZES` grain sizes (diameter, or rice length) and the table has
    :data:`HASH_CELLS_PER_GRAIN` cells per grain (at least 1000); the default
    bounding-box tree is orders of magnitude slower for thousands of equal grains at
    m/s speeds.
    ``collision_slop`` is a small fraction of the grain size: pymunk's default
    0.1 would be 10 cm in SI units.
    """
    space = pymunk.Space()
    space.gravity = (0.0, physics.g_along_m_s2 if gravity else 0.0)
    mix = grains if isinstance(grains, Mixture) else Mixture((grains,), physics)
    space.iterations = physics.iterations or (30 if mix.rice else 10)  # 0: by shape
    space.collision_slop = physics.collision_slop_fraction * mix.thin_m
    space.use_spatial_hash(
        HASH_CELL_SIZES * mix.size_m, max(1000, HASH_CELLS_PER_GRAIN * n_grains_hint)
    )
    names = mix.names
    logs: dict[tuple[str, str], Contacts] = {}
    for i, a in enumerate(names):
        for j in range(i, len(names)):
            b = names[j]
            disks = physics.touching_normal and not (mix.types[i].rice or mix.types[j].rice)
            logs[(a, b)] = Contacts(
                mix.restitution(a, b), physics.friction_grain_grain, disks, physics.dt_s
            )
            space.on_collision(
                collision_type(i), collision_type(j), pre_solve=set_restitution, data=logs[(a, b)]
            )
    for i, a in enumerate(names):
        logs[(a, "wall")] = Contacts(mix.restitution(a, "wall"), physics.friction_grain_wall)
        space.on_collision(
            collision_type(i), WALL, pre_solve=set_restitution, data=logs[(a, "wall")]
        )
    space.contact_logs = logs  # type: ignore[attr-defined]  # read back by the run
    return space


def set_step(space: pymunk.Space, dt: float) -> None:
    """The step the next ``space.step`` takes, for the handlers of a space made by
    :func:`make_space`: the touching-normal correction's ``dt``, and the ratio to the
    last step for the exact warm start (:func:`_exact_warm_start`). A step that does
    not change costs a comparison."""
    last = space.current_time_step
    coef = dt / last if last > 0 else 0.0
    if getattr(space, "step_dt", None) != dt or getattr(space, "step_coef", None) != coef:
        space.step_dt = dt  # type: ignore[attr-defined]
        space.step_coef = coef  # type: ignore[attr-defined]
        for log in pair_logs(space).values():
            log.dt = dt
            log.coef = coef


def pair_logs(space: pymunk.Space) -> dict[tuple[str, str], Contacts]:
    """Each handler's log of a space made by :func:`make_space`, keyed by the pair of
    type names (``(a, "wall")`` for walls)."""
    return dict(getattr(space, "contact_logs", {}))


def contact_logs(space: pymunk.Space) -> tuple[Contacts, Contacts]:
    """All grain-grain and all grain-wall contacts, each pooled over the grain types
    (one type: the handlers' own logs, which go on counting; a mixture: a copy
    pooled now)."""
    pooled = []
    for wall in (False, True):
        logs = [c for (_, b), c in pair_logs(space).items() if (b == "wall") == wall]
        if len(logs) == 1:
            pooled.append(logs[0])
            continue
        out = Contacts(math.nan)
        for c in logs:
            out.max_depth_m = max(out.max_depth_m, c.max_depth_m)
            out.max_approach_m_s = max(out.max_approach_m_s, c.max_approach_m_s)
            out.approaches += c.approaches
            out.calls += c.calls
        pooled.append(out)
    return pooled[0], pooled[1]


def split_polyline(points: NDArray[np.float64], max_piece_m: float) -> NDArray[np.float64]:
    """Insert vertices so that no piece is longer than ``max_piece_m``.

    Short pieces keep each static segment's bounding box (and so its share of
    the spatial hash) small.
    """
    out = [points[0]]
    for a, b in zip(points[:-1], points[1:], strict=True):
        n = max(1, math.ceil(float(np.hypot(*(b - a))) / max_piece_m))
        for k in range(1, n + 1):
            out.append(a + (b - a) * (k / n))
    return np.array(out)


def add_walls(
    space: pymunk.Space, chute: Chute, grains: GrainConfig | Mixture
) -> list[pymunk.Segment]:
    """Both walls, and any ridges, as chains of zero-radius frictionless segments.

    Neighbouring segments are joined with ``Segment.set_neighbors`` so that a
    grain sliding past a joint does not catch on the crack between pieces.
    """
    shapes: list[pymunk.Segment] = []
    piece = 20.0 * grains.size_m
    for wall in (*chute.walls(), *chute.ridges()):
        pts = split_polyline(wall, piece)
        chain = [
            pymunk.Segment(space.static_body, tuple(a), tuple(b), 0.0)
            for a, b in zip(pts[:-1], pts[1:], strict=True)
        ]
        for i, seg in enumerate(chain):
            prev_pt = tuple(pts[i - 1]) if i > 0 else tuple(pts[i])
            next_pt = tuple(pts[i + 2]) if i + 2 < len(pts) else tuple(pts[i + 1])
            seg.set_neighbors(prev_pt, next_pt)
            seg.friction = 0.0
            seg.elasticity = 0.0
            seg.collision_type = WALL
            seg.filter = pymunk.ShapeFilter(categories=WALL_CATEGORY)
        shapes.extend(chain)
    space.add(*shapes)
    return shapes


def rounded_rect_moment(mass: float, length: float, width: float, r: float) -> float:
    """Moment of inertia about the centroid of a uniform rectangle ``length`` x ``width``
    with corners rounded to radius ``r`` (closed form: two crossed rectangles and four
    quarter disks, each moved by the parallel-axis theorem)."""
    area = length * width - (4.0 - math.pi) * r * r
    sigma = mass / area
    a, b = 0.5 * length - r, 0.5 * width - r  # corner circle centres at (+-a, +-b)
    # the full-length middle band and the two end caps between the corners
    i_band = length * (width - 2 * r) * (length**2 + (width - 2 * r) ** 2) / 12.0
    cap = (length - 2 * r) * r
    i_caps = 2.0 * cap * (((length - 2 * r) ** 2 + r * r) / 12.0 + (b + 0.5 * r) ** 2)
    q = 0.25 * math.pi * r * r  # a quarter disk: about its circle's centre, then moved
    g = 4.0 * r / (3.0 * math.pi)  # its centroid's offset from that centre, along x and y
    i_quarter = q * r * r / 2.0 - q * 2.0 * g * g + q * ((a + g) ** 2 + (b + g) ** 2)
    return sigma * (i_band + i_caps + 4.0 * i_quarter)


def rice_vertices(grains: GrainConfig, scale: float = 1.0) -> list[tuple[float, float]]:
    """The core rectangle of a rice grain in its body frame (long axis along x); the
    shape is this rectangle rounded by ``corner_radius_m``."""
    a = 0.5 * scale * grains.length_m - scale * grains.corner_radius_m
    b = 0.5 * scale * grains.width_m - scale * grains.corner_radius_m
    return [(-a, -b), (a, -b), (a, b), (-a, b)]


def add_grain(
    space: pymunk.Space,
    grains: GrainConfig,
    x: float,
    y: float,
    u: float,
    v: float,
    scale: float = 1.0,
    angle: float = 0.0,
    type_index: int = 0,
) -> tuple[pymunk.Body, pymunk.Shape]:
    """One frictionless grain at ``(x, y)`` moving at ``(u, v)`` m/s, ``scale`` times the
    nominal size; a rice grain's long axis at ``angle`` radians from the x axis;
    ``type_index``: its index among the mixture's grain types (``grains`` is that type)."""
    m = grains.mass_nominal_kg * scale * scale
    shape: pymunk.Shape
    if grains.rice:
        r = scale * grains.corner_radius_m
        body = pymunk.Body(
            m, rounded_rect_moment(m, scale * grains.length_m, scale * grains.width_m, r)
        )
        shape = pymunk.Poly(body, rice_vertices(grains, scale), radius=r)
        body.angle = angle
    else:
        r = 0.5 * scale * grains.diameter_m
        body = pymunk.Body(m, pymunk.moment_for_circle(m, 0.0, r))
        shape = pymunk.Circle(body, r)
    body.position = (x, y)
    body.velocity = (u, v)
    shape.friction = 0.0
    shape.elasticity = 0.0
    shape.collision_type = collision_type(type_index)
    shape.filter = pymunk.ShapeFilter(categories=GRAIN_CATEGORY)
    space.add(body, shape)
    return body, shape


def add_disk(
    space: pymunk.Space, grains: GrainConfig, x: float, y: float, u: float, v: float
) -> tuple[pymunk.Body, pymunk.Shape]:
    """One frictionless grain of nominal size at ``(x, y)`` moving at ``(u, v)`` m/s."""
    return add_grain(space, grains, x, y, u, v)


def remove(space: pymunk.Space, *objects: Any) -> None:
    """Take bodies and shapes out of the space."""
    space.remove(*objects)


_FIELDS = (
    pymunk.batch.BodyFields.BODY_ID
    | pymunk.batch.BodyFields.POSITION
    | pymunk.batch.BodyFields.VELOCITY
    | pymunk.batch.BodyFields.ANGLE
    | pymunk.batch.BodyFields.ANGULAR_VELOCITY
)
_LAYOUT = pymunk.batch.get_body_layout(_FIELDS)
_INT_STRIDE, _FLOAT_STRIDE = _LAYOUT.int_stride, _LAYOUT.float_stride  # (properties: slow)
_ID_COLUMN = _LAYOUT[pymunk.batch.BodyFields.BODY_ID][0]
_COLUMNS = [
    _LAYOUT[pymunk.batch.BodyFields.POSITION][0],
    _LAYOUT[pymunk.batch.BodyFields.POSITION][0] + 1,
    _LAYOUT[pymunk.batch.BodyFields.VELOCITY][0],
    _LAYOUT[pymunk.batch.BodyFields.VELOCITY][0] + 1,
    _LAYOUT[pymunk.batch.BodyFields.ANGLE][0],
    _LAYOUT[pymunk.batch.BodyFields.ANGULAR_VELOCITY][0],
]


class Resistance:
    """Base sliding friction and air drag on every grain, applied after each step as
    exact solutions of their own parts over the step (operator splitting):
    the speed falls by ``decel dt`` (not below 0), then drag takes ``s`` to
    ``s / (1 + lambda s dt)``; the direction of motion is kept. Velocities go in and
    out through ``pymunk.batch``."""

    def __init__(self, decel_m_s2: float, drag_per_m: float) -> None:
        self.decel = decel_m_s2
        self.drag = drag_per_m
        self._get = pymunk.batch.Buffer()
        self._set = pymunk.batch.Buffer()

    def apply(self, space: pymunk.Space, dt: float) -> None:
        self._get.clear()
        pymunk.batch.get_space_bodies(space, pymunk.batch.BodyFields.VELOCITY, self._get)
        v = np.frombuffer(self._get.float_buf(), dtype=np.float64).reshape(-1, 2)
        speed = np.hypot(v[:, 0], v[:, 1])
        new = np.maximum(speed - self.decel * dt, 0.0)
        if self.drag:
            new = new / (1.0 + self.drag * new * dt)
        factor = np.divide(new, speed, out=np.zeros_like(speed), where=speed > 0)
        out = np.ascontiguousarray(v * factor[:, None])  # the static body stays at rest
        self._set.set_float_buf(out.ravel())
        pymunk.batch.set_space_bodies(space, pymunk.batch.BodyFields.VELOCITY, self._set)


def resistance(physics: PhysicsConfig) -> Resistance | None:
    """The base friction and drag of ``physics``, or None when both are off."""
    if physics.base_decel_m_s2 == 0 and physics.drag_per_m == 0:
        return None
    return Resistance(physics.base_decel_m_s2, physics.drag_per_m)


class BodyReader:
    """Reads every dynamic body's state in one call through ``pymunk.batch``."""

    def __init__(self) -> None:
        self._buffer = pymunk.batch.Buffer()

    def read(self, space: pymunk.Space) -> tuple[NDArray[np.uintp], NDArray[np.float64]]:
        """Ids, shape (n,), and states, shape (n, 6): x, y, vx, vy, angle, omega,
        of every dynamic body."""
        self._buffer.clear()
        pymunk.batch.get_space_bodies(space, _FIELDS, self._buffer)
        floats = np.frombuffer(self._buffer.float_buf(), dtype=np.float64)
        ids = np.frombuffer(self._buffer.int_buf(), dtype=np.uintp)
        ids = ids.reshape(-1, _INT_STRIDE)[:, _ID_COLUMN]
        states = floats.reshape(-1, _FLOAT_STRIDE)[:, _COLUMNS]
        # get_space_bodies also lists the static body the walls hang on, after the
        # dynamic ones (Chipmunk keeps them in separate arrays): sliced off, else cut
        # out by position (a boolean mask over the rows costs four times as much)
        static = space.static_body.id
        if len(ids) and ids[-1] == static and np.count_nonzero(ids == static) == 1:
            return ids[:-1].copy(), states[:-1]
        at = np.flatnonzero(ids == static)
        return np.delete(ids, at), np.delete(states, at, axis=0)
