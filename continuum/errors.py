"""Error types of the continuum package.

All are ``ValueError`` subclasses (or ``ArithmeticError`` for a failed march),
so callers can catch bad input without importing this module; every message
names the field or the time and place, the value and what is allowed.
"""

from __future__ import annotations

from typing import Any


class ContinuumError(ValueError):
    """A diagram, grid, state or solver setting is not allowed."""


class DiagramError(ContinuumError):
    """A fundamental diagram is malformed: negative flux, several maxima, not closed."""


class CFLError(ArithmeticError):
    """A time step could not be brought inside the CFL limit."""


class StateError(ArithmeticError):
    """The march produced NaN or a density outside [0, rho_max] beyond round-off."""


def bad(key: str, value: Any, allowed: str) -> ContinuumError:
    """Build the standard message: ``key = value: allowed``.

    Parameters
    ----------
    key : str
        The case file's key.
    value : object
        The value read.
    allowed : str
        What is allowed, in words.

    Returns
    -------
    ContinuumError
        The error, to raise.
    """
    return ContinuumError(f"{key} = {value!r} is not allowed: {allowed}")


__all__ = [
    "CFLError",
    "ContinuumError",
    "DiagramError",
    "StateError",
    "bad",
]
