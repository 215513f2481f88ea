"""Checks of single configuration values, each raising a :class:`~sandbox.ConfigError` that
names the key, the value and what is allowed."""

from __future__ import annotations

from typing import Any

from analysis.values import number_rule, whole_rule

from ..errors import bad, check_name

__all__ = ["check_choice", "check_int", "check_name", "check_number"]


def check_number(
    key: str,
    value: Any,
    *,
    lo: float | None = None,
    hi: float | None = None,
    lo_open: bool = False,
    unit: str = "",
) -> None:
    """A :class:`~sandbox.ConfigError` naming ``key`` where ``value`` is not a finite number
    within the bounds (the rule of :func:`analysis.values.number_rule`).

    Parameters
    ----------
    key : str
        The configuration key, as the message names it.
    value : object
        The value read.
    lo, hi : float or None
        The bounds; None for none on that side.
    lo_open : bool
        ``lo`` itself is not allowed.
    unit : str
        The unit the message gives the bounds in.

    Raises
    ------
    ConfigError
        ``value`` is not a finite number within the bounds.
    """
    rule = number_rule(value, lo=lo, hi=hi, lo_open=lo_open, unit=unit)
    if rule is not None:
        raise bad(key, value, rule)


def check_int(key: str, value: Any, *, lo: int, hi: int | None = None) -> None:
    """A :class:`~sandbox.ConfigError` naming ``key`` where ``value`` is not a whole number in
    ``[lo, hi]`` (:func:`analysis.values.whole_rule`).

    Parameters
    ----------
    key : str
        The configuration key, as the message names it.
    value : object
        The value read.
    lo : int
        The least value allowed.
    hi : int or None
        The greatest value allowed; None for no upper bound.

    Raises
    ------
    ConfigError
        ``value`` is not a whole number in ``[lo, hi]``.
    """
    rule = whole_rule(value, lo=lo, hi=hi)
    if rule is not None:
        raise bad(key, value, rule)


def check_choice(key: str, value: Any, choices: tuple[str, ...]) -> None:
    """A :class:`~sandbox.ConfigError` naming ``key`` where ``value`` is not one of ``choices``.

    Parameters
    ----------
    key : str
        The configuration key, as the message names it.
    value : object
        The value read.
    choices : tuple of str
        What is allowed.

    Raises
    ------
    ConfigError
        ``value`` is not one of ``choices``.
    """
    if value not in choices:
        raise bad(key, value, "one of " + ", ".join(repr(c) for c in choices))
