"""Checks of single configuration values, each raising a :class:`ConfigError` that
names the key, the value and what is allowed."""

from __future__ import annotations

import math
from typing import Any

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
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
    if ok and lo is not None:
        ok = value > lo if lo_open else value >= lo
    if ok and hi is not None:
        ok = value <= hi
    if not ok:
        rng = []
        if lo is not None:
            rng.append(f"{'>' if lo_open else '>='} {lo}")
        if hi is not None:
            rng.append(f"<= {hi}")
        raise bad(
            key,
            value,
            "a finite number"
            + (" " + " and ".join(rng) if rng else "")
            + (f" ({unit})" if unit else ""),
        )


def check_int(key: str, value: Any, *, lo: int, hi: int | None = None) -> None:
    if (
        not isinstance(value, int)
        or isinstance(value, bool)
        or value < lo
        or (hi is not None and value > hi)
    ):
        raise bad(key, value, f"a whole number >= {lo}" + (f" and <= {hi}" if hi else ""))


def check_choice(key: str, value: Any, choices: tuple[str, ...]) -> None:
    if value not in choices:
        raise bad(key, value, "one of " + ", ".join(repr(c) for c in choices))
