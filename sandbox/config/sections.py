"""The sections of an experiment's configuration: frozen, keyword-only dataclasses,
each checked in ``__post_init__`` (``[physics]``, ``[grains]`` and
``[[grain_types]]``, ``[feed]``, ``[score]``), and :class:`Mixture`, what the grain
types imply together."""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field

from ..errors import bad
from .values import check_choice, check_int, check_number

MAX_TIME_S = 3600.0
"""The longest a run, a feed, a delay or a scoring start may be: an hour."""
MAX_STEPS = 1e9
"""The most time steps a run may take (t_max_s / dt_s; an adaptive step: at
``dt_max_s``)."""
MAX_LENGTH_M = 100.0
"""The largest length a configuration may give (metres): a chute is a metre or two."""
MAX_SPEED_M_S = 100.0
MIN_MASS_KG = 1e-12
"""The lightest grain pymunk is given (kg): a 10 um particle of water's density."""
MAX_MASS_KG = 10.0
"""The heaviest (kg): far beyond any grain a sorter sorts."""
"""The fastest speed a configuration may give (m/s): grains leave a chute at 4-5 m/s."""


@dataclass(frozen=True, kw_only=True)
class PhysicsConfig:
    """World settings. All contacts are frictionless by default, as in the thesis.

    Restitution is applied per contact on the arbiter (grain-grain and
    grain-wall separately), exactly as configured.
    """

    gravity_m_s2: float = 9.81
    """Gravity (m/s^2); along the chute it is g sin(incline)."""
    incline_deg: float = 60.0
    """The chutes' incline from the horizontal (degrees); a chute's own ``incline_deg``
    overrides it."""
    dt_s: float = 0.0
    """The time step (s). 0: the step adapts to what the grains do, between
    ``dt_min_s`` and ``dt_max_s`` (``docs/theory.md`` §3.5); > 0: this fixed step."""
    dt_min_s: float = 1e-6
    """Adaptive step: the smallest step it may take (s)."""
    dt_max_s: float = 1e-4
    """Adaptive step: the largest step it may take (s)."""
    overlap_fraction: float = 0.01
    """Adaptive step: a contact that forms may overlap by at most this fraction of the
    grains' thinnest extent in its first step (``v_approach dt <= f d``)."""
    iterations: int = 0
    """Contact-solver iterations per step; 0: 10 for disks, 30 for rice (a flat face
    meeting a flat face has two contact points, and with 10 iterations the sequential
    impulses leave the restitution 5e-4 off and a spurious spin; 30 make it exact)."""
    restitution_grain_grain: float = 0.4
    """Coefficient of restitution of two grains meeting, in [0, 1], set on every contact."""
    restitution_grain_wall: float = 0.4
    """Coefficient of restitution of a grain meeting a wall, in [0, 1]."""
    restitution_pairs: dict[str, float] = field(default_factory=dict)
    """Restitution of named pairs of grain types, ``"a-b"`` (or ``"a-wall"``), where
    several types are mixed; a pair not named takes ``restitution_grain_grain`` (or
    ``restitution_grain_wall``)."""
    collision_slop_fraction: float = 0.01
    """Chipmunk's allowed overlap (collision slop), as a fraction of the grain diameter."""
    touching_normal: bool = True
    """Turn each new disk-disk contact's normal (and contact points) to where the disks
    touched, rewound along their relative velocity within the step: the oblique-impact
    error falls from first order in ``v_rel dt / d`` (0.55 v_rel dt / d) to round-off.
    False: Chipmunk's normal at the overlapped position."""
    t_max_s: float = 3.0
    """The longest a chute is simulated (s); a run stops earlier when every grain has left."""
    friction_grain_grain: float = 0.0
    """Coulomb friction coefficient of grain-grain contacts (0: frictionless, the thesis)."""
    friction_grain_wall: float = 0.0
    """Coulomb friction coefficient of grain-wall contacts."""
    base_friction: float = 0.0
    """Sliding friction with the chute's base: a deceleration mu g cos(incline) against
    each grain's velocity (0: off)."""
    air_terminal_speed_m_s: float = 0.0
    """Quadratic air drag dv/dt = -lambda abs(v) v with lambda = g sin(incline) / v_t^2, so
    that a grain sliding freely tends to v_t (thesis 2.32-2.35: ~4.5 m/s); 0: off."""

    def __post_init__(self) -> None:
        check_number("physics.gravity_m_s2", self.gravity_m_s2, lo=0, hi=1000, unit="m/s^2")
        check_number(
            "physics.incline_deg",
            self.incline_deg,
            lo=0,
            hi=90,
            lo_open=True,
            unit="degrees from the horizontal",
        )
        check_number("physics.dt_s", self.dt_s, lo=0, hi=1e-3, unit="seconds; 0 adapts the step")
        check_number(
            "physics.dt_min_s", self.dt_min_s, lo=1e-8, hi=1e-3, unit="seconds, at least 1e-8"
        )
        check_number(
            "physics.dt_max_s",
            self.dt_max_s,
            lo=self.dt_min_s,
            hi=1e-3,
            unit=f"seconds, at least physics.dt_min_s = {self.dt_min_s:g}",
        )
        check_number(
            "physics.overlap_fraction",
            self.overlap_fraction,
            lo=0,
            hi=0.1,
            lo_open=True,
            unit="fraction of the grain's thinnest extent",
        )
        check_int("physics.iterations", self.iterations, lo=0, hi=1000)
        if not isinstance(self.restitution_pairs, dict):
            raise bad("physics.restitution_pairs", self.restitution_pairs, 'a table of "a-b" = e')
        values = {
            **{n: getattr(self, n) for n in ("restitution_grain_grain", "restitution_grain_wall")},
            **{f"restitution_pairs.{k}": v for k, v in self.restitution_pairs.items()},
        }
        for name, value in values.items():
            check_number(f"physics.{name}", value, lo=0, hi=1)
            if value > 0.95:
                warnings.warn(
                    f"physics.{name} = {value} is above 0.95: near e = 1 "
                    "a hard-contact solver can gain energy in lasting contacts; check "
                    "energy_gain_relative in summary.json",
                    UserWarning,
                    stacklevel=3,
                )
        check_number(
            "physics.collision_slop_fraction",
            self.collision_slop_fraction,
            lo=0,
            hi=0.1,
            unit="fraction of the grain diameter",
        )
        if not isinstance(self.touching_normal, bool):
            raise bad("physics.touching_normal", self.touching_normal, "true or false")
        check_number(
            "physics.t_max_s", self.t_max_s, lo=0, hi=MAX_TIME_S, lo_open=True, unit="seconds"
        )
        if self.t_max_s / self.dt_most_s > MAX_STEPS:  # adaptive: at its largest step
            which = "physics.dt_s" if self.dt_s > 0 else "physics.dt_max_s"
            raise bad(
                "physics.t_max_s",
                self.t_max_s,
                f"at most {MAX_STEPS:.0e} steps of {which} = {self.dt_most_s:g} s "
                f"({MAX_STEPS * self.dt_most_s:g} s)",
            )
        for name in ("friction_grain_grain", "friction_grain_wall", "base_friction"):
            check_number(f"physics.{name}", getattr(self, name), lo=0, hi=10)
        check_number(
            "physics.air_terminal_speed_m_s",
            self.air_terminal_speed_m_s,
            lo=0,
            hi=MAX_SPEED_M_S,
            unit="m/s; 0 turns air drag off",
        )
        if 0 < self.air_terminal_speed_m_s < 0.01:  # the drag constant g/v_t^2 overflows
            raise bad("physics.air_terminal_speed_m_s", self.air_terminal_speed_m_s,
                      "0 (no air drag) or at least 0.01 m/s")  # fmt: skip

    @property
    def adaptive(self) -> bool:
        """The step adapts (``dt_s = 0``), or is the fixed ``dt_s``."""
        return self.dt_s == 0

    @property
    def dt_least_s(self) -> float:
        """The smallest step a run may take: ``dt_s``, or ``dt_min_s`` when it adapts."""
        return self.dt_s if self.dt_s > 0 else self.dt_min_s

    @property
    def dt_most_s(self) -> float:
        """The largest step a run may take: ``dt_s``, or ``dt_max_s`` when it adapts."""
        return self.dt_s if self.dt_s > 0 else self.dt_max_s

    @property
    def drag_per_m(self) -> float:
        """lambda of the quadratic drag (1/m), 0 when off."""
        vt = self.air_terminal_speed_m_s
        return self.g_along_m_s2 / (vt * vt) if vt > 0 else 0.0

    @property
    def base_decel_m_s2(self) -> float:
        """The base's sliding-friction deceleration mu g cos(incline)."""
        return self.base_friction * self.gravity_m_s2 * math.cos(math.radians(self.incline_deg))

    @property
    def g_along_m_s2(self) -> float:
        """Gravity along the chute, g sin(incline)."""
        return self.gravity_m_s2 * math.sin(math.radians(self.incline_deg))


@dataclass(frozen=True, kw_only=True)
class GrainConfig:
    """The grains: disks, or rice as rounded rectangles (elongated convex polygons).

    ``shape = "disk"``: disks of ``diameter_m``. ``shape = "rice"``: rectangles
    ``length_m`` x ``width_m`` with corners rounded to ``corner_radius_m`` (0: sharp;
    ``width_m / 2``: a capsule), released with the long axis down the chute, turned
    by a uniform random angle in [-``angle_spread_deg`` / 2, +``angle_spread_deg`` / 2],
    rotation on. ``size_spread`` scales each grain by a uniform random factor in
    [1 - s, 1 + s] (0: all equal). Mass from ``density_kg_m3`` as a 2-D slab of
    ``thickness_m`` (rice ~1036 kg/m^3), or ``mass_kg`` per grain of nominal size
    when > 0 (scaled with the area for other sizes); moment of inertia from the shape.

    Several types can be mixed: ``[grains]`` is the first, named ``name``, and each
    ``[[grain_types]]`` table another with its ``fraction`` of the grains fed (the
    first takes the rest; its own ``fraction`` stays 0).
    """

    name: str = "grain"
    """The grain type's name (the ``type`` column of ``exits.csv``)."""
    fraction: float = 0.0
    """A ``[[grain_types]]`` type's share of the feed; ``[grains]`` takes what the others leave
    (its own is 0)."""
    shape: str = "disk"
    """``"disk"`` or ``"rice"`` (a rounded rectangle)."""
    diameter_m: float = 1e-3
    """A disk's diameter (m)."""
    length_m: float = 6e-3
    """A rice grain's length (m)."""
    width_m: float = 2.5e-3
    """A rice grain's width (m)."""
    corner_radius_m: float = 5e-4
    """The radius of a rice grain's rounded corners (m)."""
    angle_spread_deg: float = 0.0
    """Rice: each released grain turned at random by up to half this from the chute's direction
    (degrees)."""
    size_spread: float = 0.0
    """Each grain's size scaled by a factor uniform in [1 - s, 1 + s]."""
    density_kg_m3: float = 1000.0
    """The grains' density (kg/m^3), with ``thickness_m`` their mass."""
    thickness_m: float = 1e-3
    """The grains' thickness normal to the chute (m), for their mass."""
    mass_kg: float = 0.0
    """A grain's mass (kg); 0: from the density and the thickness."""

    def __post_init__(self) -> None:
        if not (
            isinstance(self.name, str)
            and self.name.replace("_", "").isalnum()
            and self.name.isascii()
            and len(self.name) <= 64
            and self.name != "wall"
        ):
            raise bad(
                "grains.name",
                self.name,
                "a name of letters, digits and _, at most 64 long, other than 'wall'",
            )
        check_number(
            "grains.fraction", self.fraction, lo=0, hi=1, lo_open=False, unit="of the feed"
        )
        check_choice("grains.shape", self.shape, ("disk", "rice"))
        for key in ("diameter_m", "length_m", "width_m"):
            check_number(
                f"grains.{key}",
                getattr(self, key),
                lo=1e-5,
                hi=0.1,
                unit="metres: a food grain is 0.01 mm to 10 cm",
            )
        size = self.length_m if self.shape == "rice" else self.diameter_m
        if size >= 0.02:
            key = "length_m" if self.shape == "rice" else "diameter_m"
            warnings.warn(
                f"grains.{key} = {size:g} is {1e3 * size:g} mm: lengths are in metres (rice "
                "is about 0.006 m long)",
                UserWarning,
                stacklevel=4,
            )
        if self.width_m > self.length_m:
            raise bad("grains.width_m", self.width_m, f"at most grains.length_m ({self.length_m})")
        check_number(
            "grains.corner_radius_m",
            self.corner_radius_m,
            lo=0,
            hi=0.5 * self.width_m,
            unit="metres, at most half of grains.width_m",
        )
        check_number("grains.angle_spread_deg", self.angle_spread_deg, lo=0, hi=360, unit="degrees")
        check_number("grains.size_spread", self.size_spread, lo=0, hi=0.5, unit="fraction")
        if self.size_spread == 0.5:
            raise bad("grains.size_spread", 0.5, "a fraction in [0, 0.5)")
        check_number("grains.density_kg_m3", self.density_kg_m3, lo=0, lo_open=True, unit="kg/m^3")
        check_number("grains.thickness_m", self.thickness_m, lo=0, lo_open=True, unit="metres")
        check_number("grains.mass_kg", self.mass_kg, lo=0, unit="kg per grain; 0: from density")
        self._check_mass()

    def _check_mass(self) -> None:
        """The mass pymunk is given, of the smallest and the largest grain, finite and in
        the contact solver's range: an infinite mass aborts Chipmunk, a subnormal one
        trips its assertions (checked here, before any world is built)."""
        m = self.mass_nominal_kg
        low, high = m * (1.0 - self.size_spread) ** 2, m * (1.0 + self.size_spread) ** 2
        if math.isfinite(high) and MIN_MASS_KG <= low and high <= MAX_MASS_KG:
            return
        key = "grains.mass_kg" if self.mass_kg else "grains.density_kg_m3"
        given = self.mass_kg if self.mass_kg else self.density_kg_m3
        made = "" if self.mass_kg else " with grains.thickness_m and the grain's area"
        raise bad(key, given, f"a grain of {MIN_MASS_KG:g} to {MAX_MASS_KG:g} kg{made} (this "
                  f"one weighs {m:.3g} kg)")  # fmt: skip

    @property
    def rice(self) -> bool:
        return self.shape == "rice"

    @property
    def size_m(self) -> float:
        """The largest extent of a nominal grain (diameter or length)."""
        return self.length_m if self.rice else self.diameter_m

    @property
    def thin_m(self) -> float:
        """The smallest extent of the smallest grain: what a wall must not let through
        in one step, and the scale of contact overlaps."""
        return (self.width_m if self.rice else self.diameter_m) * (1.0 - self.size_spread)

    @property
    def reach_m(self) -> float:
        """Half the largest extent of the largest grain: no part is further from the centre."""
        return 0.5 * self.size_m * (1.0 + self.size_spread)

    @property
    def area_m2(self) -> float:
        """Area of a nominal grain in the chute plane."""
        if self.rice:
            r = self.corner_radius_m
            return self.length_m * self.width_m - (4.0 - math.pi) * r * r
        return math.pi * (0.5 * self.diameter_m) ** 2

    @property
    def radius_m(self) -> float:
        """The disk radius (for rice: the radius of a disk of the same area, used by the
        collateral and clustering measures, which treat grains as disks)."""
        return 0.5 * self.diameter_m if not self.rice else math.sqrt(self.area_m2 / math.pi)

    @property
    def mass_nominal_kg(self) -> float:
        """Mass of a grain of nominal size."""
        return self.mass_kg or self.density_kg_m3 * self.area_m2 * self.thickness_m


@dataclass(frozen=True, kw_only=True)
class FeedConfig:
    """Grains entering on a line across the top of the chute.

    ``kind = "batches"`` (thesis ch. 3): each batch is a line at depth
    ``spawn_y_m`` with centres ``spacing_m`` apart, centred between the walls,
    ``delay_s`` after the previous one. ``kind = "continuous"`` (a vibrator
    tray): grains arrive at random times (a Poisson stream of
    ``rate_grains_s``, or ``rate_t_h`` tonnes per hour of grains of the
    configured mass) at a random free place of that line, for ``duration_s``
    (0: until ``physics.t_max_s``); a place is free when no grain overlaps it.
    Horizontal speeds are random
    (``uniform`` on [-A, A], ``normal`` with standard deviation A) or periodic
    (``cosine``: A cos(2 pi x / ``u_wavelength_m``), x from the line's first
    grain, thesis App. B; ``thesis``: (-1)^i A sin(x_i), thesis ch. 3), A =
    ``u_fluctuation_m_s``; downward speeds are ``v_mean_m_s`` plus a
    uniform [0, ``v_fluctuation_m_s``] part (never up the chute).
    """

    kind: str = "batches"
    """``"batches"`` (lines of grains released together) or ``"continuous"`` (a stream at a
    rate)."""
    batches: int = 16
    """Batch lines released, ``delay_s`` apart."""
    count: int = 0
    """Grains per batch line, centred ``spacing_m`` apart; 0 fills the line (with
    ``equal_throughput``, the shortest line of the experiment's chutes)."""
    equal_throughput: bool | str = True
    """How the chutes' feed rates are made equal
    (:data:`sandbox.config.feedline.THROUGHPUT_RULES`):
    ``"per_chute"`` (or ``true``): every chute fed the same grains per second (batches:
    as many grains a line as the narrowest inlet takes, with ``count = 0``);
    ``"per_width"``: the same grains per second per metre of inlet width (the rates
    and counts configured are the first chute's, each other chute's scaled by its inlet
    width, so a sorter's width is compared at one load); ``false``: not made equal
    (each batch line filled, so a narrow inlet is fed less)."""
    spacing_m: float = 2e-3
    """The distance between neighbouring grains on a batch line (m)."""
    delay_s: float = 0.02
    """The time between two batch lines (s)."""
    spawn_y_m: float = 2e-3
    """How far down the chute the feed line is (m)."""
    u_distribution: str = "uniform"
    """The across-chute inlet speeds: ``"uniform"``, ``"normal"``, ``"cosine"`` (thesis App. B)
    or ``"thesis"``."""
    u_fluctuation_m_s: float = 0.1
    """The spread of the across-chute inlet speeds (m/s)."""
    u_wavelength_m: float = 0.004
    """Wavelength of the ``cosine`` feed (thesis App. B: m grain spacings)."""
    v_mean_m_s: float = 0.0
    """The mean down-chute inlet speed (m/s)."""
    v_fluctuation_m_s: float = 0.1
    """The spread of the down-chute inlet speeds: uniform on [0, this] above the mean (m/s)."""
    rate_grains_s: float = 0.0
    """Continuous feed: grains per second (or give ``rate_t_h``)."""
    rate_t_h: float = 0.0
    """Continuous feed: tonnes per hour, turned into grains/s with the grain mass."""
    duration_s: float = 0.0
    """Continuous feed: how long grains enter (0: until ``physics.t_max_s``)."""

    def __post_init__(self) -> None:
        check_choice("feed.kind", self.kind, ("batches", "continuous"))
        check_number(
            "feed.rate_grains_s", self.rate_grains_s, lo=0, hi=1e8, unit="grains per second"
        )
        check_number("feed.rate_t_h", self.rate_t_h, lo=0, hi=1e4, unit="tonnes per hour")
        check_number("feed.duration_s", self.duration_s, lo=0, hi=MAX_TIME_S, unit="seconds")
        if self.kind == "continuous" and (self.rate_grains_s > 0) == (self.rate_t_h > 0):
            raise bad(
                "feed.rate_grains_s",
                self.rate_grains_s,
                "a rate > 0 in exactly one of feed.rate_grains_s and feed.rate_t_h "
                f"(feed.rate_t_h = {self.rate_t_h}) for a continuous feed",
            )
        check_int("feed.batches", self.batches, lo=1, hi=10_000)
        check_int("feed.count", self.count, lo=0)
        if not isinstance(self.equal_throughput, bool) and (
            not isinstance(self.equal_throughput, str)
            or self.equal_throughput not in ("per_chute", "per_width")
        ):
            raise bad(
                "feed.equal_throughput",
                self.equal_throughput,
                'one of "per_chute", "per_width", true (per_chute) or false',
            )

        check_number(
            "feed.spacing_m", self.spacing_m, lo=0, hi=MAX_LENGTH_M, lo_open=True, unit="metres"
        )
        check_number(
            "feed.delay_s", self.delay_s, lo=0, hi=MAX_TIME_S, lo_open=True, unit="seconds"
        )
        check_number(
            "feed.spawn_y_m", self.spawn_y_m, lo=0, hi=MAX_LENGTH_M, lo_open=True, unit="metres"
        )
        check_choice(
            "feed.u_distribution", self.u_distribution, ("uniform", "normal", "cosine", "thesis")
        )
        check_number(
            "feed.u_wavelength_m", self.u_wavelength_m, lo=1e-5, hi=MAX_LENGTH_M,
            unit="metres",
        )  # fmt: skip
        for key in ("u_fluctuation_m_s", "v_mean_m_s", "v_fluctuation_m_s"):
            check_number(f"feed.{key}", getattr(self, key), lo=0, hi=MAX_SPEED_M_S, unit="m/s")

    @property
    def throughput_rule(self) -> str:
        """``"per_chute"``, ``"per_width"`` or ``"none"``: what ``equal_throughput``
        says (``true`` is ``"per_chute"``, ``false`` ``"none"``)."""
        if isinstance(self.equal_throughput, str):
            return self.equal_throughput
        return "per_chute" if self.equal_throughput else "none"


@dataclass(frozen=True, kw_only=True)
class ScoreConfig:
    """How exit records become line-scan images and scores (docs/theory.md §3.6, §4).

    The recorded time span of each chute is cut into ``frames`` equal images
    (the thesis's D trials); each image is ``exit width x (scan speed x frame
    duration)``, with the scan speed the chute's mean exit speed unless
    ``scan_speed_m_s`` is set. Boxes of about ``box_m`` tile each image exactly.
    Rice is scored by its outlines (collateral hits, hard-core null, touching groups).
    """

    frames: int = 20
    """Line-scan images the recorded span is cut into (the thesis's D trials)."""
    box_m: float = 0.01
    """The box size of the box counts (m): about this, tiling each image exactly."""
    scan_speed_m_s: float = 0.0
    """The line-scan's speed (m/s); 0: the grains' mean exit speed."""
    t_start_s: float = 0.0
    """Exits before this time are not scored (the start-up of a continuous feed)."""
    touch_gap_m: float = 1e-4
    """Grains whose outlines are closer than this in the image count as touching (about
    a camera pixel: the camera sees them as one blob)."""

    def __post_init__(self) -> None:
        check_int("score.frames", self.frames, lo=2, hi=1000)
        check_number(
            "score.box_m", self.box_m, lo=1e-4, hi=MAX_LENGTH_M,
            unit="metres; boxes finer than 0.1 mm, a camera pixel, resolve nothing",
        )  # fmt: skip
        check_number(
            "score.scan_speed_m_s",
            self.scan_speed_m_s,
            lo=0,
            hi=MAX_SPEED_M_S,
            unit="m/s; 0 means the chute's mean exit speed",
        )
        check_number("score.t_start_s", self.t_start_s, lo=0, hi=MAX_TIME_S, unit="seconds")
        check_number("score.touch_gap_m", self.touch_gap_m, lo=0, hi=0.1, unit="metres")
