"""The kinetic model between walls that move and change their distance.

The chute's walls at the batch's depth are at ``x = l(t)`` and ``x = l(t) + w(t)``:
they move apart on a widening chute, together on a tapered one, sideways on a bent
one. With ``xi = (x - l) / w`` on ``[0, 1]`` and ``R = w f`` (grains per unit ``xi``
per velocity class), the kinetic equation ``f_t + u f_x = P Q[f, f]`` becomes
(docs/theory.md §9.4)

    R_t + d_xi[ (u - l' - xi w') / w  R ] = (P / w) Q[R, R],

conservative in ``xi``. The wall at ``xi = 0`` moves at ``V = l'``, the one at
``xi = 1`` at ``V = l' + w'``; a grain hitting one comes back at ``V - e_w (u - V)``
(:func:`continuum.kinetic.classes.moving_wall_table`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ..errors import bad
from ..frame import Frame, fixed_frame
from ..loop import advance, output_times
from . import compiled
from .classes import (
    KineticModel,
    VelocityClasses,
    WallSplit,
    _minmod,
    reflect,
    remap,
    wall_split,
)

Array = NDArray[np.float64]


@dataclass
class FrameKinetic(KineticModel):
    """:class:`~continuum.kinetic.KineticModel` on ``xi`` in ``[0, 1]`` between the walls
    of ``frame``; the state is ``R = w f`` per unit ``xi`` (``density`` gives it), and
    ``width_m`` is unused but for the checks (give the initial width)."""

    frame: Frame = field(default_factory=lambda: fixed_frame(1.0))
    _tables: dict[tuple[float, float], tuple[WallSplit, WallSplit]] = field(
        default_factory=dict, init=False, repr=False
    )

    @property
    def dxi(self) -> float:
        return 1.0 / self.cells

    @property
    def dx(self) -> float:  # the moments are per unit xi
        return self.dxi

    @property
    def xi_faces(self) -> Array:
        return np.asarray(np.arange(self.cells + 1) * self.dxi, dtype=float)

    def _wall_tables(self, dl: float, dw: float) -> tuple[WallSplit, WallSplit]:
        """Where the grains each wall sends back go, for walls moving at ``dl`` and
        ``dl + dw``: the last two kept (a step's second stage is the next one's first)."""
        key = (dl, dw)
        if key not in self._tables:
            if len(self._tables) >= 2:
                self._tables.pop(next(iter(self._tables)))
            left = wall_split(self.classes, self.e_w, dl, "left")
            self._tables[key] = (left, wall_split(self.classes, self.e_w, dl + dw, "right"))
        return self._tables[key]

    def _fluxes_at(self, r: Array, t: float) -> Array:
        """Number fluxes (per unit time) through the ``cells + 1`` faces in ``xi``."""
        left, width, dl, dw = self.frame(t)
        u = self.classes.u
        a = (u[None, :] - dl - self.xi_faces[:, None] * dw) / width  # face speeds in xi
        ext = np.concatenate([r[:1], r, r[-1:]], axis=0)
        slope = _minmod(ext[1:-1] - ext[:-2], ext[2:] - ext[1:-1])
        lo_face, hi_face = r - 0.5 * slope, r + 0.5 * slope
        flux = np.zeros((self.cells + 1, u.size))
        inner = a[1:-1]
        flux[1:-1] = np.where(inner > 0, hi_face[:-1], lo_face[1:]) * inner
        out_left = np.where(a[0] < 0, lo_face[0] * a[0], 0.0)
        out_right = np.where(a[-1] > 0, hi_face[-1] * a[-1], 0.0)
        back_left, back_right = self._wall_tables(dl, dw)
        flux[0] = out_left - reflect(out_left, back_left, u.size)
        flux[-1] = out_right - reflect(out_right, back_right, u.size)
        return flux

    def _rate_at(self, r: Array, t: float) -> Array:
        flux = self._fluxes_at(r, t)
        return -(flux[1:] - flux[:-1]) / self.dxi

    def transport_at(self, r: Array, t: float, dt: float) -> Array:
        """One Heun step of the streaming in the moving frame, from ``t``: compiled
        where numba is installed (:mod:`continuum.kinetic.compiled`, the same numbers bit
        for bit), in numpy otherwise.

        Parameters
        ----------
        r : numpy.ndarray
            Shape (cells, classes), the density in the chute's frame.
        t : float
            The step's start.
        dt : float
            The step.

        Returns
        -------
        numpy.ndarray
            ``r`` after the step.
        """
        if compiled.enabled():
            u = self.classes.u
            fast = compiled.heun_step(
                r, u, self.xi_faces, self.frame(t), self.frame(t + dt), dt, self.e_w
            )
            if fast is not None:
                return fast
        r1 = r + dt * self._rate_at(r, t)
        r2 = r1 + dt * self._rate_at(r1, t + dt)
        return np.asarray(0.5 * (r + r2), dtype=float)

    def step_size_at(self, t: float) -> float:
        """The Courant-limited step for the fastest face speed at ``t``.

        Parameters
        ----------
        t : float
            The time.

        Returns
        -------
        float
            The step.
        """
        _, width, dl, dw = self.frame(t)
        u = self.classes.u
        fastest = max(abs(float(u.max()) - dl) + abs(dw), abs(float(u.min()) - dl) + abs(dw))
        return self.cfl * self.dxi * width / max(fastest, 1e-300)

    def run(self, f0: Array, times: list[float] | Array, t0: float = 0.0) -> dict[float, Array]:
        """``R`` at each of ``times`` from ``R0 = f0`` at ``t0`` (Strang splitting as in
        :meth:`continuum.kinetic.classes.KineticModel.run`, the transport in sub-steps
        at the Courant number of the moment; collisions at ``P / w``).

        Parameters
        ----------
        f0 : numpy.ndarray
            Shape (cells, classes), ``R`` at ``t0``.
        times : list of float or numpy.ndarray
            The output times, increasing, none before ``t0``.
        t0 : float
            The start.

        Returns
        -------
        dict
            Output time to ``R``.
        """

        def strang(r: Array, t: float, target: float) -> tuple[Array, float]:
            big = min(max(self.collision_dt, self.step_size_at(t)), target - t)
            r = self.collide(r, 0.5 * big, self._p(t + 0.25 * big))
            end = t + big
            while end - t > 1e-12:
                dt = min(self.step_size_at(t), end - t)
                r = self.transport_at(r, t, dt)
                t += dt
            r = self.collide(r, 0.5 * big, self._p(end - 0.25 * big))
            return r, end

        return dict(advance(self.start(f0), t0, output_times(times, t0), strang, np.copy))

    def _p(self, t: float) -> float:
        return self.p_of_t(t) / self.frame(t)[1]


def run_staged(
    stages: Sequence[tuple[float, FrameKinetic]], f0: Array, times: Sequence[float], t0: float
) -> dict[float, Array]:
    """``R`` at each of ``times`` from ``R0 = f0`` at ``t0``, each model of ``stages``
    ``(start, model)`` in force from its start on (the first's start is ``t0``, starts
    increasing): where one takes over, ``R`` is carried onto its velocity classes by
    :func:`continuum.kinetic.classes.remap` (grains and momentum kept). Walls that start to
    push (a tapered or bent chute) send grains back faster than the classes of the
    initial data reach; a wider grid from then on keeps the early one fine. Each output
    is on the classes of the stage it falls in.

    Parameters
    ----------
    stages : sequence of (float, FrameKinetic)
        Each model and the time it takes over.
    f0 : numpy.ndarray
        ``R`` at ``t0``, on the first model's classes.
    times : sequence of float
        The output times, increasing, none before ``t0``.
    t0 : float
        The start.

    Returns
    -------
    dict
        Output time to ``R``.
    """
    if not stages or abs(stages[0][0] - t0) > 1e-12:
        raise bad("stages", len(stages), f"stages whose first starts at t0 = {t0}")
    starts = [float(s) for s, _ in stages]
    if any(b <= a for a, b in zip(starts, starts[1:], strict=False)):
        raise bad("stages", starts, "stages with increasing start times")
    out: dict[float, Array] = {}
    r, t = np.asarray(f0, dtype=float), float(t0)
    for i, (_, model) in enumerate(stages):
        if i:
            r = remap(r, stages[i - 1][1].classes, model.classes)
        end = starts[i + 1] if i + 1 < len(stages) else math.inf
        mine = [float(x) for x in times if t - 1e-12 <= float(x) < end]
        got = model.run(r, [*mine, end] if math.isfinite(end) else mine, t0=t)
        out.update({x: got[x] for x in mine})
        if math.isfinite(end):
            r, t = got[end], end
    return out


def lab_density(r: Array, xi_centres: Array, frame: Frame, t: float, x: Array) -> Array:
    """The lab-frame density ``f = R / w`` (summed over classes) at points ``x``, by
    linear interpolation in ``xi``; 0 outside the walls.

    Parameters
    ----------
    r : numpy.ndarray
        Shape (cells, classes), the density in the chute's frame.
    xi_centres : numpy.ndarray
        The cells' centres in the frame's coordinate.
    frame : Frame
        The walls.
    t : float
        The time.
    x : numpy.ndarray
        The points across the chute.

    Returns
    -------
    numpy.ndarray
        The density at each point.
    """
    left, width, _, _ = frame(t)
    xi = (np.asarray(x, dtype=float) - left) / width
    rho = r.sum(axis=1) / width
    inside = (xi >= 0) & (xi <= 1)
    return np.where(inside, np.interp(xi, xi_centres, rho), 0.0)


__all__ = ["Frame", "FrameKinetic", "VelocityClasses", "fixed_frame", "lab_density", "run_staged"]
