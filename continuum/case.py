"""A viscous continuum case from a TOML table: what ``chute continuum`` runs.

Layout of the file (every key is checked; unknown keys are errors)::

    name = "translating-shock"
    nu = 1e-4

    [diagram]             # kind: thesis | gamma | circle | a CSV file (rho,q)
    kind = "thesis"
    rho_t = 6.0           # thesis only
    # rho_max = 2.0       # circle only

    [grid]
    x_left = 0.0
    x_right = 15.0
    cells = 1500

    [scheme]              # name: godunov | thesis | polar, then that scheme's options
    name = "godunov"
    order = 2

    [initial]             # kind: step | two-way-steady | table
    kind = "step"
    left = "2-"           # density and branch (+ moving right, - moving left)
    right = "3-"
    x0 = 4.5
    width = 1.0           # smooth (cubic) step over this width; 0 for a jump

    [boundary.left]       # kind: dirichlet (rho, branch) | wall | flux (q)
    kind = "dirichlet"
    rho = 2.0
    branch = "-"
    [boundary.right]
    kind = "dirichlet"
    rho = 3.0
    branch = "-"

    [output]
    times = [0.0, 0.5, 1.0, 1.5]
    # dt_max = 1e-3
"""

from __future__ import annotations

import math
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .errors import ContinuumError, bad
from .wave import diagrams
from .wave.grid import Boundary, Dirichlet, Flux, Grid, State, Wall
from .wave.march import MarchResult, initial_state, march
from .wave.riemann import parse_state
from .wave.schemes import Problem, Scheme, make_scheme
from .wave.steady import two_way_steady

_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]*")

MAX_CELLS = 1_000_000
"""The most cells of a grid (a few tens of MB per array)."""
MAX_OUTPUT_TIMES = 10_000
MAX_STEPS = 1e8
"""``output.dt_max`` may not force more steps than this to the last output time."""
NU_MAX = 1e6
"""Beyond this the viscous step is all there is (a mass error of 1e282 was seen at
nu = 1e300): refused up front."""

TOP_KEYS = ("name", "nu", "diagram", "grid", "scheme", "initial", "boundary", "output")


@dataclass(frozen=True)
class Case:
    """Everything one viscous run needs."""

    name: str
    problem: Problem
    scheme: Scheme
    state: State
    times: tuple[float, ...]
    dt_max: float | None


def _table(
    data: dict[str, Any], key: str, allowed: tuple[str, ...], where: str = ""
) -> dict[str, Any]:
    t = data.get(key)
    name = f"{where}{key}"
    if not isinstance(t, dict):
        raise bad(name, t, "a table")
    unknown = sorted(set(t) - set(allowed))
    if unknown:
        raise bad(f"{name}.{unknown[0]}", t[unknown[0]], f"a known key: {', '.join(allowed)}")
    return t


def _num(t: dict[str, Any], key: str, where: str, default: float | None = None) -> float:
    v = t.get(key, default)
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise bad(f"{where}.{key}", v, "a finite number")
    return float(v)


def _branch(v: Any, where: str) -> int:
    if v in ("+", 1, "+1"):
        return 1
    if v in ("-", -1, "-1"):
        return -1
    raise bad(where, v, '"+" (moving right) or "-" (moving left)')


def _diagram(t: dict[str, Any], base: Path) -> diagrams.FundamentalDiagram:
    kind = t.get("kind")
    if kind == "thesis":
        return diagrams.thesis_piecewise(_num(t, "rho_t", "diagram", 6.0))
    if kind == "gamma":
        return diagrams.gamma(_num(t, "gamma", "diagram", 1.0))
    if kind == "circle":
        return diagrams.circle(_num(t, "rho_max", "diagram", 2.0))
    if isinstance(kind, str) and kind.lower().endswith(".csv"):
        path = Path(kind) if Path(kind).is_absolute() else base / kind
        return diagrams.read_table(path)
    raise bad("diagram.kind", kind, "thesis, gamma, circle or a CSV file with columns rho,q")


def _boundary(t: Any, where: str, d: diagrams.FundamentalDiagram) -> Boundary:
    if not isinstance(t, dict):
        raise bad(where, t, "a table with kind = dirichlet, wall or flux")
    kind = t.get("kind")
    keys = {"dirichlet": ("kind", "rho", "branch"), "wall": ("kind",), "flux": ("kind", "q")}
    if not isinstance(kind, str) or kind not in keys:  # a list or table is no kind
        raise bad(f"{where}.kind", kind, "dirichlet, wall or flux")
    unknown = sorted(set(t) - set(keys[kind]))
    if unknown:
        raise bad(f"{where}.{unknown[0]}", t[unknown[0]], f"{kind} takes {', '.join(keys[kind])}")
    if kind == "wall":
        return Wall()
    if kind == "flux":
        return Flux(q=_num(t, "q", where))
    rho = _num(t, "rho", where)
    d.check_density(rho, f"{where}.rho")
    return Dirichlet(rho=rho, branch=_branch(t.get("branch", "+"), f"{where}.branch"))


def _initial(
    t: dict[str, Any], g: Grid, d: diagrams.FundamentalDiagram, nu: float
) -> tuple[Any, Any]:
    kind = t.get("kind")
    x = g.centres
    if kind == "step":
        lt = parse_state(str(t.get("left", "")))
        rt = parse_state(str(t.get("right", "")))
        x0 = _num(t, "x0", "initial", 0.5 * (g.x_left + g.x_right))
        w = _num(t, "width", "initial", 0.0)
        if w < 0:
            raise bad("initial.width", w, ">= 0")
        s = np.clip((x - x0) / w + 0.5, 0.0, 1.0) if w > 0 else (x > x0).astype(float)
        s = s * s * (3 - 2 * s)
        rho = lt.rho + (rt.rho - lt.rho) * s
        return rho, np.where(x < x0, lt.branch, rt.branch)
    if kind == "two-way-steady":
        if d.kind != "circle":
            raise bad("initial.kind", kind, "two-way-steady needs the circle diagram")
        x_wall = _num(t, "x_wall", "initial", g.x_left)
        kink = _num(t, "kink", "initial", 0.0)
        rho, br = two_way_steady(d.rho_max, nu, x_wall, x)
        u = (x - x_wall) / nu
        centre = math.pi
        bumps = np.exp(-(((u - centre + 0.6) / 0.25) ** 2)) + np.exp(
            -(((u - centre - 0.6) / 0.25) ** 2)
        )
        return rho + kink * 0.5 * d.rho_max * np.sin(u) ** 3 * bumps, br
    if kind == "table":
        xs = np.asarray(t.get("x", []), dtype=float)
        rs = np.asarray(t.get("rho", []), dtype=float)
        if xs.ndim != 1 or xs.size < 2 or xs.shape != rs.shape or np.any(np.diff(xs) <= 0):
            raise bad("initial.x", t.get("x"), "an increasing list, as long as initial.rho (>= 2)")
        brs = t.get("branch", "+")
        if isinstance(brs, list):
            b = np.array([_branch(v, "initial.branch") for v in brs])
            if b.size != xs.size:
                raise bad("initial.branch", brs, "one sign per point, or a single sign")
            branch = b[np.clip(np.searchsorted(xs, x), 0, xs.size - 1)]
        else:
            branch = np.full(x.size, _branch(brs, "initial.branch"))
        return np.interp(x, xs, rs), branch
    raise bad("initial.kind", kind, "step, two-way-steady or table")


def from_dict(data: dict[str, Any], base: Path = Path(".")) -> Case:
    """Build a :class:`Case` from a parsed TOML document (paths relative to ``base``).

    Parameters
    ----------
    data : dict
        The parsed case file.
    base : pathlib.Path
        The folder that relative paths (a diagram table) are read from.

    Returns
    -------
    Case
        The checked case.

    Raises
    ------
    ContinuumError
        An unknown key, a value out of range, or conditions that do not fit together.
    """
    unknown = sorted(set(data) - set(TOP_KEYS))
    if unknown:
        raise bad(unknown[0], data[unknown[0]], f"a known key: {', '.join(TOP_KEYS)}")
    name = data.get("name", "continuum")
    if not (isinstance(name, str) and len(name) <= 64 and _NAME.fullmatch(name)):
        # it becomes the default output folder's name: one safe path component
        raise bad(
            "name",
            name,
            "one path component of letters, digits, '.', '-' and '_', starting with a "
            "letter or digit, at most 64 characters",
        )
    nu = _num(data, "nu", "case", 0.0)
    if not 0 <= nu <= NU_MAX:
        raise bad("nu", nu, f"a viscosity in [0, {NU_MAX:g}] (in the case's units)")
    d = _diagram(_table(data, "diagram", ("kind", "rho_t", "rho_max", "gamma")), base)
    gt = _table(data, "grid", ("x_left", "x_right", "cells"))
    cells = gt.get("cells")
    if isinstance(cells, bool) or not isinstance(cells, int) or not 3 <= cells <= MAX_CELLS:
        raise bad("grid.cells", cells, f"a whole number from 3 to {MAX_CELLS}")
    grid = Grid(x_left=_num(gt, "x_left", "grid"), x_right=_num(gt, "x_right", "grid"), cells=cells)
    st = dict(
        _table(
            data,
            "scheme",
            ("name", "order", "limiter", "diffusion", "cfl", "positivity", "time", "dt"),
        )
    )
    scheme = make_scheme(str(st.pop("name", "godunov")), **st)
    bt = _table(data, "boundary", ("left", "right"))
    left = _boundary(bt.get("left"), "boundary.left", d)
    right = _boundary(bt.get("right"), "boundary.right", d)
    problem = Problem(d, grid, nu, left, right)
    it = _table(
        data,
        "initial",
        ("kind", "left", "right", "x0", "width", "x_wall", "kink", "x", "rho", "branch"),
    )
    rho, branch = _initial(it, grid, d, nu)
    state = initial_state(problem, rho, branch)
    ot = _table(data, "output", ("times", "dt_max"))
    times = ot.get("times")
    if (
        not isinstance(times, list)
        or not times
        or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in times)
    ):
        raise bad("output.times", times, "a non-empty list of times")
    if len(times) > MAX_OUTPUT_TIMES:
        raise bad("output.times", f"{len(times)} times", f"at most {MAX_OUTPUT_TIMES} times")
    if any(v < 0 for v in times) or any(b < a for a, b in zip(times[:-1], times[1:], strict=True)):
        raise bad("output.times", times, "times >= 0 in increasing order")
    dt_max = ot.get("dt_max")
    span = max(float(times[-1]), 1e-300)
    if dt_max is not None and (
        isinstance(dt_max, bool)
        or not isinstance(dt_max, int | float)
        or not math.isfinite(dt_max)
        or dt_max < span / MAX_STEPS
    ):
        raise bad(
            "output.dt_max",
            dt_max,
            f"a number >= the last output time / {MAX_STEPS:.0e} ({span / MAX_STEPS:.3g})",
        )
    return Case(name, problem, scheme, state, tuple(float(v) for v in times), dt_max)


def load(path: Path) -> Case:
    """Read and validate a case file.

    Parameters
    ----------
    path : pathlib.Path
        The case file (TOML).

    Returns
    -------
    Case
        The checked case.

    Raises
    ------
    ContinuumError
        A file that cannot be read, is not UTF-8 TOML, or holds a case refused.
    """
    try:
        with open(path, "rb") as fh:
            data = tomllib.load(fh)
    except OSError as exc:
        raise ContinuumError(f"case file {str(path)!r} could not be read: {exc.strerror}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ContinuumError(f"case file {str(path)!r} is not valid TOML: {exc}") from None
    except UnicodeDecodeError:
        raise ContinuumError(f"case file {str(path)!r} is not UTF-8 text") from None
    return from_dict(data, Path(path).parent)


MAX_CELL_STEPS = 1e10
"""The most cell-steps a case may plan (about an hour of marching): more is refused
before the march, naming the keys that set it."""


def planned_cell_steps(case: Case) -> float:
    """The cell-steps the march will take, from the first step's length (the scheme's
    CFL step at the initial state, or ``dt_max``): cells times the time to the last
    output over that step.

    Parameters
    ----------
    case : Case
        The case.

    Returns
    -------
    float
        The estimated cell-steps.
    """
    dt = case.scheme.max_dt(case.problem, case.state) if case.scheme.explicit else math.inf
    if case.dt_max is not None:
        dt = min(dt, case.dt_max)
    span = float(case.times[-1]) - float(case.state.t)
    if not math.isfinite(dt) or span <= 0:
        return float(case.problem.grid.cells)
    return case.problem.grid.cells * span / dt


def run(case: Case, progress: Any = None) -> MarchResult:
    """March the case to its output times, refusing first a march beyond
    :data:`MAX_CELL_STEPS`.

    Parameters
    ----------
    case : Case
        The case.
    progress : callable or None
        Told ``(t, t_end)`` as the march goes; None for none.

    Returns
    -------
    MarchResult
        The profiles at the output times.

    Raises
    ------
    ContinuumError
        A march beyond :data:`MAX_CELL_STEPS`, or one that breaks its own checks.
    """
    work = planned_cell_steps(case)
    if work > MAX_CELL_STEPS:
        raise bad(
            "output.times", [float(case.times[0]), float(case.times[-1])],
            f"a march of at most {MAX_CELL_STEPS:.0e} cell-steps (grid.cells x the time to "
            f"the last output / the step); this one plans {work:.3g}: fewer cells or an "
            "earlier last output",
        )  # fmt: skip
    return march(case.problem, case.scheme, case.state, case.times, case.dt_max, progress)


__all__ = [
    "MAX_CELL_STEPS",
    "Case",
    "from_dict",
    "load",
    "planned_cell_steps",
    "run",
]
