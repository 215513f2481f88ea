"""The walls of a chute at a batch's depth, as both model families see them: a
*frame* ``t -> (l, w, l', w')``, the left wall's position and the width (m) and their
rates (m/s). The thesis model marches between them (:mod:`continuum.wave.thesis_frame`)
and so does the class model (:mod:`continuum.kinetic.frame`)."""

from __future__ import annotations

from collections.abc import Callable

Frame = Callable[[float], tuple[float, float, float, float]]
"""``t -> (l, w, l', w')``: the left wall's position and the width (m), and their rates
(m/s)."""


def fixed_frame(width_m: float) -> Frame:
    """Walls at 0 and ``width_m`` that never move.

    Parameters
    ----------
    width_m : float
        The chute's width.

    Returns
    -------
    Frame
    X
    """
    return lambda t: (0.0, width_m, 0.0, 0.0)


__all__ = ["Frame", "fixed_frame"]
