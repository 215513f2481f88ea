"""A kinetic model of the across-chute density: inelastic hard rods on a line.

The one-velocity models (the thesis's kinematic wave among them) give each place one
velocity, so grains meeting there must collide; in a monolayer spread in depth most
grains that cross in ``x`` pass each other at different depths. Here the state is the
density ``f(x, u, t)`` of grains at ``x`` moving across at ``u`` (grains per metre per
velocity class), and

    f_t + u f_x = P(t) Q_e[f, f],

with ``Q_e`` the collision operator of inelastic hard rods (restitution ``e``): two
grains at ``u`` and ``v`` at one place meet at the rate ``|u - v| f(u) f(v)`` and leave
at ``u' = u - (1+e)(u-v)/2``, ``v' = v + (1+e)(u-v)/2``; ``P(t)`` is the fraction of
projected meetings that are real collisions (docs/theory.md §9). Walls at ``x = 0``
and ``x = W`` send a grain at ``u`` back at ``-e_w u``.

Discretisation (docs/theory.md §9.2):

- **Velocity classes** ``u_j = (j - (M - 1)/2) du``, symmetric about 0.
- **Transport**: each class is a conservative finite-volume upwind scheme with a
  minmod-limited (MUSCL) reconstruction and Heun's (SSP-RK2) time stepping,
  ``|u| dt / dx <= 1/2``. At a wall the number flux going out in each class comes back
  in through the same face, in the classes either side of ``-e_w u``, split so that
  the number and the energy of each grain are kept (momentum is the wall's).
- **Collisions**: a pair of classes ``(j, k)`` leaves symmetric about its centre
  ``V = (u_j + u_k)/2``, at ``V -+ h``, ``h = e |u_j - u_k| / 2``. The pair is put on
  the two nearest symmetric pairs of classes about ``V`` with weights that keep its
  energy exactly: mass and momentum are conserved to round-off, the energy lost is
  exactly the continuum law's, ``(1 - e^2) (u - v)^2 / 4`` per collision (except two
  adjacent classes, which cannot come closer on the grid and so exchange nothing),
  and ``f`` stays non-negative (Heun sub-steps in which no class loses more than a
  tenth of its grains).

Validation (``tests/continuum/kinetic/test_classes.py``): free streaming between elastic
walls against the mirror-image closed form, and with ``e_w < 1`` against exact free
flight of particles; a Gaussian packet against its closed form; the energy loss rate
of two beams; Haff's cooling law; conservation and positivity throughout.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import NDArray
from scipy import sparse

from ..errors import bad
from ..loop import advance, output_times
from . import compiled

Array = NDArray[np.float64]

__all__ = [
    "KineticModel",
    "VelocityClasses",
    "collision_table",
    "moving_wall_table",
    "remap",
    "wall_table",
]

MAX_CLASSES = 256
MAX_CELLS_KINETIC = 20_000


@dataclass(frozen=True)
class VelocityClasses:
    """``count`` classes ``u_j = (j - (count - 1)/2) du`` (m/s), symmetric about 0.

    >>> VelocityClasses(4, 0.1).u.round(3).tolist()
    [-0.15, -0.05, 0.05, 0.15]
    """

    count: int
    du: float

    def __post_init__(self) -> None:
        if isinstance(self.count, bool) or not isinstance(self.count, int):
            raise bad("classes", self.count, f"a whole number from 2 to {MAX_CLASSES}")
        if not 2 <= self.count <= MAX_CLASSES:
            raise bad("classes", self.count, f"a whole number from 2 to {MAX_CLASSES}")
        if not (math.isfinite(self.du) and self.du > 0):
            raise bad("du", self.du, "a finite velocity step > 0 (m/s)")

    @cached_property
    def u(self) -> Array:
        return np.asarray((np.arange(self.count) - 0.5 * (self.count - 1)) * self.du, dtype=float)

    @classmethod
    def spanning(cls, count: int, u_max: float) -> VelocityClasses:
        """``count`` classes whose outermost are at ``-+u_max``.

        Parameters
        ----------
        count : int
            How many classes.
        u_max : float
            The outermost classes' speed.

        Returns
        -------
        VelocityClasses
            The classes.
        """
        if not (math.isfinite(u_max) and u_max > 0):
            raise bad("u_max", u_max, "a finite speed > 0 (m/s)")
        return cls(count, 2.0 * u_max / max(count - 1, 1))


@dataclass(frozen=True)
class CollisionTable:
    """Every unordered pair of classes ``j < k`` with its relative speed, and where it
    goes: a fraction ``w`` to classes ``(a_lo, b_lo)`` and ``1 - w`` to ``(a_hi, b_hi)``."""

    j: NDArray[np.int64]
    k: NDArray[np.int64]
    g: Array
    gain: Array  # (classes, pairs): net change of each class per collision of the pair


def collision_table(classes: VelocityClasses, e: float) -> CollisionTable:
    """The energy-exact projection of inelastic binary collisions onto the classes.

    A pair ``(j, k)`` has centre ``(j + k)/2`` in class units and leaves at half-width
    ``n* = e |j - k|`` (in units of ``du/2``); symmetric pairs of classes about the
    centre have half-widths ``n`` of the parity of ``|j - k|``. The pair goes to the two
    nearest, ``n_lo <= n* < n_lo + 2``, with weights ``w n_lo^2 + (1 - w) n_hi^2 =
    n*^2``, so that its energy is the continuum one.

    Parameters
    ----------
    classes : VelocityClasses
        The velocity classes.
    e : float
        The grains' restitution, in [0, 1].

    Returns
    -------
    CollisionTable
        The pairs ``j, k`` that collide and, per pair, the gain of each class.

    Examples
    --------
    >>> t = collision_table(VelocityClasses(4, 1.0), 0.0)
    >>> t.gain[:, (t.j == 0) & (t.k == 2)].ravel().tolist()  # sticks at the centre
    [-1.0, 2.0, -1.0, 0.0]
    """
    if not (math.isfinite(e) and 0.0 <= e <= 1.0):
        raise bad("e", e, "a restitution coefficient from 0 to 1")
    m = classes.count
    j, k = np.triu_indices(m, 1)
    sep = k - j
    target = e * sep
    parity = sep % 2
    n_lo = parity + 2 * np.floor((target - parity) / 2.0).astype(np.int64)
    n_lo = np.maximum(n_lo, parity)  # adjacent classes (odd, below 1) cannot close up
    n_hi = n_lo + 2
    safe = np.where(n_hi**2 - n_lo**2 > 0, n_hi**2 - n_lo**2, 1)
    w = np.clip((n_hi**2 - np.maximum(target, n_lo) ** 2) / safe, 0.0, 1.0)
    w = np.where(n_lo >= sep, 1.0, w)  # elastic: the pair exchanges places exactly
    centre2 = j + k  # twice the centre, in class units
    gain = np.zeros((m, j.size))
    cols = np.arange(j.size)
    np.add.at(gain, (j, cols), -1.0)
    np.add.at(gain, (k, cols), -1.0)
    for n, share in ((n_lo, w), (n_hi, 1.0 - w)):
        use = share > 0
        a, b = (centre2 - n) // 2, (centre2 + n) // 2
        np.add.at(gain, (a[use], cols[use]), share[use])
        np.add.at(gain, (b[use], cols[use]), share[use])
    g = sep * classes.du
    return CollisionTable(j.astype(np.int64), k.astype(np.int64), g.astype(float), gain)


def wall_table(classes: VelocityClasses, e_w: float) -> Array:
    """``R[i, j]``: the fraction of grains leaving through a fixed wall in class ``j``
    that come back in class ``i``, at ``-e_w u_j`` split between the two classes either
    side so that each grain's number and energy are kept (columns: classes moving into
    either wall; rows: classes moving away from it). Both walls in one table.

    Parameters
    ----------
    classes : VelocityClasses
        The velocity classes.
    e_w : float
        The walls' restitution.

    Returns
    -------
    numpy.ndarray
        ``R[i, j]``, shape (classes, classes).

    Examples
    --------
    >>> wall_table(VelocityClasses(4, 1.0), 1.0)[:, 0].tolist()  # -1.5 comes back at 1.5
    [0.0, 0.0, 0.0, 1.0]
    """
    return moving_wall_table(classes, e_w, 0.0, "left") + moving_wall_table(
        classes, e_w, 0.0, "right"
    )


def moving_wall_table(classes: VelocityClasses, e_w: float, v_wall: float, side: str) -> Array:
    """The wall table of one wall (``side`` ``"left"`` or ``"right"``) moving at
    ``v_wall``: a grain at ``u`` comes back at ``V - e_w (u - V)``, split between the two
    classes either side so that its number and its energy in the wall's frame are kept.
    A rebound slower (in the wall's frame) than the slowest class moving away comes back
    in that class, one faster than the fastest in that one (``wall_split``, as a
    matrix).

    Parameters
    ----------
    classes : VelocityClasses
        The velocity classes.
    e_w : float
        The wall's restitution.
    v_wall : float
        The wall's speed across the chute.
    side : str
        ``"left"`` or ``"right"``.

    Returns
    -------
    numpy.ndarray
        ``R[i, j]``, shape (classes, classes).

    Examples
    --------
    >>> moving_wall_table(VelocityClasses(4, 1.0), 1.0, 0.5, "left")[:, 1].tolist()
    [0.0, 0.0, 0.0, 1.0]
    """
    into, lo, hi, wgt = wall_split(classes, e_w, v_wall, side)
    out = np.zeros((classes.count, classes.count))
    out[lo, into] += wgt  # each column once per line: no repeated index
    out[hi, into] += 1.0 - wgt
    return out


WallSplit = tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.int64], Array]
"""``(into, lo, hi, w)``: the classes moving into a wall, in increasing order, and for
each the two classes its grains come back in, a share ``w`` in ``lo`` and ``1 - w`` in
``hi``."""


def wall_split(classes: VelocityClasses, e_w: float, v_wall: float, side: str) -> WallSplit:
    """Where a wall moving at ``v_wall`` sends the grains of each class moving into it
    (:data:`WallSplit`); the rule of :func:`moving_wall_table`, whose matrix it is.
    :mod:`continuum.kinetic.compiled` repeats this arithmetic step for step."""
    if not (math.isfinite(e_w) and 0.0 <= e_w <= 1.0):
        raise bad("e_w", e_w, "a restitution coefficient from 0 to 1")
    u = classes.u
    sign = 1.0 if side == "left" else -1.0  # away from the left wall: u > V
    rel = sign * (u - v_wall)  # > 0: moving away from this wall
    away = np.flatnonzero(rel > 0)
    into = np.flatnonzero(rel < 0)
    if into.size == 0:
        none = np.zeros(0, dtype=np.int64)
        return none, none, none, np.zeros(0)
    if away.size == 0:  # every class moves into the wall: none could carry a grain back
        raise bad(
            "v_wall", v_wall, f"a wall speed below the fastest velocity class, "
            f"{float(np.abs(u).max()):.4g} m/s: classes that span the walls' speeds",
        )  # fmt: skip
    away = away if sign > 0 else away[::-1]  # slowest away from the wall first
    speeds = rel[away]
    if away.size == 1:
        one = np.full(into.size, away[0], dtype=np.int64)
        return into, one, one, np.ones(into.size)
    speed = e_w * -rel[into]
    hi = np.clip(np.searchsorted(speeds, speed), 1, away.size - 1)
    lo = hi - 1
    s_lo, s_hi = speeds[lo], speeds[hi]
    wgt = np.clip((s_hi * s_hi - speed * speed) / (s_hi * s_hi - s_lo * s_lo), 0.0, 1.0)
    # slower than the slowest class moving away: all in it; faster than the fastest: all in it
    wgt = np.where(speed <= speeds[0], 1.0, np.where(speed >= speeds[-1], 0.0, wgt))
    return into, away[lo], away[hi], wgt


def reflect(out: Array, split: WallSplit, count: int) -> Array:
    """The flux per class that a wall sends back of the flux ``out`` (per class) going
    into it: each class's share in its ``lo`` and then its ``hi`` class, summed in that
    order (the compiled path sums in the same order, so the two agree bit for bit)."""
    into, lo, hi, wgt = split
    gone = out[into]
    back = np.bincount(
        np.concatenate([lo, hi]), np.concatenate([wgt * gone, (1.0 - wgt) * gone]), count
    )
    return np.asarray(back, dtype=float)


def remap(f: Array, old: VelocityClasses, new: VelocityClasses) -> Array:
    """``f`` (cells, ``old`` classes) on the classes ``new``: each old class split
    between the two new classes either side of it, so that every cell keeps its grains
    and their momentum exactly. The split raises each grain's kinetic energy (per unit
    mass) by ``w (1 - w) du^2 / 2`` for a share ``w``, at most ``du^2 / 8`` with ``du``
    the new classes' step. ``new`` must span ``old``.

    Parameters
    ----------
    f : numpy.ndarray
        Shape (cells, old classes).
    old : VelocityClasses
        The classes of ``f``.
    new : VelocityClasses
        The classes to carry ``f`` onto; they span ``old``.

    Returns
    -------
    numpy.ndarray
        Shape (cells, new classes).

    Examples
    --------
    >>> remap(np.array([[1.0, 1.0]]), VelocityClasses(2, 1.0), VelocityClasses(3, 1.0)).tolist()
    [[0.5, 1.0, 0.5]]
    """
    if float(old.u[-1]) > float(new.u[-1]) * (1 + 1e-12):
        raise bad("classes", new.count, f"classes spanning at least -+{float(old.u[-1]):.4g} m/s")
    pos = np.clip((old.u - new.u[0]) / new.du, 0.0, new.count - 1)
    pos = np.where(np.abs(pos - np.rint(pos)) < 1e-9, np.rint(pos), pos)  # on a class: in it
    lo = np.minimum(np.floor(pos).astype(int), new.count - 2)
    share = pos - lo
    table = np.zeros((old.count, new.count))
    table[np.arange(old.count), lo] = 1.0 - share
    table[np.arange(old.count), lo + 1] += share
    return np.asarray(f @ table, dtype=float)


def _minmod(a: Array, b: Array) -> Array:
    return np.where(a * b > 0, np.sign(a) * np.minimum(np.abs(a), np.abs(b)), 0.0)


@dataclass
class KineticModel:
    """The kinetic equation on ``[0, width_m]`` with ``cells`` cells and ``classes``
    velocity classes; grain-grain restitution ``e``, grain-wall ``e_w``; ``walls``
    False for an open line (grains leave at the ends); ``p_of_t`` the collision
    fraction ``P(t)`` (1: every meeting a collision; 0: free flight)."""

    width_m: float
    cells: int
    classes: VelocityClasses
    e: float
    e_w: float
    p_of_t: Callable[[float], float] = lambda t: 1.0
    walls: bool = True
    cfl: float = 0.45
    collision_dt: float = 5e-3
    """The longest step between collision updates (Strang splitting about several
    transport steps): collisions are rare next to the transport's Courant steps."""
    collision_fraction: float = 0.1
    """The most any class may lose to collisions in one sub-step (accuracy); a stage
    never loses more than half (positivity)."""

    def __post_init__(self) -> None:
        if not (math.isfinite(self.width_m) and self.width_m > 0):
            raise bad("width_m", self.width_m, "a finite width > 0 (m)")
        if isinstance(self.cells, bool) or not isinstance(self.cells, int):
            raise bad("cells", self.cells, f"a whole number from 3 to {MAX_CELLS_KINETIC}")
        if not 3 <= self.cells <= MAX_CELLS_KINETIC:
            raise bad("cells", self.cells, f"a whole number from 3 to {MAX_CELLS_KINETIC}")
        if not (math.isfinite(self.cfl) and 0 < self.cfl <= 0.5):
            raise bad("cfl", self.cfl, "a Courant number above 0 and at most 0.5")
        if not (math.isfinite(self.collision_fraction) and 0 < self.collision_fraction <= 0.5):
            raise bad("collision_fraction", self.collision_fraction, "above 0 and at most 0.5")
        self.table = collision_table(self.classes, self.e)
        self.gain = sparse.csr_matrix(self.table.gain)  # (classes, pairs), 6 per column
        self.reflect = wall_table(self.classes, self.e_w)
        u = self.classes.u
        self.speeds = np.abs(u[:, None] - u[None, :])  # |u_j - u_k|

    @property
    def dx(self) -> float:
        return self.width_m / self.cells

    @property
    def centres(self) -> Array:
        return np.asarray((np.arange(self.cells) + 0.5) * self.dx, dtype=float)

    def density(self, f: Array) -> Array:
        """Grains per metre at each cell: the sum over classes.

        Parameters
        ----------
        f : numpy.ndarray
            Shape (cells, classes).

        Returns
        -------
        numpy.ndarray
            Shape (cells,).
        """
        return np.asarray(f.sum(axis=1), dtype=float)

    def moments(self, f: Array) -> tuple[float, float, float]:
        """Total number, momentum and kinetic energy (per unit mass) of ``f``.

        Parameters
        ----------
        f : numpy.ndarray
            Shape (cells, classes).

        Returns
        -------
        tuple of float
            The number, the momentum and the energy.
        """
        u = self.classes.u
        cell = f * self.dx
        return float(cell.sum()), float((cell @ u).sum()), float(0.5 * (cell @ (u * u)).sum())

    # transport ---------------------------------------------------------------
    def _fluxes(self, f: Array) -> Array:
        """Number fluxes through the ``cells + 1`` faces, per class (grains per second)."""
        u = self.classes.u
        pos = u > 0
        ext = np.concatenate([f[:1], f, f[-1:]], axis=0)  # zero-gradient ghosts for slopes
        slope = _minmod(ext[1:-1] - ext[:-2], ext[2:] - ext[1:-1])
        left_face = f - 0.5 * slope  # value at each cell's left face
        right_face = f + 0.5 * slope
        flux = np.zeros((self.cells + 1, u.size))
        # interior faces: upwind of the reconstructed values
        flux[1:-1] = np.where(pos, right_face[:-1], left_face[1:]) * u
        if self.walls:
            out_left = np.where(~pos, left_face[0] * u, 0.0)  # <= 0: leaving at x = 0
            out_right = np.where(pos, right_face[-1] * u, 0.0)  # >= 0: leaving at x = W
            flux[0] = out_left - self.reflect @ out_left  # what left comes back in
            flux[-1] = out_right - self.reflect @ out_right
        else:
            flux[0] = np.where(~pos, left_face[0] * u, 0.0)
            flux[-1] = np.where(pos, right_face[-1] * u, 0.0)
        return flux

    def _transport_rate(self, f: Array) -> Array:
        flux = self._fluxes(f)
        return -(flux[1:] - flux[:-1]) / self.dx

    def transport(self, f: Array, dt: float) -> Array:
        """One Heun (SSP-RK2) step of the free streaming, conservative.

        Parameters
        ----------
        f : numpy.ndarray
            Shape (cells, classes).
        dt : float
            The step, at most :meth:`step_size`.

        Returns
        -------
        numpy.ndarray
            ``f`` after the step.
        """
        f1 = f + dt * self._transport_rate(f)
        f2 = f1 + dt * self._transport_rate(f1)
        return np.asarray(0.5 * (f + f2), dtype=float)

    # collisions --------------------------------------------------------------
    def collision_rate(self, f: Array) -> Array:
        """``df/dt`` of the collisions at ``P = 1`` (per cell and class); compiled where
        numba is installed (:mod:`continuum.kinetic.compiled`, the same numbers bit for bit).

        Parameters
        ----------
        f : numpy.ndarray
            Shape (cells, classes).

        Returns
        -------
        numpy.ndarray
            ``df/dt``, the same shape.
        """
        t = self.table
        if compiled.enabled():
            fast = compiled.collision_rate(np.asarray(f, dtype=float), t.j, t.k, t.g, self.gain)
            if fast is not None:
                return fast
        pairs = t.g * f[:, t.j] * f[:, t.k]  # collisions per metre per second
        return np.asarray((self.gain @ pairs.T).T, dtype=float)

    def collide(self, f: Array, dt: float, p: float) -> Array:
        """Advance the collisions by ``dt`` at fraction ``p``: Heun (SSP-RK2) sub-steps
        in which no class loses more than ``collision_fraction`` of its grains. Each
        stage is an Euler step that loses at most half of any class, so ``f`` stays
        >= 0; grains and momentum are kept by every stage, and the energy, linear in
        ``f``, falls in each stage and so in their average.

        Parameters
        ----------
        f : numpy.ndarray
            Shape (cells, classes).
        dt : float
            The time to advance.
        p : float
            The fraction of collisions, in [0, 1].

        Returns
        -------
        numpy.ndarray
            ``f`` after ``dt``.
        """
        if p <= 0.0 or dt <= 0.0:
            return f
        done = 0.0
        while done < dt:
            # each grain of class j meets others at the rate sum_k |u_j - u_k| f_k
            # a class with no grains in a cell loses none there, whatever its rate
            worst = float(np.where(f > 0, f @ self.speeds, 0.0).max()) * p
            left = dt - done
            step = (
                left if worst * left <= self.collision_fraction else self.collision_fraction / worst
            )
            f1 = f + step * p * self.collision_rate(f)
            f = 0.5 * (f + f1 + step * p * self.collision_rate(f1))
            done = dt if step == left else done + step
        return np.asarray(f, dtype=float)

    # march -------------------------------------------------------------------
    def step_size(self) -> float:
        """The transport step at the Courant number ``cfl`` for the fastest class.

        Returns
        -------
        float
            The step (seconds).
        """
        return self.cfl * self.dx / float(np.max(np.abs(self.classes.u)))

    def start(self, f0: Array) -> Array:
        """The initial data as a float array, checked: one value per cell and class,
        finite and >= 0.

        Parameters
        ----------
        f0 : numpy.ndarray
            The initial data.

        Returns
        -------
        numpy.ndarray
            The same, shape (cells, classes), as floats.

        Raises
        ------
        ContinuumError
            Another shape, or a value not finite or negative.
        """
        f = np.array(f0, dtype=float)
        if f.shape != (self.cells, self.classes.count):
            raise bad("f0", f.shape, f"an array of shape ({self.cells}, {self.classes.count})")
        if not np.all(np.isfinite(f)) or f.min() < 0:
            raise bad("f0", "negative or not finite", "a finite density >= 0 everywhere")
        return f

    def run(self, f0: Array, times: list[float] | Array, t0: float = 0.0) -> dict[float, Array]:
        """``f`` at each of ``times`` (s, increasing, >= ``t0``), from ``f0`` at ``t0``:
        Strang splitting, half a collision step, a transport step, half a collision
        step, with the step shortened to land on each output time (the loop:
        :func:`continuum.loop.advance`).

        Parameters
        ----------
        f0 : numpy.ndarray
            Shape (cells, classes), ``f`` at ``t0``.
        times : list of float or numpy.ndarray
            The output times.
        t0 : float
            The start.

        Returns
        -------
        dict
            Output time to ``f``.
        """
        h = self.step_size()

        def strang(f: Array, t: float, target: float) -> tuple[Array, float]:
            big = min(max(self.collision_dt, h), target - t)
            f = self.collide(f, 0.5 * big, self.p_of_t(t + 0.25 * big))
            steps = max(1, math.ceil(big / h - 1e-9))
            for _ in range(steps):
                f = self.transport(f, big / steps)
            f = self.collide(f, 0.5 * big, self.p_of_t(t + 0.75 * big))
            return f, t + big

        got = advance(self.start(f0), t0, output_times(times, t0), strang, np.copy)
        return dict(got)


def maxwellian(classes: VelocityClasses, n: float, mean: float, temperature: float) -> Array:
    """Weights of ``n`` grains (per metre) with a Gaussian velocity distribution on the
    classes, normalised to ``n`` exactly."""
    w = np.exp(-((classes.u - mean) ** 2) / (2.0 * temperature))
    return np.asarray(n * w / w.sum(), dtype=float)


def temperature(classes: VelocityClasses, weights: Array) -> float:
    """The velocity variance of class weights."""
    u = classes.u
    n = float(weights.sum())
    m = float(weights @ u) / n
    return float(weights @ (u - m) ** 2) / n
