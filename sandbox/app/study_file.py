"""The study file of ``chute optimize``: which designs to search, for what, how long.

A study file (TOML) has the sweep file's conventions (a base configuration, dotted
keys, ``chutes.<name>.<key>``), and says what to vary within which bounds, what to
minimise, under which constraints::

    name = "taper"
    base = "two_chutes.toml"     # relative to the study file; or a [base] table
    chute = "tapered"            # whose scores count (needed when the base has several)
    trials = 16                  # designs tried
    batch = 2                    # designs run at once, each with its replicates
    replicates = 3               # runs per design, on the same seeds for every design
    seed = 1                     # the sampler's seed
    sampler = "tpe"              # tpe, gp, nsga2 or random

    [objective]
    minimize = "yield_loss"      # or maximize = "..."; [[objectives]] for several

    [[constraints]]
    score = "removal_efficiency" # a score's mean over the replicates ...
    min = 0.95
    [[constraints]]
    parameter = "chutes.tapered.outlet_width_m"   # ... or a parameter, before any run
    min = 0.03

    [parameters]
    "chutes.tapered.outlet_width_m" = { low = 0.02, high = 0.1 }
    "ejector.open_time_s" = { low = 5e-4, high = 4e-3, log = true }
    "ejector.valves_per_defect" = { low = 1, high = 3, int = true }
    "chutes.s.left_m[1]" = { low = 0.0, high = 0.04 }    # one control point of a list
    "grains.shape" = { choice = ["disk", "rice"] }

    [validate]
    designs = 1                  # the best designs re-run ...
    seeds = 10                   # ... on this many fresh seeds, paired with the base

Everything is checked before the first run: unknown keys, reversed bounds, a choice
that is not a list, replicates below 2, every parameter at each of its bounds (the
others at the base's values) giving a configuration the toolkit accepts, and
constraints that no design within the bounds can meet.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .. import config as cfgmod
from ..config import ExperimentConfig
from ..errors import ConfigError, bad, check_name
from .sweep_file import _apply, _flatten, base_of, label
from .sweep_file import resolve as sweep_resolve

_TOP = {"name", "base", "chute", "trials", "batch", "replicates", "seed", "sampler",
        "objective", "objectives", "constraints", "parameters", "validate"}  # fmt: skip
SAMPLERS = ("tpe", "gp", "nsga2", "random")
OBJECTIVE_KEYS = (
    "yield_loss", "removal_efficiency", "collateral_hits", "p_no_collateral",
    "collateral_index", "c_donnelly", "c_km_z", "dispersion", "morisita", "m",
    "touching_fraction", "feed_rate_t_h", "feed_rate_t_h_per_m", "feed_rate_grains_s",
)  # fmt: skip
"""The scores a study can minimise, maximise or constrain."""
FRACTIONS = ("yield_loss", "removal_efficiency", "p_no_collateral", "touching_fraction")
"""Scores that are shares, between 0 and 1."""
MAX_TRIALS = 10_000
MAX_PARAMETERS = 64
VALIDATION_OFFSET = 1_000_000
"""Validation seeds are replicates ``VALIDATION_OFFSET + j`` of the base's seed: none
of them is a seed of the search."""
_INDEX = re.compile(r"^(.*)\[(\d+)\]$")


@dataclass(frozen=True)
class Parameter:
    """One searched setting: a float (``log``: searched on a log scale), a whole
    number, or one of ``choices``."""

    key: str
    kind: str
    """``float``, ``int`` or ``choice``."""
    low: float | None = None
    high: float | None = None
    log: bool = False
    choices: tuple[Any, ...] = ()

    def bounds(self) -> tuple[Any, ...]:
        """The values at the ends of the range (every choice, for a choice).

        Returns
        -------
        tuple
            The low and high ends, or the choices.
        """
        return self.choices if self.kind == "choice" else (self.low, self.high)

    def holds(self, value: Any) -> bool:
        """Whether ``value`` is one this parameter can take.

        Parameters
        ----------
        value : object
            A candidate value, such as the base configuration's own.

        Returns
        -------
        bool
            True when it is one of the choices, or a number (a whole one for ``int``)
            within the bounds.
        """
        if self.kind == "choice":
            return value in self.choices
        if isinstance(value, bool) or not isinstance(value, int | float):
            return False
        if self.kind == "int" and not float(value).is_integer():
            return False
        assert self.low is not None and self.high is not None
        return self.low <= value <= self.high


@dataclass(frozen=True)
class Constraint:
    """``min <= value <= max`` on a score's replicate mean or on a parameter."""

    of: str
    """``score`` or ``parameter``."""
    key: str
    min: float = -math.inf
    max: float = math.inf

    def violation(self, value: float) -> float:
        """How far ``value`` is outside (<= 0: met), as optuna's constraints take it.

        Parameters
        ----------
        value : float
            The constrained score's replicate mean, or the parameter's value.

        Returns
        -------
        float
            The violation.
        """
        return max(self.min - value, value - self.max)


@dataclass(frozen=True)
class Study:
    """A parsed, checked study."""

    name: str
    base: dict[str, Any]
    chute: str
    trials: int
    batch: int
    replicates: int
    seed: int
    sampler: str
    objectives: tuple[tuple[str, str], ...]
    """(score key, ``minimize`` or ``maximize``) of each objective."""
    constraints: tuple[Constraint, ...]
    parameters: tuple[Parameter, ...]
    validate_designs: int
    validate_seeds: int
    source: dict[str, Any]

    def settings_of(self, values: dict[str, Any]) -> dict[str, Any]:
        """A design's settings from the sampler's values (by parameter key).

        Parameters
        ----------
        values : dict
            Parameter key to the sampled value.

        Returns
        -------
        dict
            Configuration key (``key[i]`` for a list element) to value.
        """
        return {p.key: values[p.key] for p in self.parameters if p.key in values}

    def config(self, settings: dict[str, Any], replicate: int) -> ExperimentConfig:
        """The validated configuration of one design's replicate ``replicate`` (the
        same seeds for every design: common random numbers).

        Parameters
        ----------
        settings : dict
            The design's settings (:meth:`settings_of`).
        replicate : int
            Which replicate, from 0.

        Returns
        -------
        ExperimentConfig
            The configuration, with the replicate's seed.

        Raises
        ------
        ConfigError
            A design the configuration refuses.
        """
        return resolve(self.base, settings, replicate)

    def base_settings(self) -> dict[str, Any]:
        """The base configuration's own value of every parameter (its design).

        Returns
        -------
        dict
            Parameter key to the base configuration's value.
        """
        return {p.key: get(self.base, p.key) for p in self.parameters}

    def base_design(self) -> dict[str, Any] | None:
        """The base configuration as a design of the study: its own value of every
        parameter, when each lies within its parameter's bounds, else None.

        Returns
        -------
        dict or None
            Parameter key to value (whole numbers as ``int``), or None.
        """
        base = self.base_settings()
        if not all(p.holds(base[p.key]) for p in self.parameters):
            return None
        return {p.key: int(base[p.key]) if p.kind == "int" else base[p.key]
                for p in self.parameters}  # fmt: skip


def get(data: dict[str, Any], key: str) -> Any:
    """The value of a dotted setting (``chutes.<name>.<key>[i]`` too) in plain data.

    Parameters
    ----------
    data : dict
        A configuration as plain data.
    key : str
        A dotted setting, ``chutes.<name>.<key>`` or an element ``key[i]``.

    Returns
    -------
    object
        Its value, or None where the data has none.
    """
    m = _INDEX.match(key)
    index = None if m is None else int(m.group(2))
    parts = (key if m is None else m.group(1)).split(".")
    if parts[0] == "chutes" and len(parts) == 3:
        node: Any = next((c for c in data["chutes"] if parts[1] in (c.get("name"), c.get("kind"))),
                         None)  # fmt: skip
        node = None if node is None else node.get(parts[2])
    else:
        node = data
        for p in parts:
            node = node.get(p) if isinstance(node, dict) else None
    if index is not None:
        node = node[index] if isinstance(node, list | tuple) and index < len(node) else None
    return node


def put(data: dict[str, Any], key: str, value: Any) -> None:
    """Set one setting in plain data, in place: a sweep's dotted key, or one element
    ``[i]`` of a list the base already has (a spline wall's control point).

    Parameters
    ----------
    data : dict
        A configuration as plain data, changed in place.
    key : str
        A sweep's dotted setting, or ``key[i]``.
    value : object
        The value to set.

    Raises
    ------
    ConfigError
        For a key the data has no place for, or an element beyond its list.
    """
    m = _INDEX.match(key)
    if m is None:
        _apply(data, key, value)
        return
    whole = get(data, m.group(1))
    i = int(m.group(2))
    if not isinstance(whole, list | tuple) or i >= len(whole):
        raise bad(key, value, f"an element of a list the base has ({m.group(1)} = {whole!r})")
    items = list(whole)
    items[i] = value
    _apply(data, m.group(1), items)


def resolve(base: dict[str, Any], settings: dict[str, Any], replicate: int) -> ExperimentConfig:
    """One design's configuration, seeded as replicate ``replicate`` of the base's seed.

    Parameters
    ----------
    base : dict
        The base configuration as plain data.
    settings : dict
        The design's settings by key.
    replicate : int
        The replicate whose seed it gets.

    Returns
    -------
    ExperimentConfig
        The checked configuration.

    Raises
    ------
    ConfigError
        When the design is not a configuration the toolkit accepts, naming its settings.
    """
    return sweep_resolve(base, settings, replicate, apply=put, what="design")


def _whole(name: str, value: Any, lo: int, hi: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
        raise bad(name, value, f"a whole number from {lo} to {hi}")
    return value


def _number(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise bad(name, value, "a finite number")
    return float(value)


def _parameter(key: str, spec: Any) -> Parameter:
    where = f"parameters.{key}"
    if not isinstance(spec, dict):
        raise bad(where, spec, "a table: { low = L, high = H } (log = true, int = true), "
                  "or { choice = [...] }")  # fmt: skip
    unknown = sorted(set(spec) - {"low", "high", "log", "int", "choice"})
    if unknown:
        raise ConfigError(f"{where}.{unknown[0]} is not a known key; allowed: choice, high, int, "
                          "log, low")  # fmt: skip
    if "choice" in spec:
        choices = spec["choice"]
        if set(spec) != {"choice"}:
            raise ConfigError(f"{where}: a choice takes no low, high, log or int")
        if not isinstance(choices, list) or len(choices) < 2:
            raise bad(f"{where}.choice", choices, "a list of at least two values")
        if any(isinstance(c, dict | list) for c in choices):
            raise bad(f"{where}.choice", choices, "a list of numbers, strings or booleans")
        if len({repr(c) for c in choices}) != len(choices):
            raise bad(f"{where}.choice", choices, "a list of distinct values")
        return Parameter(key, "choice", choices=tuple(choices))
    if "low" not in spec or "high" not in spec:
        raise ConfigError(f"{where}: needs low and high (or a choice)")
    lo, hi = _number(f"{where}.low", spec["low"]), _number(f"{where}.high", spec["high"])
    if not lo < hi:
        raise bad(f"{where}.high", spec["high"], f"a number above low ({spec['low']})")
    log, integer = spec.get("log", False), spec.get("int", False)
    for name, flag in (("log", log), ("int", integer)):
        if not isinstance(flag, bool):
            raise bad(f"{where}.{name}", flag, "true or false")
    if log and lo <= 0:
        raise bad(f"{where}.low", spec["low"], "a number > 0 on a log scale (log = true)")
    if integer:
        for name in ("low", "high"):
            if not isinstance(spec[name], int) or isinstance(spec[name], bool):
                raise bad(f"{where}.{name}", spec[name], "a whole number (int = true)")
        return Parameter(key, "int", int(lo), int(hi), log)
    return Parameter(key, "float", lo, hi, log)


def _objectives(data: dict[str, Any]) -> tuple[tuple[str, str], ...]:
    if "objective" in data and "objectives" in data:
        raise ConfigError("a study has [objective] (one) or [[objectives]] (several), not both")
    specs = data.get("objectives", [data.get("objective", {"minimize": "yield_loss"})])
    name = "objectives" if "objectives" in data else "objective"
    if not isinstance(specs, list) or not specs or len(specs) > 3:
        raise bad(name, specs, "one to three tables, each { minimize = KEY } or { maximize = KEY }")
    out = []
    for spec in specs:
        if (
            not isinstance(spec, dict)
            or len(spec) != 1
            or next(iter(spec)) not in ("minimize", "maximize")
        ):
            raise bad(name, spec, "a table { minimize = KEY } or { maximize = KEY }")
        direction, key = next(iter(spec.items()))
        if key not in OBJECTIVE_KEYS:
            raise bad(f"{name}.{direction}", key, "one of " + ", ".join(OBJECTIVE_KEYS))
        out.append((key, direction))
    if len({k for k, _ in out}) != len(out):
        raise ConfigError(f"{name}: each score may be an objective once")
    return tuple(out)


def _constraints(data: Any, params: dict[str, Parameter]) -> tuple[Constraint, ...]:
    if data is None:
        return ()
    if not isinstance(data, list) or not all(isinstance(c, dict) for c in data):
        raise bad("constraints", data, "a list of [[constraints]] tables")
    out = []
    for i, c in enumerate(data):
        where = f"constraints[{i}]"
        unknown = sorted(set(c) - {"score", "parameter", "min", "max"})
        if unknown:
            raise ConfigError(f"{where}.{unknown[0]} is not a known key; allowed: max, min, "
                              "parameter, score")  # fmt: skip
        if ("score" in c) == ("parameter" in c):
            raise ConfigError(f"{where}: names a score or a parameter (one of them)")
        of = "score" if "score" in c else "parameter"
        key = c[of]
        if of == "score" and key not in OBJECTIVE_KEYS:
            raise bad(f"{where}.score", key, "one of " + ", ".join(OBJECTIVE_KEYS))
        if of == "parameter" and key not in params:
            raise bad(f"{where}.parameter", key, "a key of [parameters]")
        if "min" not in c and "max" not in c:
            raise ConfigError(f"{where}: needs min, max or both")
        lo = _number(f"{where}.min", c["min"]) if "min" in c else -math.inf
        hi = _number(f"{where}.max", c["max"]) if "max" in c else math.inf
        if lo > hi:
            raise bad(f"{where}.max", c["max"], f"a number >= min ({c['min']})")
        reach = (0.0, 1.0) if key in FRACTIONS else (-math.inf, math.inf)
        if of == "parameter":
            p = params[key]
            if p.kind == "choice":
                raise ConfigError(f"{where}: {key} is a choice; constrain numbers only")
            reach = (float(p.low), float(p.high))  # type: ignore[arg-type]
        if lo > reach[1] or hi < reach[0]:
            raise ConfigError(
                f"{where}: no design can meet {key} within [{lo:g}, {hi:g}]: it can only "
                f"take values in [{reach[0]:g}, {reach[1]:g}]"
            )
        out.append(Constraint(of, key, lo, hi))
    return tuple(out)


def from_dict(data: Any, folder: Path | None = None) -> Study:
    """Parse and check a study; every parameter's bounds are tried on the base.

    Parameters
    ----------
    data : dict
        The study file's table (as TOML reads it).
    folder : Path, optional
        Where a relative ``base`` path is taken from; the working folder when None.

    Returns
    -------
    Study
        The checked study.

    Raises
    ------
    ConfigError
        For the first thing not allowed, in one line naming the key, the value and what
        is allowed; before any run.
    """
    if not isinstance(data, dict):
        raise bad("study", data, "a table")
    unknown = sorted(set(data) - _TOP)
    if unknown:
        raise ConfigError(
            f"{unknown[0]} is not a known study key; allowed: " + ", ".join(sorted(_TOP))
        )
    name = data.get("name", "study")
    check_name("name", name)
    trials = _whole("trials", data.get("trials", 20), 1, MAX_TRIALS)
    batch = _whole("batch", data.get("batch", 2), 1, 64)
    reps = _whole("replicates", data.get("replicates", 3), 2, 100)
    seed = _whole("seed", data.get("seed", 1), 0, 2**63 - 1)
    sampler = data.get("sampler", "tpe")
    if sampler not in SAMPLERS:
        raise bad("sampler", sampler, "one of " + ", ".join(SAMPLERS))
    base = base_of(data, folder)
    names = [c["name"] for c in base["chutes"]]
    chute = data.get("chute", names[0] if len(names) == 1 else None)
    if not isinstance(chute, str) or chute not in names:
        raise bad("chute", chute, "the chute of the base whose scores count: one of "
                  + ", ".join(map(repr, names)))  # fmt: skip
    raw = data.get("parameters")
    if not isinstance(raw, dict) or not raw:
        raise bad("parameters", raw, "a table of parameters, each with its bounds")
    flat = _flatten(raw) if not all(isinstance(v, dict) for v in raw.values()) else raw
    if len(flat) > MAX_PARAMETERS:
        raise bad("parameters", f"{len(flat)} parameters", f"at most {MAX_PARAMETERS}")
    params = {k: _parameter(k, v) for k, v in flat.items()}
    objectives = _objectives(data)
    constraints = _constraints(data.get("constraints"), params)
    val = data.get("validate", {})
    if not isinstance(val, dict) or set(val) - {"designs", "seeds"}:
        raise bad("validate", val, "a table { designs = K, seeds = N }")
    designs = _whole("validate.designs", val.get("designs", 1), 1, 10)
    seeds = _whole("validate.seeds", val.get("seeds", 10), 2, 1000)
    study = Study(name, base, chute, trials, batch, reps, seed, sampler, objectives, constraints,
                  tuple(params.values()), designs, seeds, data)  # fmt: skip
    for p in study.parameters:  # each bound on the base, before any run
        for value in p.bounds():
            try:
                study.config({p.key: value}, 0)
            except ConfigError as exc:
                raise ConfigError(f"parameters.{p.key} = {label(value)}: {exc}") from None
    return study


def load(path: str | Path) -> Study:
    """Read a study file; a relative ``base`` path is taken from the study file's folder.

    Parameters
    ----------
    path : str or Path
        The study file (TOML).

    Returns
    -------
    Study
        The checked study.

    Raises
    ------
    ConfigError
        As :func:`from_dict`, or when the file is missing or not TOML.
    """
    path = Path(path)
    return from_dict(cfgmod.read_toml(path, "study file"), path.parent)


__all__ = [
    "Constraint",
    "OBJECTIVE_KEYS",
    "Parameter",
    "SAMPLERS",
    "Study",
    "from_dict",
    "get",
    "load",
    "put",
    "resolve",
]
