"""Error types users can catch.

Every configuration problem raises :class:`ConfigError`, a ``ValueError`` whose
message names the key, the value given and what is allowed.
"""

from __future__ import annotations

import re
from typing import Any


class ConfigError(ValueError):
    """A configuration value is missing, unknown or out of range."""


class ResultsError(ValueError):
    """A results folder or file is missing, malformed or from an unknown version."""


def bad(key: str, value: Any, allowed: str) -> ConfigError:
    """Build the standard message: ``key = value: allowed``.

    Parameters
    ----------
    key : str
        The configuration key.
    value : object
        The value read.
    allowed : str
        What is allowed, in words.

    Returns
    -------
    ConfigError
        The error, to raise.
    """
    return ConfigError(f"{key} = {value!r} is not allowed: {allowed}")


NAME_CHARACTERS = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]*")
NAME_MAX = 64
"""A name that goes into a path (a run's, a sweep's, a chute's): one path component of
letters, digits, '.', '-' and '_', starting with a letter or digit, at most 64 long."""


def check_name(key: str, value: Any, max_len: int = NAME_MAX) -> None:
    """Refuse a name that is not one safe path component (``../x``, ``/tmp/x``, a name
    longer than a file name may be).

    Parameters
    ----------
    key : str
        The key the name was read from.
    value : object
        The name.
    max_len : int
        Its greatest length.

    Raises
    ------
    ConfigError
        Not one safe path component of at most ``max_len`` characters.

    Examples
    --------
    >>> check_name("name", "../../x")
    Traceback (most recent call last):
    ...
    sandbox.errors.ConfigError: name = '../../x' is not allowed: one path component of \
letters, digits, '.', '-' and '_', starting with a letter or digit, at most 64 characters
    """
    if not (isinstance(value, str) and len(value) <= max_len and NAME_CHARACTERS.fullmatch(value)):
        raise bad(
            key,
            value,
            "one path component of letters, digits, '.', '-' and '_', starting with a "
            f"letter or digit, at most {max_len} characters",
        )


__all__ = [
    "ConfigError",
    "ResultsError",
    "bad",
    "check_name",
]
