"""Chute geometries in the chute plane, in metres; pure geometry, no pymunk.

Coordinates: ``x`` across the chute, ``y`` down the chute (along the incline),
the inlet at ``y = 0`` and the exit line at ``y = length_m``. Each wall is a
polyline ``x(y)`` with ``y`` strictly increasing from 0 to ``length_m``, so a
point's side of a wall is found by interpolation. The shapes follow thesis
Figs. 3.14-3.16 (docs/theory.md §3.4): straight; widening (narrow inlet,
wider below: only half as many grains fit at the top); tapered (narrows part
way down); bent (a dog-leg: both walls shift sideways over a sloped stretch).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar

import numpy as np
from numpy.typing import NDArray

from .errors import bad, check_name

Polyline = NDArray[np.float64]


def _number(value: object) -> bool:
    """A finite int or float; a boolean is not a number here."""
    return isinstance(value, int | float) and not isinstance(value, bool) and np.isfinite(value)


MAX_SIZE_M = 100.0
"""The largest length or width of a chute (metres): real chutes are a metre or two, and
a few kilometres would take gigabytes to check."""
SORTER_MAX_M = 5.0
"""The longest or widest a sorter's chute can be (metres): a chute beyond it is refused
unless it says ``large = true`` (a width of 40 is far likelier 40 mm than 40 m)."""
MAX_VERTICES = 10_000
"""The most vertices a polyline wall may have."""
MAX_CHANNELS = 1000


def _positive(name: str, value: float) -> None:
    if not (_number(value) and 0 < value <= MAX_SIZE_M):
        raise bad(name, value, f"a finite number > 0 and <= {MAX_SIZE_M:g} (metres)")


def _ordered(
    prefix: str, start_name: str, start: float, end_name: str, end: float, length: float
) -> None:
    _positive(f"{prefix}.length_m", length)
    for name, value in ((start_name, start), (end_name, end)):
        if not _number(value):
            raise bad(f"{prefix}.{name}", value, "a finite number (metres down the chute)")
    if not 0 < start < end < length:
        raise bad(
            f"{prefix}.{start_name}",
            start,
            f"need 0 < {start_name} < {end_name} ({end}) < length_m ({length})",
        )


@dataclass(frozen=True, kw_only=True)
class Chute:
    """Base class: a chute is its two wall polylines and its exit line.

    Subclasses set ``kind`` and build the walls in ``walls()``.
    """

    kind: ClassVar[str] = ""
    name: str = ""
    """Name in outputs; empty means the kind's name."""
    length_m: float = 1.0
    """The length of the chute, from the top to the exit line (m)."""
    incline_deg: float | None = None
    """The chute's incline (degrees from the horizontal); None: ``physics.incline_deg``,
    the experiment's. Chutes of different inclines stand side by side in one run."""
    large: bool = False
    """Allow a chute longer or wider than :data:`SORTER_MAX_M` (up to
    :data:`MAX_SIZE_M`): such sizes are refused otherwise, as a likely unit mistake."""

    def __post_init__(self) -> None:
        if self.name == "":
            object.__setattr__(self, "name", self.kind)  # unnamed chutes go by their kind
        check_name(f"chutes.{self.kind}.name", self.name)  # it goes into file names
        if not isinstance(self.large, bool):
            raise bad(f"chutes.{self.name}.large", self.large, "true or false")
        inc = self.incline_deg
        if inc is not None and not (_number(inc) and 0 < inc <= 90):
            raise bad(f"chutes.{self.name}.incline_deg", inc,
                      "a finite number > 0 and <= 90 (degrees from the horizontal)")  # fmt: skip
        _positive(f"chutes.{self.name}.length_m", self.length_m)
        self._check()
        left, right = self.walls()
        span = float(max(right[:, 0].max(), left[:, 0].max()) - min(left[:, 0].min(), 0.0))
        across = "width_m" if hasattr(self, "width_m") else "walls' span"
        for key, value in (("length_m", float(self.length_m)), (across, span)):
            if value > SORTER_MAX_M and not self.large:
                raise bad(
                    f"chutes.{self.name}.{key}", round(value, 12),
                    f"at most {SORTER_MAX_M:g} metres for a sorter's chute (lengths are in "
                    "metres: a sorter's chute is about 0.3 m wide and 1 m long); set "
                    f"chutes.{self.name}.large = true if you mean {value:g} m",
                )  # fmt: skip
        if np.any(right[:, 0] - np.interp(right[:, 1], left[:, 1], left[:, 0]) <= 0) or np.any(
            np.interp(left[:, 1], right[:, 1], right[:, 0]) - left[:, 0] <= 0
        ):
            raise bad(
                f"chutes.{self.name}", "walls", "the left wall must stay left of the right wall"
            )

    def _check(self) -> None:
        """The kind's own checks, once the name and the length are known to be sound."""

    @property
    def _prefix(self) -> str:
        return f"chutes.{self.name or self.kind}"

    def walls(self) -> tuple[Polyline, Polyline]:
        """Left and right wall polylines, each of shape (k, 2), ``y`` increasing.

        Returns
        -------
        tuple of numpy.ndarray
            The left wall and the right wall.
        """
        raise NotImplementedError

    def ridges(self) -> tuple[Polyline, ...]:
        """Thin internal walls (polylines, ``y`` increasing) dividing the chute; none here.

        Returns
        -------
        tuple of numpy.ndarray
            The ridges, each of shape (k, 2).
        """
        return ()

    def lanes(self, y: float) -> list[tuple[float, float]]:
        """The open intervals of x at depth ``y``: between the walls, split by ridges.

        Parameters
        ----------
        y : float
            The depth below the inlet (metres).

        Returns
        -------
        list of (float, float)
            The lanes' left and right ends, left to right.
        """
        cuts = [float(np.interp(y, r[:, 1], r[:, 0])) for r in self.ridges() if r[0, 1] <= y]
        edges = [float(self.left_x(y)), *sorted(cuts), float(self.right_x(y))]
        return list(zip(edges[:-1], edges[1:], strict=True))

    @property
    def exit_y(self) -> float:
        """Position of the exit line down the chute (metres)."""
        return float(self.length_m)

    def left_x(self, y: NDArray[np.float64] | float) -> NDArray[np.float64]:
        """x of the left wall at depth ``y`` (metres).

        Parameters
        ----------
        y : numpy.ndarray or float
            Depths below the inlet (metres).

        Returns
        -------
        numpy.ndarray
            The wall's x at each depth.
        """
        left, _ = self.walls()
        return np.asarray(np.interp(y, left[:, 1], left[:, 0]))

    def right_x(self, y: NDArray[np.float64] | float) -> NDArray[np.float64]:
        """x of the right wall at depth ``y`` (metres).

        Parameters
        ----------
        y : numpy.ndarray or float
            Depths below the inlet (metres).

        Returns
        -------
        numpy.ndarray
            The wall's x at each depth.
        """
        _, right = self.walls()
        return np.asarray(np.interp(y, right[:, 1], right[:, 0]))

    @property
    def inlet(self) -> tuple[float, float]:
        """x of the left and right walls at the inlet."""
        return float(self.left_x(0.0)), float(self.right_x(0.0))

    @property
    def exit(self) -> tuple[float, float]:
        """x of the left and right walls at the exit line."""
        return float(self.left_x(self.exit_y)), float(self.right_x(self.exit_y))

    @property
    def exit_width_m(self) -> float:
        lo, hi = self.exit
        return hi - lo

    @property
    def inlet_width_m(self) -> float:
        lo, hi = self.inlet
        return hi - lo

    def min_width_m(self) -> float:
        """The narrowest gap between the walls, over all wall vertices.

        Returns
        -------
        float
            The gap (metres).
        """
        left, right = self.walls()
        ys = np.union1d(left[:, 1], right[:, 1])
        return float(np.min(self.right_x(ys) - self.left_x(ys)))


@dataclass(frozen=True, kw_only=True)
class StraightChute(Chute):
    """Parallel walls ``width_m`` apart."""

    kind: ClassVar[str] = "straight"
    width_m: float = 0.3
    """The width between the walls (m)."""

    def _check(self) -> None:
        _positive(f"{self._prefix}.width_m", self.width_m)

    def walls(self) -> tuple[Polyline, Polyline]:
        y = [0.0, self.length_m]
        return (
            np.array([[0.0, y[0]], [0.0, y[1]]]),
            np.array([[self.width_m, y[0]], [self.width_m, y[1]]]),
        )


@dataclass(frozen=True, kw_only=True)
class SymmetricChange(Chute):
    """A chute whose walls slope symmetrically from one width to another between two
    depths: the widening and the tapered chutes, which differ only in which end is the
    narrow one and in their keys' names (:attr:`change_keys`). Each declares its own
    fields, in the order its configuration has always listed them."""

    if TYPE_CHECKING:
        width_m: float  # the full width, a field of each chute
    change_keys: ClassVar[tuple[str, str, str]] = ("", "", "")
    """The keys of the narrow width and of the depths where the change starts and ends."""
    narrow_top: ClassVar[bool] = True
    """The narrow width is the inlet's (widening) rather than the outlet's (tapered)."""

    def _check(self) -> None:
        p = self._prefix
        narrow, start, end = self.change_keys
        _positive(f"{p}.{narrow}", getattr(self, narrow))
        _positive(f"{p}.width_m", self.width_m)
        if getattr(self, narrow) >= self.width_m:
            raise bad(f"{p}.{narrow}", getattr(self, narrow),
                      f"less than width_m ({self.width_m}) for a {self.kind} chute")  # fmt: skip
        _ordered(p, start, getattr(self, start), end, getattr(self, end), self.length_m)

    def walls(self) -> tuple[Polyline, Polyline]:
        """Walls symmetric about ``width_m / 2``, inset by half the difference of the
        widths at the narrow end, sloping straight between the two depths.

        Returns
        -------
        tuple of numpy.ndarray
            The left wall and the right wall.
        """
        narrow, start, end = (getattr(self, k) for k in self.change_keys)
        inset = 0.5 * (self.width_m - narrow)
        top, bottom = (inset, 0.0) if self.narrow_top else (0.0, inset)
        y = [0.0, start, end, self.length_m]
        left = np.column_stack([[top, top, bottom, bottom], y])
        right = np.column_stack([self.width_m - left[:, 0], y])
        return left, right


@dataclass(frozen=True, kw_only=True)
class WideningChute(SymmetricChange):
    """Narrow inlet, widening symmetrically to ``width_m`` between two depths."""

    kind: ClassVar[str] = "widening"
    change_keys: ClassVar[tuple[str, str, str]] = ("top_width_m", "widen_start_m", "widen_end_m")
    narrow_top: ClassVar[bool] = True
    top_width_m: float = 0.15
    """The inlet's width (m)."""
    width_m: float = 0.3
    """The full width, below the widening (m)."""
    widen_start_m: float = 0.3
    """Where the walls start to slope out (m down the chute)."""
    widen_end_m: float = 0.5
    """Where they reach the full width (m)."""


@dataclass(frozen=True, kw_only=True)
class TaperedChute(SymmetricChange):
    """Full-width inlet, narrowing symmetrically to ``outlet_width_m`` part way down."""

    kind: ClassVar[str] = "tapered"
    change_keys: ClassVar[tuple[str, str, str]] = ("outlet_width_m", "taper_start_m",
                                                   "taper_end_m")  # fmt: skip
    narrow_top: ClassVar[bool] = False
    width_m: float = 0.3
    """The inlet's full width (m)."""
    outlet_width_m: float = 0.2
    """The outlet's width (m)."""
    taper_start_m: float = 0.3
    """Where the walls start to slope in (m down the chute)."""
    taper_end_m: float = 0.5
    """Where they reach the outlet's width (m)."""


@dataclass(frozen=True, kw_only=True)
class BentChute(Chute):
    """A dog-leg: both walls shift sideways by ``shift_m`` between two depths.

    A positive shift moves the lower part to the left, so grains falling
    straight down hit the sloping right-hand wall (thesis Fig. 3.15).
    """

    kind: ClassVar[str] = "bent"
    width_m: float = 0.3
    """The width between the walls (m)."""
    shift_m: float = 0.15
    """How far both walls move sideways (m; > 0: to the left)."""
    bend_start_m: float = 0.35
    """Where the bend starts (m down the chute)."""
    bend_end_m: float = 0.55
    """Where it ends (m)."""

    def _check(self) -> None:
        p = self._prefix
        _positive(f"{p}.width_m", self.width_m)
        if not (_number(self.shift_m) and self.shift_m != 0):
            raise bad(f"{p}.shift_m", self.shift_m, "a finite non-zero number (metres)")
        _ordered(p, "bend_start_m", self.bend_start_m, "bend_end_m", self.bend_end_m, self.length_m)

    def walls(self) -> tuple[Polyline, Polyline]:
        s = self.shift_m
        x0 = max(s, 0.0)  # keep x >= 0 everywhere
        y = [0.0, self.bend_start_m, self.bend_end_m, self.length_m]
        left = np.array([[x0, y[0]], [x0, y[1]], [x0 - s, y[2]], [x0 - s, y[3]]])
        right = np.column_stack([left[:, 0] + self.width_m, y])
        return left, right


@dataclass(frozen=True, kw_only=True)
class ChannelledChute(StraightChute):
    """A straight chute divided by thin longitudinal ridges into ``channels`` lanes.

    The industrial alternative the thesis mentions (ch. 1): grains line up
    with the ejectors, at the cost of throughput. The ridges run from
    ``ridge_start_m`` (0: the inlet) to the exit, equally spaced.
    """

    kind: ClassVar[str] = "channelled"
    channels: int = 10
    """Lanes the ridges divide the chute into."""
    ridge_start_m: float = 0.0
    """Where the ridges start (m down the chute)."""

    def _check(self) -> None:
        super()._check()
        p = self._prefix
        if (
            isinstance(self.channels, bool)
            or not isinstance(self.channels, int)
            or not 1 <= self.channels <= MAX_CHANNELS
        ):
            raise bad(f"{p}.channels", self.channels, f"a whole number from 1 to {MAX_CHANNELS}")
        if not (_number(self.ridge_start_m) and 0 <= self.ridge_start_m < self.length_m):
            raise bad(
                f"{p}.ridge_start_m", self.ridge_start_m, f"in [0, length_m = {self.length_m})"
            )

    def ridges(self) -> tuple[Polyline, ...]:
        pitch = self.width_m / self.channels
        return tuple(
            np.array([[k * pitch, self.ridge_start_m], [k * pitch, self.length_m]])
            for k in range(1, self.channels)
        )


@dataclass(frozen=True, kw_only=True)
class PolylineChute(Chute):
    """Any chute: its left and right walls as lists of ``[x, y]`` points (metres).

    Each wall must start at ``y = 0``, end at ``y = length_m`` with ``y``
    strictly increasing, and the right wall must stay right of the left one
    (walls that touch or cross are refused, with the depth where they do).
    """

    kind: ClassVar[str] = "polyline"
    left: tuple[tuple[float, float], ...] = ((0.0, 0.0), (0.0, 1.0))
    """The left wall: points (x, y) down the chute (m)."""
    right: tuple[tuple[float, float], ...] = ((0.3, 0.0), (0.3, 1.0))
    """The right wall: points (x, y) down the chute (m)."""

    def _check(self) -> None:
        p = self._prefix
        for side in ("left", "right"):
            pts = getattr(self, side)
            if isinstance(pts, list | tuple) and len(pts) > MAX_VERTICES:
                raise bad(f"{p}.{side}", f"{len(pts)} points", f"at most {MAX_VERTICES} points")
            try:
                arr = np.asarray(pts, dtype=float)
            except (TypeError, ValueError):
                raise bad(f"{p}.{side}", pts, "a list of [x, y] pairs of numbers") from None
            if (
                arr.ndim != 2
                or arr.shape[1] != 2
                or arr.shape[0] < 2
                or not np.all(np.isfinite(arr))
                or np.any(np.abs(arr) > MAX_SIZE_M)
            ):
                raise bad(
                    f"{p}.{side}",
                    pts,
                    f"a list of at least two finite [x, y] pairs within {MAX_SIZE_M:g} m",
                )
            if arr[0, 1] != 0.0 or abs(arr[-1, 1] - self.length_m) > 1e-12:
                raise bad(
                    f"{p}.{side}", pts, f"must run from y = 0 to y = length_m ({self.length_m})"
                )
            if np.any(np.diff(arr[:, 1]) <= 0):
                raise bad(f"{p}.{side}", pts, "y must increase strictly down the chute")
            object.__setattr__(self, side, tuple((float(a), float(b)) for a, b in arr))
        left, right = self.walls()
        ys = np.union1d(left[:, 1], right[:, 1])
        gap = self.right_x(ys) - self.left_x(ys)
        if np.any(gap <= 0):
            y_bad = float(ys[np.argmax(gap <= 0)])
            raise bad(
                f"{p}.right",
                self.right,
                f"the walls touch or cross at y = {y_bad:g} m: the right wall must stay right "
                "of the left one",
            )

    def walls(self) -> tuple[Polyline, Polyline]:
        return np.array(self.left, dtype=float), np.array(self.right, dtype=float)


MAX_CONTROL_POINTS = 50
"""The most control points a spline wall may have."""


@dataclass(frozen=True, kw_only=True)
class SplineChute(Chute):
    """Walls as smooth curves, for a study to shape: each wall's inward offset from the
    sides of a ``width_m`` frame at equally spaced depths, inlet to exit, joined by a
    monotone cubic (PCHIP: it never overshoots its control points, so a wall stays
    within the frame) and drawn as ``points`` segments.

    ``left_m = [0, 0.02, 0.05]`` puts the left wall at x = 0 at the inlet, 2 cm in at
    half the length and 5 cm in at the exit. Walls that come closer than
    ``min_gap_m`` anywhere are refused: the chute would close.
    """

    kind: ClassVar[str] = "spline"
    width_m: float = 0.3
    """The frame's width (m): offsets are measured in from x = 0 and x = width_m."""
    left_m: tuple[float, ...] = (0.0, 0.0)
    """The left wall's inward offsets (m) at equally spaced depths, inlet to exit."""
    right_m: tuple[float, ...] = (0.0, 0.0)
    """The right wall's inward offsets (m), at the same depths as ``left_m``."""
    min_gap_m: float = 0.01
    """The least width between the walls anywhere (m)."""
    points: int = 64
    """Segments each wall is drawn with."""

    def _check(self) -> None:
        p = self._prefix
        _positive(f"{p}.width_m", self.width_m)
        _positive(f"{p}.min_gap_m", self.min_gap_m)
        if (
            isinstance(self.points, bool)
            or not isinstance(self.points, int)
            or not (2 <= self.points <= MAX_VERTICES - 1)
        ):
            raise bad(f"{p}.points", self.points, f"a whole number from 2 to {MAX_VERTICES - 1}")
        for side in ("left_m", "right_m"):
            v = getattr(self, side)
            if (
                not isinstance(v, list | tuple)
                or not 2 <= len(v) <= MAX_CONTROL_POINTS
                or not all(_number(x) and 0 <= x < self.width_m for x in v)
            ):
                raise bad(f"{p}.{side}", v, f"a list of 2 to {MAX_CONTROL_POINTS} offsets >= 0 "
                          f"and < width_m ({self.width_m:g} m), inlet to exit")  # fmt: skip
            object.__setattr__(self, side, tuple(float(x) for x in v))
        if len(self.left_m) != len(self.right_m):
            raise bad(f"{p}.right_m", list(self.right_m),
                      f"as many offsets as left_m ({len(self.left_m)})")  # fmt: skip
        left, right = self.walls()
        gap = right[:, 0] - left[:, 0]
        if gap.min() < self.min_gap_m:
            k = int(np.argmin(gap))
            where = f"{gap[k]:.4g} m at y = {left[k, 1]:.4g} m"
            raise bad(f"{p}.left_m", list(self.left_m),
                      f"walls that keep min_gap_m = {self.min_gap_m:g} m apart: they come to "
                      f"{where}, and the chute would close")  # fmt: skip

    def walls(self) -> tuple[Polyline, Polyline]:
        from scipy.interpolate import PchipInterpolator

        y_k = np.linspace(0.0, self.length_m, len(self.left_m))
        y = np.linspace(0.0, self.length_m, self.points + 1)
        left = PchipInterpolator(y_k, self.left_m)(y)
        right = self.width_m - PchipInterpolator(y_k, self.right_m)(y)
        return np.column_stack([left, y]), np.column_stack([right, y])


CHUTE_KINDS: dict[str, type[Chute]] = {
    c.kind: c
    for c in (StraightChute, WideningChute, TaperedChute, BentChute, ChannelledChute,
              PolylineChute, SplineChute)
}  # fmt: skip


def thesis_chutes() -> tuple[Chute, ...]:
    """The four chutes of thesis Figs. 3.14-3.16 with their default dimensions.

    Returns
    -------
    tuple of Chute
        The straight, widening, tapered and bent chutes.
    """
    return tuple(cls(name=kind) for kind, cls in CHUTE_KINDS.items() if kind in THESIS_KINDS)


THESIS_KINDS = ("straight", "widening", "tapered", "bent")


__all__ = [
    "MAX_SIZE_M",
    "SORTER_MAX_M",
    "BentChute",
    "ChannelledChute",
    "Chute",
    "PolylineChute",
    "SplineChute",
    "StraightChute",
    "SymmetricChange",
    "TaperedChute",
    "WideningChute",
    "thesis_chutes",
]
