"""The sweep file: many experiments from one base configuration.

A sweep file (TOML) names a base configuration and the axes to vary::

    name = "e-vs-geometry"
    base = "two_chutes.toml"      # relative to the sweep file; or a [base] table; or absent
    replicates = 3                # seed replicates of every point

    [axes]                        # the cartesian product of these values
    "physics.restitution_grain_grain" = [0.1, 0.4]
    "feed.batches" = [4, 8]

or, instead of ``[axes]``, a list of points, each a table of settings::

    [[points]]
    "physics.restitution_grain_grain" = 0.1
    [[points]]
    "physics.restitution_grain_grain" = 0.4
    "feed.batches" = 4

A setting is a dotted key into the configuration (``physics.dt_s``, ``seed``),
``chutes`` (a list of chute tables replacing the base's), or
``chutes.<name>.<key>`` (one parameter of the base's chute called ``<name>``;
``*`` for every chute). Nested tables (``[axes.physics]``) mean the same as
dotted keys.

Every run is a pure function of its resolved configuration, seed inside:
replicate ``r`` has the seed drawn from ``SeedSequence(seed, spawn_key=(r,))``
(the same for every point, so that points are compared on common random
numbers). A run lives in ``DIR/runs/<hash>/`` (the hash of its resolved
configuration), with the layout of ``chute run``; ``DIR/table.csv`` lists every
run and chute with its parameters, status, wall time and scores. Re-running
the same sweep skips completed runs, continues killed or interrupted ones from
their checkpoints (as ``chute run --resume``) and redoes failed ones.
"""

from __future__ import annotations

import copy
import functools
import hashlib
import json
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from itertools import product
from pathlib import Path
from typing import Any

import numpy as np
import tomli_w

from .. import config as cfgmod
from ..config import ExperimentConfig
from ..errors import ConfigError, bad, check_name

_TOP = {"name", "base", "replicates", "axes", "points"}
MAX_RUNS = 100_000
"""The most runs (points times replicates) a sweep may have: a sweep file of a few
lines could otherwise ask for 10^8 runs, their list alone gigabytes."""


@dataclass(frozen=True)
class SweepPoint:
    """One run of a sweep: its settings, replicate, resolved configuration and hash."""

    index: int
    settings: dict[str, Any]
    replicate: int
    config: ExperimentConfig
    key: str

    @property
    def labels(self) -> dict[str, str]:
        """The settings as short text, for tables and plots."""
        return {k: label(v) for k, v in self.settings.items()}


@dataclass(frozen=True)
class Sweep:
    """A parsed sweep: the base configuration (as plain data) and its points' settings."""

    name: str
    base: dict[str, Any]
    settings: tuple[dict[str, Any], ...]
    replicates: int
    keys: tuple[str, ...]
    source: dict[str, Any] = field(default_factory=dict)

    def points(self) -> list[SweepPoint]:
        """Every run, in order: settings outer, replicates inner.

        Returns
        -------
        list of SweepPoint
            The points, each with its index, settings, replicate, seed and configuration.
        """
        return list(self._points)

    @functools.cached_property
    def _points(self) -> tuple[SweepPoint, ...]:
        # resolved and validated once: each point builds a whole configuration
        out: list[SweepPoint] = []
        for s in self.settings:
            for r in range(self.replicates):
                cfg = resolve(self.base, s, r)
                out.append(SweepPoint(len(out), s, r, cfg, config_hash(cfg)))
        return tuple(out)


def label(value: Any) -> str:
    """Short text for a setting's value: chute lists by their names."""
    if isinstance(value, list) and value and all(isinstance(v, dict) for v in value):
        return "+".join(str(v.get("name", v.get("kind", "?"))) for v in value)
    if isinstance(value, dict):
        return str(value.get("name", json.dumps(value, sort_keys=True)))
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)


def config_hash(config: ExperimentConfig) -> str:
    """16 hex digits of the SHA-256 of the resolved configuration (canonical JSON)."""
    text = json.dumps(cfgmod.to_dict(config), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def replicate_seed(seed: int, replicate: int) -> int:
    """The seed of replicate ``replicate``: an independent stream spawned from ``seed``."""
    state = np.random.SeedSequence(seed, spawn_key=(replicate,)).generate_state(1, np.uint64)
    return int(state[0] >> np.uint64(1))  # the configuration allows seeds < 2**63


def _flatten(table: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested tables as dotted keys: ``{"physics": {"dt_s": v}}`` is ``{"physics.dt_s": v}``."""
    out: dict[str, Any] = {}
    for k, v in table.items():
        if isinstance(v, dict):
            out.update(_flatten(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def _apply(data: dict[str, Any], key: str, value: Any) -> None:
    """Set one dotted setting in a configuration's plain data, in place."""
    parts = key.split(".")
    if parts[0] == "chutes":
        if len(parts) == 1:
            chutes = value if isinstance(value, list) else [value]
            if not chutes or not all(isinstance(c, dict) for c in chutes):
                raise bad(key, value, "a chute table or a list of chute tables")
            data["chutes"] = copy.deepcopy(chutes)
            return
        if len(parts) != 3:
            raise bad(key, value, "a setting 'chutes', or 'chutes.<name>.<key>'")
        name, field_ = parts[1], parts[2]
        hits = [c for c in data["chutes"] if name in ("*", c.get("name", c.get("kind")))]
        if not hits:
            names = [c.get("name", c.get("kind")) for c in data["chutes"]]
            raise bad(key, value, f"a chute of the base configuration: one of {names} or '*'")
        for c in hits:
            c[field_] = value
        return
    node = data
    for p in parts[:-1]:
        if not isinstance(node.get(p), dict):
            raise bad(key, value, f"a setting inside a known section ({p!r} is not one)")
        node = node[p]
    node[parts[-1]] = value


def resolve(
    base: dict[str, Any],
    settings: dict[str, Any],
    replicate: int,
    *,
    apply: Callable[[dict[str, Any], str, Any], None] | None = None,
    what: str = "sweep point",
) -> ExperimentConfig:
    """The validated configuration of one run: ``settings`` put on a copy of ``base``
    by ``apply`` (a sweep's dotted keys by default), seeded as replicate ``replicate``
    of the base's seed; a refusal names ``what`` and its settings."""
    data = copy.deepcopy(base)
    for key, value in settings.items():
        (apply or _apply)(data, key, value)
    data["seed"] = replicate_seed(int(data.get("seed", 1)), replicate)
    try:
        return cfgmod.from_dict(data)
    except ConfigError as exc:
        where = ", ".join(f"{k} = {label(v)}" for k, v in settings.items()) or "the base"
        raise ConfigError(f"{what} ({where}, replicate {replicate}): {exc}") from None


def base_of(data: dict[str, Any], folder: Path | None) -> dict[str, Any]:
    """The resolved base configuration of a sweep or study file, as plain data: ``base``
    a path (relative to ``folder``), a ``[base]`` table, or absent (the built-in one)."""
    spec = data.get("base", {})
    if isinstance(spec, str):
        return cfgmod.to_dict(cfgmod.load((folder or Path.cwd()) / spec))
    if isinstance(spec, dict):
        return cfgmod.to_dict(cfgmod.from_dict(spec))
    raise bad("base", spec, "a path to a configuration file or a [base] table")


def from_dict(data: dict[str, Any], folder: Path | None = None) -> Sweep:
    """Parse and check a sweep (every point's configuration is built and validated)."""
    if not isinstance(data, dict):
        raise bad("sweep", data, "a table")
    unknown = sorted(set(data) - _TOP)
    if unknown:
        raise ConfigError(
            f"{unknown[0]} is not a known sweep key; allowed: " + ", ".join(sorted(_TOP))
        )
    name = data.get("name", "sweep")
    check_name("name", name)  # it becomes the default output folder's name
    reps = data.get("replicates", 1)
    if not isinstance(reps, int) or isinstance(reps, bool) or not 1 <= reps <= 10_000:
        raise bad("replicates", reps, "a whole number from 1 to 10000")
    base = base_of(data, folder)
    if "axes" in data and "points" in data:
        raise ConfigError(
            "a sweep has [axes] (a cartesian product) or [[points]] (a list), not both"
        )
    settings: list[dict[str, Any]]
    if "axes" in data:
        if not isinstance(data["axes"], dict) or not data["axes"]:
            raise bad("axes", data["axes"], "a table of settings, each a list of values")
        axes = _flatten(data["axes"])
        for k, v in axes.items():
            if not isinstance(v, list) or not v:
                raise bad(f"axes.{k}", v, "a non-empty list of values")
        keys = tuple(axes)
        count = math.prod(len(v) for v in axes.values())
        if count * reps > MAX_RUNS:  # counted before a list of them is built
            raise bad("axes", f"{' x '.join(str(len(v)) for v in axes.values())} values",
                      f"a sweep of at most {MAX_RUNS} runs (points x replicates); this one "
                      f"has {count * reps:.3g}")  # fmt: skip
        settings = [dict(zip(keys, combo, strict=True)) for combo in product(*axes.values())]
    elif "points" in data:
        pts = data["points"]
        if not isinstance(pts, list) or not pts or not all(isinstance(p, dict) for p in pts):
            raise bad("points", pts, "a non-empty list of [[points]] tables")
        if len(pts) * reps > MAX_RUNS:
            raise bad("points", f"{len(pts)} points",
                      f"a sweep of at most {MAX_RUNS} runs (points x replicates)")  # fmt: skip
        settings = [_flatten(p) for p in pts]
        keys = tuple(dict.fromkeys(k for s in settings for k in s))
    else:
        settings, keys = [{}], ()
    sweep = Sweep(name, base, tuple(settings), reps, keys, source=data)
    points = sweep.points()  # builds and validates every configuration now
    seen: dict[str, int] = {}
    for p in points:
        if p.key in seen:
            raise ConfigError(
                f"sweep points {seen[p.key]} and {p.index} resolve to the same configuration "
                f"({p.labels}); remove the duplicate"
            )
        seen[p.key] = p.index
    return sweep


def load(path: str | Path) -> Sweep:
    """Read a sweep file; a relative ``base`` path is taken from the sweep file's folder."""
    path = Path(path)
    return from_dict(cfgmod.read_toml(path, "sweep file"), path.parent)


def sweep_toml(sweep: Sweep) -> str:
    """The sweep as run: the base resolved inline, so the folder stands alone."""
    data: dict[str, Any] = {"name": sweep.name, "replicates": sweep.replicates, "base": sweep.base}
    if "axes" in sweep.source:
        data["axes"] = _flatten(sweep.source["axes"])
    elif "points" in sweep.source:
        data["points"] = list(sweep.settings)
    return tomli_w.dumps(data)
