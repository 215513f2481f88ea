"""The one time loop of every model: from ``t0`` to each output time in turn, a step at
a time, each step choosing its own length and landing on the output time.

:func:`advance` is the loop of the kinematic-wave march (:func:`continuum.wave.march.march`,
whose step retries at half the length where the Courant number came out too large) and
of the kinetic models (:meth:`continuum.kinetic.classes.KineticModel.run`, its moving
frame's :meth:`~continuum.kinetic.frame.FrameKinetic.run` and
:meth:`continuum.kinetic.particles.ParticleKinetic.run`). What differs between them is
the physics inside a step, each a function of the state, the time and the output time:

- the wave schemes: one CFL-limited step, retried shorter where its own Courant number
  was too large, then checked (densities in range);
- the class model: a Strang step, half a collision step, transport sub-steps at the
  Courant number of the fastest class, half a collision step. The sub-steps stay
  inside the step: the collision term and the transport have limits of their own, and
  splitting needs both halves around the same transport interval;
- the particle model: a fixed step of free flight, walls and crossings; the hard-disk
  gas is event-driven *within* a step (:func:`continuum.kinetic.disks.disk_step`
  processes every collision in the order it happens; a fixed outer step only sets
  when the walls are checked and the outputs fall), so its events are not steps of
  this loop.

Each model says when it has reached an output time (``reached``): within ``1e-12`` s
for the kinetic models, within ``1e-14`` of the time (relative) for the wave march,
the tolerances their results have always been computed with.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TypeVar

import numpy as np
from numpy.typing import NDArray

from .errors import bad

S = TypeVar("S")
K = TypeVar("K")

Step = Callable[[S, float, float], tuple[S, float]]
"""``(state, t, target) -> (state, t)``: one step from ``t`` towards ``target``, ending
at most at ``target``."""


def kinetic_reached(t: float, target: float) -> bool:
    """The kinetic models' rule: within 1e-12 s of the output time.

    Parameters
    ----------
    t : float
        The time reached.
    target : float
        The output time.

    Returns
    -------
    bool
        Whether ``t`` is ``target``.
    """
    return not (target - t > 1e-12)


def wave_reached(t: float, target: float) -> bool:
    """The wave march's rule: within 1e-14 of the output time, relative (absolute
    below 1 s).

    Parameters
    ----------
    t : float
        The time reached.
    target : float
        The output time.

    Returns
    -------
    bool
        Whether ``t`` is ``target``.
    """
    return not (t < target - 1e-14 * max(1.0, abs(target)))


def output_times(times: Sequence[float] | NDArray[np.float64], t0: float) -> list[float]:
    """``times`` as floats, checked before any work: increasing and none before ``t0``
    (to 1e-12 s), as every march of the kinetic equation wants them.

    Parameters
    ----------
    times : sequence of float
        The output times asked for.
    t0 : float
        The start.

    Returns
    -------
    list of float
        The times.

    Raises
    ------
    ContinuumError
        A time before the one before it, or before ``t0``.
    """
    out, last = [float(x) for x in times], float(t0)
    for x in out:
        if x < last - 1e-12:
            raise bad("times", x, f"increasing output times from t0 = {t0}")
        last = max(last, x)
    return out


def advance(
    state: S,
    t0: float,
    times: Sequence[float],
    step: Step[S],
    keep: Callable[[S], K],
    reached: Callable[[float, float], bool] = kinetic_reached,
) -> list[tuple[float, K]]:
    """``keep(state)`` at each of ``times`` (increasing, none before ``t0``), stepping
    ``state`` from ``t0`` by ``step`` until ``reached(t, target)`` for each.

    Parameters
    ----------
    state : object
        The model's state at ``t0``.
    t0 : float
        The start.
    times : sequence of float
        The output times.
    step : callable
        ``(state, t, target) -> (state, t)``, one step towards ``target``.
    keep : callable
        What to keep of the state at an output time.
    reached : callable
        ``(t, target) -> bool``: whether ``t`` is the output time.

    Returns
    -------
    list of (float, object)
        Each output time and what was kept there.
    """
    t = float(t0)
    out: list[tuple[float, K]] = []
    for target in times:
        while not reached(t, target):
            state, t = step(state, t, target)
        out.append((target, keep(state)))
    return out


__all__ = ["advance", "kinetic_reached", "output_times", "wave_reached"]
