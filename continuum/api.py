"""The continuum model's Python API: solve a Riemann problem exactly, and run a case
(a grid, a diagram, a scheme, boundaries, an initial state and output times) from a
file or a dict shaped like one, in memory and silently."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from . import case as casemod
from .wave import diagrams
from .wave.march import MarchResult
from .wave.riemann import RiemannSolution, RiemannState, parse_state, solve


def solve_riemann(
    left: str | tuple[float, int] | RiemannState,
    right: str | tuple[float, int] | RiemannState,
    diagram: str | diagrams.FundamentalDiagram = "thesis",
) -> RiemannSolution:
    """The exact solution of the Riemann problem ``left | right`` at x = 0: states as
    ``"4+"`` (density 4 moving right), ``"13-"`` or ``(rho, branch)``; ``diagram`` by
    name (``thesis``, ``gamma``, ``circle``, a CSV file) or as an object.

    Parameters
    ----------
    left, right : str or tuple or RiemannState
        The states either side of x = 0: ``"4+"``, ``"13-"`` or ``(rho, branch)``.
    diagram : str or FundamentalDiagram
        The fundamental diagram, by name or as an object.

    Returns
    -------
    RiemannSolution
        Its waves (shocks and fans) and the solution at any ``(x, t)``.

    Raises
    ------
    ValueError
        For a state or diagram not allowed.

    Examples
    --------
    >>> sol = solve_riemann("2-", "3-")
    >>> [(w.kind, round(w.speed, 1)) for w in sol.waves]
    [('shock', -21.6)]
    """
    d = diagrams.named(diagram) if isinstance(diagram, str) else diagram
    return solve(d, _state(left), _state(right))


def _state(s: str | tuple[float, int] | RiemannState) -> tuple[float, int]:
    st = parse_state(s) if isinstance(s, str) else s
    return float(st[0]), int(st[1])


def run_case(case: str | Path | Mapping[str, Any] | casemod.Case) -> MarchResult:
    """March a continuum case to its output times: a case file (as ``chute continuum``
    reads), the same as a dict, or a loaded :class:`~continuum.case.Case`.

    Parameters
    ----------
    case : str, Path, mapping or Case
        A case file, the same as a dict, or a loaded case.

    Returns
    -------
    MarchResult
        The density at each output time, with the mass balance.

    Raises
    ------
    ValueError
        For a case key or value not allowed, before the march starts.

    Examples
    --------
    >>> case = {"name": "relax", "nu": 0.01, "diagram": {"kind": "gamma"},
    ...         "grid": {"x_left": 0.0, "x_right": 1.0, "cells": 50}, "scheme": {},
    ...         "initial": {"kind": "step", "left": "0.2+", "right": "0.5+", "x0": 0.5},
    ...         "boundary": {"left": {"kind": "wall"}, "right": {"kind": "wall"}},
    ...         "output": {"times": [0.0, 0.1]}}
    >>> result = run_case(case)
    >>> abs(float(result.mass_error[-1])) < 1e-12   # walls: the mass stays
    True
    """
    if isinstance(case, casemod.Case):
        c = case
    elif isinstance(case, Mapping):
        c = casemod.from_dict(dict(case))
    else:
        c = casemod.load(Path(case))
    return casemod.run(c)
