"""A configuration to and from TOML: every table and key checked (an unknown key is
refused with the allowed ones), and the fully resolved configuration written back so
that a run folder's ``config.toml`` reproduces the run."""

from __future__ import annotations

import dataclasses
import tomllib
from dataclasses import fields
from pathlib import Path
from typing import Any

import tomli_w

from analysis.ejection import EjectorArray

from ..errors import ConfigError, bad
from ..geometry import CHUTE_KINDS, Chute
from .experiment import ExperimentConfig
from .sections import FeedConfig, GrainConfig, PhysicsConfig, ScoreConfig

SECTIONS: dict[str, type] = {  # the tables of a configuration file and their types
    "physics": PhysicsConfig,
    "grains": GrainConfig,
    "feed": FeedConfig,
    "score": ScoreConfig,
    "ejector": EjectorArray,
}


def _build(cls: type, table: Any, where: str, extra: dict[str, Any] | None = None) -> Any:
    """Make ``cls`` from a TOML table, refusing unknown keys and wrong types."""
    if not isinstance(table, dict):
        raise bad(where, table, "a table")
    names = {f.name: f for f in fields(cls) if f.init}
    kwargs: dict[str, Any] = dict(extra or {})
    for key, value in table.items():
        if key not in names:
            raise ConfigError(
                f"{where}.{key} is not a known key (value {value!r}); allowed keys: "
                + ", ".join(sorted(k for k in names if k not in kwargs))
            )
        ftype = names[key].type  # a string: annotations are postponed
        if ftype == "float" and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        kwargs[key] = value
    try:
        return cls(**kwargs)
    except ConfigError:
        raise
    except (TypeError, ValueError) as exc:  # e.g. analysis.EjectorArray's own checks
        raise ConfigError(str(exc)) from None


def _chute_from_table(table: Any, i: int) -> Chute:
    where = f"chutes[{i}]"
    if not isinstance(table, dict):
        raise bad(where, table, "a [[chutes]] table")
    kind = table.get("kind")
    if not isinstance(kind, str) or kind not in CHUTE_KINDS:  # a list or table is no kind
        raise bad(f"{where}.kind", kind, "one of " + ", ".join(repr(k) for k in CHUTE_KINDS))
    rest = {k: v for k, v in table.items() if k != "kind"}
    rest.setdefault("name", kind)
    return _build(CHUTE_KINDS[kind], rest, where)


def _grain_type(table: Any, i: int) -> GrainConfig:
    """One [[grain_types]] table; its errors name it, not [grains]."""
    where = f"grain_types[{i}]"
    try:
        return _build(GrainConfig, table, where)
    except ConfigError as exc:
        raise ConfigError(str(exc).replace("grains.", f"{where}.", 1)) from None


def from_dict(data: dict[str, Any]) -> ExperimentConfig:
    """Build and validate an :class:`~sandbox.ExperimentConfig` from parsed TOML."""
    top = {f.name for f in fields(ExperimentConfig)}
    kwargs: dict[str, Any] = {}
    for key, value in data.items():
        if key not in top:
            raise ConfigError(
                f"{key} is not a known top-level key (value {value!r}); "
                "allowed: " + ", ".join(sorted(top))
            )
        if key in SECTIONS:
            kwargs[key] = _build(SECTIONS[key], value, key)
        elif key == "chutes":
            if not isinstance(value, list):
                raise bad("chutes", value, "a list of [[chutes]] tables")
            kwargs[key] = tuple(_chute_from_table(t, i) for i, t in enumerate(value))
        elif key == "grain_types":
            if not isinstance(value, list):
                raise bad("grain_types", value, "a list of [[grain_types]] tables")
            kwargs[key] = tuple(_grain_type(t, i) for i, t in enumerate(value))
        elif key == "snapshot_times_s":
            if not isinstance(value, list):
                raise bad(key, value, "a list of times in seconds")
            kwargs[key] = tuple(
                float(v) if isinstance(v, int) and not isinstance(v, bool) else v for v in value
            )
        elif (
            key == "trajectory_interval_s"
            and isinstance(value, int)
            and not isinstance(value, bool)
        ):
            kwargs[key] = float(value)
        else:
            kwargs[key] = value
    return ExperimentConfig(**kwargs)


def read_toml(path: str | Path, what: str = "configuration file") -> dict[str, Any]:
    """Parsed TOML, with a ConfigError naming the file when it is missing or malformed."""
    path = Path(path)
    try:
        with path.open("rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError:
        raise ConfigError(f"{what} {str(path)!r} does not exist") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML: {exc}") from None
    except RecursionError:
        raise ConfigError(f"{path}: not valid TOML: it is nested too deeply") from None
    except UnicodeDecodeError:
        raise ConfigError(f"{path}: not valid TOML: it is not UTF-8 text") from None
    except IsADirectoryError:
        raise ConfigError(f"{what} {str(path)!r} is a folder, not a file") from None
    except OSError as exc:
        raise ConfigError(f"{what} {str(path)!r} cannot be read: {exc.strerror}") from None


def load(path: str | Path) -> ExperimentConfig:
    """Read a TOML configuration file.

    Parameters
    ----------
    path : str or Path
        The TOML file; keys not given take their defaults.

    Returns
    -------
    ExperimentConfig
        The checked configuration.

    Raises
    ------
    ConfigError
        When the file is missing, not TOML, or a value is not allowed (one line naming
        the key, the value and what is allowed).

    Examples
    --------
    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     path = Path(tmp) / "c.toml"
    ...     _ = path.write_text("seed = 7\\n[feed]\\nbatches = 3\\n")
    ...     config = load(path)
    >>> config.seed, config.feed.batches
    (7, 3)
    """
    return from_dict(read_toml(path))


def to_dict(config: ExperimentConfig) -> dict[str, Any]:
    """The fully resolved configuration as plain TOML-ready data."""
    out: dict[str, Any] = {
        "name": config.name,
        "seed": config.seed,
        "snapshot_times_s": list(config.snapshot_times_s),
        "trajectory_interval_s": config.trajectory_interval_s,
        "trajectory_every_grain": config.trajectory_every_grain,
    }
    for key in SECTIONS:
        out[key] = dataclasses.asdict(getattr(config, key))
    if config.grain_types:
        out["grain_types"] = [dataclasses.asdict(t) for t in config.grain_types]
    out["chutes"] = [_chute_dict(c) for c in config.chutes]
    return out


OPTIONAL_CHUTE_KEYS = {"incline_deg": None, "large": False}
"""Chute keys written only where they differ from their default, so that a
configuration without them reads and hashes as it did before they existed."""


def _chute_dict(chute: Any) -> dict[str, Any]:
    d = {"kind": chute.kind, **dataclasses.asdict(chute)}
    for key, default in OPTIONAL_CHUTE_KEYS.items():
        if d.get(key) == default and type(d.get(key)) is type(default):
            d.pop(key)
    return d


def to_toml(config: ExperimentConfig) -> str:
    """TOML text that :func:`load` reads back to an equal configuration."""
    return tomli_w.dumps(to_dict(config))
