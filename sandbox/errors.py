"""Error types users can catch.

Every configuration problem raises :class:`ConfigError`, a ``ValueError`` whose
message names the key, the value given and what is allowed.
"""

from __future__ import annotations

from typing import Any


class ConfigError(ValueError):
    """A configuration value is missing, unknown or out of range."""


class ResultsError(ValueError):
    """A results folder or file is missing, malformed or from an unknown version."""


def bad(key: str, value: Any, allowed: str) -> ConfigError:
    """Build the standard message: ``key = value: allowed``."""
    return ConfigError(f"{key} = {value!r} is not allowed: {allowed}")
