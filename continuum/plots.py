"""Pictures of continuum solutions.

The ``*_figure`` functions return a :class:`matplotlib.figure.Figure` (not pyplot's,
so no display is needed); the caller saves it (the command line writes it
atomically). Their panels draw onto a given Axes: :func:`riemann_xt_axes`,
:func:`riemann_profile_axes`.

- :func:`riemann_figure`: the x-t diagram of an exact solution (characteristics
  in the constant states, fan rays, shocks) beside its density profile.
- :func:`march_figure`: profiles at the output times beside an x-t image.
"""

from __future__ import annotations

import math
from typing import Any

import matplotlib
import numpy as np
from matplotlib.figure import Figure

from .wave.diagrams import FundamentalDiagram
from .wave.march import MarchResult
from .wave.riemann import RiemannSolution

BRANCH_COLOUR = {1: "tab:blue", -1: "tab:orange"}


def _span(sol: RiemannSolution, t: float) -> float:
    speeds = [abs(v) for w in sol.waves for v in w.speed_range if math.isfinite(v)]
    return 1.3 * max(speeds + [1e-9]) * t or 1.0


def _characteristics(
    c: float, lo: float, hi: float, half: float, t: float, count: int = 24
) -> list[tuple[list[float], list[float]]]:
    """Segments of x = x_e + c (tau - tau_e) inside the wedge lo tau < x < hi tau."""
    out: list[tuple[list[float], list[float]]] = []

    def to_exit(x_e: float, t_e: float, s_exit: float) -> float:
        if not math.isfinite(s_exit) or s_exit == c:
            return t
        tau = (x_e - c * t_e) / (s_exit - c)
        return min(t, tau) if tau > t_e else t

    if not math.isfinite(lo):  # the left state: lines from t = 0, x < 0, until the first wave
        for x0 in np.linspace(-half, 0, count, endpoint=False):
            tau = to_exit(float(x0), 0.0, hi)
            out.append(([float(x0), x0 + c * tau], [0.0, tau]))
    elif not math.isfinite(hi):  # the right state
        for x0 in np.linspace(half, 0, count, endpoint=False):
            tau = to_exit(float(x0), 0.0, lo)
            out.append(([float(x0), x0 + c * tau], [0.0, tau]))
    elif c < lo or c > hi:  # a wedge between waves, crossed from one side to the other
        s_in, s_out = (hi, lo) if c < lo else (lo, hi)
        for t_e in np.linspace(0, t, count // 2, endpoint=False)[1:]:
            x_e = s_in * t_e
            tau = to_exit(x_e, float(t_e), s_out)
            out.append(([x_e, x_e + c * (tau - t_e)], [float(t_e), tau]))
    else:  # a ray from the origin
        out.append(([0.0, c * t], [0.0, t]))
    return out


def riemann_figure(sol: RiemannSolution, t: float = 1.0, x_half: float | None = None) -> Figure:
    """x-t diagram and the profile at time ``t`` of an exact Riemann solution."""
    fig = Figure(figsize=(11, 4.5), layout="constrained")
    ax, bx = fig.subplots(1, 2)
    riemann_xt_axes(ax, sol, t, x_half)
    riemann_profile_axes(bx, sol, t, x_half)
    fig.suptitle(f"Exact Riemann solution, {sol.diagram.name}")
    return fig


def riemann_xt_axes(
    ax: Any, sol: RiemannSolution, t: float = 1.0, x_half: float | None = None
) -> Any:
    """The x-t diagram of an exact Riemann solution on ``ax``: characteristics of the
    constant states (grey), fan rays (green), shocks (red), up to time ``t``.

    Parameters
    ----------
    ax : matplotlib Axes
        Where to draw.
    sol : RiemannSolution
        From :func:`solve_riemann`.
    t : float
        The last time shown.
    x_half : float, optional
        Half the x range shown; from the waves' speeds when None.

    Returns
    -------
    matplotlib Axes
        ``ax``.

    Examples
    --------
    >>> from matplotlib.figure import Figure
    >>> from continuum.wave import diagrams, riemann
    >>> sol = riemann.solve(diagrams.thesis_piecewise(), (2.0, 1), (3.0, 1))
    >>> riemann_xt_axes(Figure().subplots(), sol, 0.5).get_title()
    'characteristics (grey), fans (green), shocks (red)'
    """
    half = x_half or _span(sol, t)
    tt = np.array([0.0, t])
    # characteristics of the constant states: the outer two start on the t = 0 axis,
    # the wedges between waves are entered through one wave and left through the other
    edges = [-math.inf] + [v for w in sol.waves for v in w.speed_range] + [math.inf]
    states = [sol.left] + [w.right for w in sol.waves]
    for k, st in enumerate(states):
        lo, hi = edges[2 * k], edges[2 * k + 1]
        c = float(sol.diagram.speed(st.rho, st.branch))
        if not math.isfinite(c):  # a state at a cusp of unbounded slope (the circle's jam)
            continue
        for seg in _characteristics(c, lo, hi, half, t):
            ax.plot(seg[0], seg[1], color="0.7", lw=0.6)
    for w in sol.waves:
        if w.kind == "shock":
            ax.plot(w.speed * tt, tt, color="tab:red", lw=2.2)
        else:
            a, b = (max(min(v, 1e6), -1e6) for v in w.speed_range)
            for s in np.linspace(a, b, 11):
                ax.plot(s * tt, tt, color="tab:green", lw=0.9)
    ax.set_xlim(-half, half)
    ax.set_ylim(0, t)
    ax.set_xlabel("x (jump at x = 0)")
    ax.set_ylabel("t")
    ax.set_title("characteristics (grey), fans (green), shocks (red)")
    return ax


def riemann_profile_axes(
    ax: Any, sol: RiemannSolution, t: float = 1.0, x_half: float | None = None
) -> Any:
    """The density profile at time ``t`` of an exact Riemann solution on ``ax``, each
    branch in its colour.

    Parameters
    ----------
    ax : matplotlib Axes
        Where to draw.
    sol : RiemannSolution
        From :func:`solve_riemann`.
    t : float
        The time of the profile.
    x_half : float, optional
        Half the x range shown; from the waves' speeds when None.

    Returns
    -------
    matplotlib Axes
        ``ax``.

    Examples
    --------
    >>> from matplotlib.figure import Figure
    >>> from continuum.wave import diagrams, riemann
    >>> sol = riemann.solve(diagrams.thesis_piecewise(), (2.0, 1), (3.0, 1))
    >>> riemann_profile_axes(Figure().subplots(), sol, 0.5).get_ylabel()
    'density rho'
    """
    half = x_half or _span(sol, t)
    x = np.linspace(-half, half, 2001)
    rho, br = sol.profile(x, t)
    for b, colour in BRANCH_COLOUR.items():
        sel = np.where(br == b, rho, np.nan)
        ax.plot(
            x,
            sel,
            color=colour,
            lw=2,
            label="upper branch (moving right)" if b > 0 else "lower branch (moving left)",
        )
    if math.isfinite(sol.diagram.rho_max):
        ax.axhline(sol.diagram.rho_max, color="k", ls=":", lw=1, label="rho_max (jam)")
    ax.set_xlabel("x")
    ax.set_ylabel("density rho")
    ax.set_title(f"profile at t = {t:g}: {sol.left.label()} | {sol.right.label()}")
    ax.legend(loc="best", fontsize=8)
    return ax


def march_figure(result: MarchResult, diagram: FundamentalDiagram, title: str = "") -> Figure:
    """Profiles at each output time, and rho(x, t) as an image (x across, t up)."""
    fig = Figure(figsize=(11, 4.5), layout="constrained")
    ax, bx = fig.subplots(1, 2)
    cmap = matplotlib.colormaps["viridis"]
    n = len(result.times)
    for k, (t, rho) in enumerate(zip(result.times, result.rho, strict=True)):
        ax.plot(result.x, rho, color=cmap(k / max(n - 1, 1)), lw=1.4, label=f"t = {t:g}")
    if math.isfinite(diagram.rho_max) and result.rho.max() > 0.5 * diagram.rho_max:
        ax.axhline(diagram.rho_max, color="k", ls=":", lw=1, label="rho_max")
    ax.set_xlabel("x")
    ax.set_ylabel("density rho")
    ax.legend(fontsize=7, ncol=2)
    ax.set_title("profiles")
    if n >= 2:
        im = bx.imshow(
            result.rho,
            origin="lower",
            aspect="auto",
            extent=(
                float(result.x[0]),
                float(result.x[-1]),
                float(result.times[0]),
                float(result.times[-1]),
            ),
            cmap="viridis",
            interpolation="nearest",
        )
        fig.colorbar(im, ax=bx, label="rho")
        if np.unique(result.branch).size > 1:
            bx.contour(
                result.x,
                result.times,
                result.branch.astype(float),
                levels=[0.0],
                colors="white",
                linewidths=1.2,
            )
            bx.set_title("rho(x, t); white: branch switches")
        else:
            side = "upper (moving right)" if result.branch[0, 0] > 0 else "lower (moving left)"
            bx.set_title(f"rho(x, t); every cell on the {side} branch")
    bx.set_xlabel("x")
    bx.set_ylabel("t")
    err = float(np.max(np.abs(result.mass_error)))
    fig.suptitle(
        f"{title or diagram.name}: {result.scheme} scheme, {result.steps} steps, "
        f"max relative mass error {err:.1e}"
    )
    return fig
