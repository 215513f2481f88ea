"""The Python API's figures of a run: the line-scan image, a snapshot, the scores and
the count statistics against box size, each on an Axes of the user's or a new one
(the figures themselves are :mod:`sandbox.draw`'s)."""

from __future__ import annotations

from typing import Any

from analysis.ladder import LadderRung

from ..config import ExperimentConfig
from ..draw import figures
from ..store.folder import column_names
from . import scoring
from .api import RunResult

__all__ = ["draw_dispersion", "draw_linescan", "draw_scores", "draw_snapshot", "ladders"]


def _new_axes(ax: Any) -> Any:
    if ax is not None:
        return ax
    import matplotlib.pyplot as plt

    return plt.subplots()[1]


def _sizes(config: ExperimentConfig) -> tuple[float, float | None]:
    gr = config.grains
    return (gr.width_m, gr.length_m) if gr.rice else (gr.diameter_m, None)


def draw_linescan(result: RunResult, chute: str, ax: Any = None) -> Any:
    """A chute's line-scan exit image (position across against exit time, grains to
    scale) on ``ax`` (default: a new one); returns the Axes.

    Parameters
    ----------
    result : RunResult
        A run, in memory or read back.
    chute : str
        One of its chutes.
    ax : matplotlib Axes, optional
        Where to draw; a new figure's without it.

    Returns
    -------
    matplotlib Axes
        The Axes drawn on.

    Raises
    ------
    ValueError
        A chute the run does not have, or one that was not scored.

    Examples
    --------
    >>> import sandbox
    >>> small = {"feed": {"batches": 4}, "score": {"frames": 4, "box_m": 0.005},
    ...          "chutes": [{"kind": "straight", "width_m": 0.05, "length_m": 0.3}]}
    >>> config = sandbox.configure(small)
    >>> sandbox.draw_linescan(sandbox.simulate(config), "straight").get_xlabel()
    'x across the exit, from the left wall (m)'
    """
    if chute not in result.exits or chute not in result.scores:
        raise ValueError(f"chute = {chute!r} is not allowed: one of {sorted(result.exits)}")
    if not result.scores[chute]:
        raise ValueError(f"chute {chute!r} was not scored: it has no line-scan image")
    ex = result.exits[chute]
    width, length = _sizes(result.config)
    return figures.linescan_axes(
        _new_axes(ax),
        chute,
        ex["x"],
        ex["t"],
        result.scores[chute],
        width,
        length,
        -ex["angle"],  # the scan sees the front of a grain first: the image is mirrored
    )


def draw_snapshot(result: RunResult, chute: str, t: float | None = None, ax: Any = None) -> Any:
    """A chute with its grains at snapshot time ``t`` (default: the first) on ``ax``;
    returns the Axes.

    Parameters
    ----------
    result : RunResult
        A run with snapshots (``snapshot_times_s``).
    chute : str
        The chute's name.
    t : float, optional
        The snapshot time (s); the first when None.
    ax : matplotlib Axes, optional
        Where to draw; a new figure's when None.

    Returns
    -------
    matplotlib Axes
        The axes drawn on.

    Raises
    ------
    ValueError
        For a chute without snapshots, or a time it has no snapshot of.

    Examples
    --------
    >>> import sandbox
    >>> small = {"feed": {"batches": 4}, "score": {"frames": 4, "box_m": 0.005},
    ...          "chutes": [{"kind": "straight", "width_m": 0.05, "length_m": 0.3}]}
    >>> config = sandbox.configure(small, snapshot_times_s=[0.1])
    >>> sandbox.draw_snapshot(sandbox.simulate(config), "straight").get_title()
    'straight: 100 grains'
    """
    snaps = result.snapshots.get(chute, {})
    if not snaps:
        raise ValueError(f"chute {chute!r} has no snapshots (set snapshot_times_s)")
    t = min(snaps) if t is None else t
    if t not in snaps:
        raise ValueError(f"t = {t!r} is not allowed: one of the snapshot times {sorted(snaps)}")
    config = result.config
    width, length = _sizes(config)
    chute_obj = next(c for c in config.chutes if c.name == chute)
    return figures.snapshot_axes(_new_axes(ax), chute_obj, snaps[t], width, length)


def draw_scores(result: RunResult, key: str = "yield_loss", ax: Any = None) -> Any:
    """A bar per chute of one score (with its standard error where there is one) on
    ``ax``; returns the Axes.

    Parameters
    ----------
    result : RunResult
        A run, from :func:`~sandbox.simulate` or :func:`~sandbox.load_result`.
    key : str
        The score, a key of ``result.scores[chute]`` (yield loss by default).
    ax : matplotlib Axes, optional
        Where to draw; a new figure's when None.

    Returns
    -------
    matplotlib Axes
        The axes drawn on.

    Raises
    ------
    ValueError
        For a score the run does not have.

    Examples
    --------
    >>> import sandbox
    >>> small = {"feed": {"batches": 4}, "score": {"frames": 4, "box_m": 0.005},
    ...          "chutes": [{"kind": "straight", "width_m": 0.05, "length_m": 0.3}]}
    >>> config = sandbox.configure(small)
    >>> sandbox.draw_scores(sandbox.simulate(config)).get_ylabel()
    'yield loss (%)'
    """
    return figures.score_axes(_new_axes(ax), result.scores, key)


def ladders(result: RunResult) -> dict[str, list[LadderRung]]:
    """Per chute, the count statistics against box size on its scored frames.

    Parameters
    ----------
    result : RunResult
        A run's result.

    Returns
    -------
    dict
        Per scored chute, its rungs from the smallest box to the largest.
    """
    exits = {n: {c: a[c] for c in column_names(a)} for n, a in result.exits.items()}
    return scoring.run_ladders(result.config, exits, result.scores)


def draw_dispersion(result: RunResult, statistic: str = "dispersion", ax: Any = None) -> Any:
    """One count statistic (``dispersion``, ``morisita``, ``morisita_std``, ``chi2_p``)
    against box size, a line per chute, on ``ax``; returns the Axes.

    Parameters
    ----------
    result : RunResult
        A run, from :func:`~sandbox.simulate` or :func:`~sandbox.load_result`.
    statistic : str
        One of ``dispersion``, ``morisita``, ``morisita_std`` or ``chi2_p``.
    ax : matplotlib Axes, optional
        Where to draw; a new figure's when None.

    Returns
    -------
    matplotlib Axes
        The axes drawn on.

    Raises
    ------
    ValueError
        For a statistic not among those above.

    Examples
    --------
    >>> import sandbox
    >>> small = {"feed": {"batches": 4}, "score": {"frames": 4, "box_m": 0.005},
    ...          "chutes": [{"kind": "straight", "width_m": 0.05, "length_m": 0.3}]}
    >>> config = sandbox.configure(small)
    >>> sandbox.draw_dispersion(sandbox.simulate(config)).get_xlabel()
    'box size (mm)'
    """
    return figures.ladder_axes(_new_axes(ax), ladders(result), statistic)
