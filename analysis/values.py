"""Checks of single numbers, shared by every package: a value is a finite number (never
a boolean) within its bounds, or a whole number within its range. Each check returns
the words of what is allowed where the value breaks it (None where it does not), so
that each package raises its own error in its own words: :mod:`analysis` a
``ValueError``, ``sandbox.config.values`` a ``ConfigError`` naming the key."""

from __future__ import annotations

import math
from typing import Any

__all__ = ["check_number", "is_number", "number_rule", "whole_rule"]


def is_number(value: Any) -> bool:
    """A finite int or float, not a boolean.

    Parameters
    ----------
    value : object
        Anything.

    Returns
    -------
    bool
        Whether it is a finite int or float and not a boolean.
    """
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def number_rule(
    value: Any,
    *,
    lo: float | None = None,
    hi: float | None = None,
    lo_open: bool = False,
    unit: str = "",
) -> str | None:
    """None if ``value`` is a finite number in ``[lo, hi]`` (``(lo, hi]`` with
    ``lo_open``); else what is allowed, e.g. ``"a finite number > 0 and <= 1 (metres)"``.

    Parameters
    ----------
    value : object
        The value.
    lo, hi : float or None
        The bounds; None for none on that side.
    lo_open : bool
        ``lo`` itself is not allowed.
    unit : str
        The unit the rule gives the bounds in.

    Returns
    -------
    str or None
        None, or the rule ``value`` breaks.

    Examples
    --------
    >>> number_rule(0.5, lo=0, hi=1) is None, number_rule(True, lo=0)
    (True, 'a finite number >= 0')
    """
    ok = is_number(value)
    if ok and lo is not None:
        ok = value > lo if lo_open else value >= lo
    if ok and hi is not None:
        ok = value <= hi
    if ok:
        return None
    rng = []
    if lo is not None:
        rng.append(f"{'>' if lo_open else '>='} {lo}")
    if hi is not None:
        rng.append(f"<= {hi}")
    return (
        "a finite number"
        + (" " + " and ".join(rng) if rng else "")
        + (f" ({unit})" if unit else "")
    )


def whole_rule(value: Any, *, lo: int, hi: int | None = None) -> str | None:
    """None if ``value`` is a whole number (an int, not a boolean) in ``[lo, hi]``;
    else what is allowed.

    Parameters
    ----------
    value : object
        The value.
    lo : int
        The least value allowed.
    hi : int or None
        The greatest value allowed; None for no upper bound.

    Returns
    -------
    str or None
        None, or the rule ``value`` breaks.
    """
    if isinstance(value, int) and not isinstance(value, bool) and value >= lo:
        if hi is None or value <= hi:
            return None
    return f"a whole number >= {lo}" + (f" and <= {hi}" if hi else "")


def check_number(key: str, value: Any, **bounds: Any) -> None:
    """A ``ValueError`` naming ``key``, the value and what is allowed, where ``value``
    breaks :func:`number_rule` with ``bounds``.

    Parameters
    ----------
    key : str
        The name the message gives the value.
    value : object
        The value.
    **bounds
        The bounds of :func:`number_rule` (``lo``, ``hi``, ``lo_open``, ``unit``).

    Raises
    ------
    ValueError
        ``value`` breaks the rule.
    """
    rule = number_rule(value, **bounds)
    if rule is not None:
        raise ValueError(f"{key} = {value!r} is not allowed: {rule}")
