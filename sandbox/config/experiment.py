"""The whole configuration of one experiment, :class:`ExperimentConfig`, checked as a
whole: the sections, the grain mixture and every chute's feed line."""

from __future__ import annotations

import copy
import dataclasses
from dataclasses import dataclass, field

from analysis.ejection import EjectorArray

from ..errors import bad
from ..geometry import Chute, thesis_chutes
from .budget import check_budget
from .feedline import check_feed, line_count, line_counts, spawn_x, width_shares
from .mixture import Mixture
from .sections import FeedConfig, GrainConfig, PhysicsConfig, ScoreConfig
from .values import check_int, check_name, check_number


@dataclass(frozen=True, kw_only=True)
class ExperimentConfig:
    """One experiment: the same grains and feed down each of several chutes.

    Each chute is simulated in its own world with its own random stream,
    spawned from ``seed`` by ``numpy.random.SeedSequence``.
    """

    name: str = "default"
    """The experiment's name: the default output folder's, and the ``run`` column of
    ``exits.csv``."""
    seed: int = 1
    """The random seed; each chute's stream is spawned from it."""
    snapshot_times_s: tuple[float, ...] = (0.3, 0.6)
    """When the grains on each chute are recorded for ``snapshot.png`` (s)."""
    #: Every grain's position and velocity is recorded at this interval (s) for the
    #: coarse-grained fields of ``chute compare``; 0 records none.
    trajectory_interval_s: float = 0.02
    #: Trajectories of one grain in this many (grain ids divisible by it): 1 records all.
    trajectory_every_grain: int = 1
    physics: PhysicsConfig = field(default_factory=PhysicsConfig)
    grains: GrainConfig = field(default_factory=GrainConfig)
    #: Further grain types mixed into the feed, each with its share ``fraction``.
    grain_types: tuple[GrainConfig, ...] = ()
    feed: FeedConfig = field(default_factory=FeedConfig)
    score: ScoreConfig = field(default_factory=ScoreConfig)
    ejector: EjectorArray = field(default_factory=EjectorArray)
    chutes: tuple[Chute, ...] = field(default_factory=thesis_chutes)

    def __post_init__(self) -> None:
        check_name("name", self.name)  # it becomes the default output folder's name
        check_int("seed", self.seed, lo=0, hi=2**63 - 1)
        if not self.chutes:
            raise bad("chutes", [], "at least one [[chutes]] table")
        names = [c.name for c in self.chutes]
        dup = {n for n in names if names.count(n) > 1}
        if dup:
            raise bad("chutes.name", sorted(dup)[0], "unique names, one per chute")
        for i, t in enumerate(self.snapshot_times_s):
            check_number(
                f"snapshot_times_s[{i}]",
                t,
                lo=0,
                hi=self.physics.t_max_s,
                unit="seconds, within physics.t_max_s",
            )
        check_number(
            "trajectory_interval_s",
            self.trajectory_interval_s,
            lo=0,
            hi=self.physics.t_max_s,
            unit="seconds (0 records no trajectories)",
        )
        check_int("trajectory_every_grain", self.trajectory_every_grain, lo=1, hi=10**9)
        if 0 < self.trajectory_interval_s < self.physics.dt_least_s:
            which = "physics.dt_s" if self.physics.dt_s > 0 else "physics.dt_min_s"
            raise bad(
                "trajectory_interval_s",
                self.trajectory_interval_s,
                f"0, or at least one time step ({which} = {self.physics.dt_least_s})",
            )
        self._check_mixture()
        if self.physics.iterations == 0:  # resolved here, so that config.toml records it
            object.__setattr__(
                self,
                "physics",
                dataclasses.replace(self.physics, iterations=solver_iterations(self)),
            )
        shares = width_shares(self.feed, self.chutes)
        for chute, share in zip(self.chutes, shares, strict=True):
            check_feed(self.feed, self.mixture, self.physics_of(chute), chute, share)
        self._check_width_feed()
        check_budget(self)  # the memory its frames and records will take, before any work

    def _check_width_feed(self) -> None:
        """Under ``"per_width"`` each chute's scaled batch line fits its inlet."""
        if self.feed.kind != "batches" or self.feed.throughput_rule != "per_width":
            return
        for chute, n in zip(self.chutes, line_counts(self.feed, self.chutes), strict=True):
            whole = spawn_x(chute, self.feed.spacing_m, self.feed.spawn_y_m).size
            if n > whole:
                raise bad(
                    "feed.equal_throughput", self.feed.equal_throughput,
                    f"a load chute {chute.name!r} can take: per metre of inlet width it "
                    f"needs {n} grains a line, and its inlet holds {whole} at feed.spacing_m "
                    f"= {self.feed.spacing_m:g} (lower feed.count, or put the widest chute "
                    "first)",
                )  # fmt: skip

    def physics_of(self, chute: Chute) -> PhysicsConfig:
        """The physics ``chute`` runs under: the experiment's, at the chute's own
        incline where it sets one (``chutes.<name>.incline_deg``).

        Parameters
        ----------
        chute : Chute
            One of the experiment's chutes.

        Returns
        -------
        PhysicsConfig
            The physics at its incline.
        """
        if chute.incline_deg is None or chute.incline_deg == self.physics.incline_deg:
            return self.physics
        return dataclasses.replace(self.physics, incline_deg=float(chute.incline_deg))

    def for_chute(self, chute: Chute) -> ExperimentConfig:
        """This experiment as ``chute`` sees it: its physics at the chute's incline
        (:meth:`physics_of`), everything else the same (the feed's line count is the
        experiment's, so equal throughput keeps its meaning).

        Parameters
        ----------
        chute : Chute
            One of the experiment's chutes.

        Returns
        -------
        ExperimentConfig
            The configuration its simulation runs under.
        """
        physics = self.physics_of(chute)
        if physics is self.physics:
            return self
        out = copy.copy(self)
        object.__setattr__(out, "physics", physics)
        return out

    def _check_mixture(self) -> None:
        if self.grains.fraction != 0:
            raise bad(
                "grains.fraction",
                self.grains.fraction,
                "0: the first grain type takes what [[grain_types]] leave",
            )
        names = [t.name for t in self.types]
        for i, t in enumerate(self.grain_types):
            if t.name in names[: i + 1]:
                raise bad(f"grain_types[{i}].name", t.name, "a name no other grain type has")
            if not t.fraction > 0:
                raise bad(f"grain_types[{i}].fraction", t.fraction, "a share of the feed > 0")
        rest = 1.0 - sum(t.fraction for t in self.grain_types)
        if rest <= 0:
            raise bad(
                "grain_types.fraction",
                [t.fraction for t in self.grain_types],
                f"shares adding to less than 1, leaving some for [grains] ({self.grains.name!r})",
            )
        seen: dict[frozenset[str], str] = {}
        for key in self.physics.restitution_pairs:
            parts = key.split("-")
            if (
                len(parts) != 2
                or parts[0] == "wall"
                or parts[1] not in (*names, "wall")
                or (parts[0] not in names)
            ):
                raise bad(
                    f"physics.restitution_pairs.{key}",
                    self.physics.restitution_pairs[key],
                    f'a key "a-b" or "a-wall" with a and b among the grain types {names}',
                )
            pair = frozenset(parts)
            if pair in seen:
                raise bad(
                    f"physics.restitution_pairs.{key}",
                    self.physics.restitution_pairs[key],
                    f"one value per pair: {seen[pair]!r} names the same pair",
                )
            seen[pair] = key

    @property
    def types(self) -> tuple[GrainConfig, ...]:
        """Every grain type, ``[grains]`` first."""
        return (self.grains, *self.grain_types)

    @property
    def line_count(self) -> int:
        """Grains per batch line (0: the whole line), at equal throughput the shortest
        line of the chutes (see :func:`sandbox.config.feedline.line_count`)."""
        return line_count(self.feed, self.chutes)

    def chute_line_count(self, chute: Chute) -> int:
        """Grains per batch line of ``chute`` (0: its whole line), by the experiment's
        equal-throughput rule (:func:`sandbox.config.feedline.line_counts`).

        Parameters
        ----------
        chute : Chute
            One of the experiment's chutes.

        Returns
        -------
        int
            The grains per line.
        """
        return line_counts(self.feed, self.chutes)[self._index(chute)]

    def chute_share(self, chute: Chute) -> float:
        """``chute``'s continuous feed rate against the configured rate: its inlet width
        over the first chute's under ``"per_width"``, else 1.

        Parameters
        ----------
        chute : Chute
            One of the experiment's chutes.

        Returns
        -------
        float
            The factor on the feed rate.
        """
        return width_shares(self.feed, self.chutes)[self._index(chute)]

    def _index(self, chute: Chute) -> int:
        return next(i for i, c in enumerate(self.chutes) if c.name == chute.name)

    @property
    def mixture(self) -> Mixture:
        return Mixture(self.types, self.physics)


def solver_iterations(config: ExperimentConfig) -> int:
    """``physics.iterations``, with 0 resolved by the grain shapes (30 if any is rice)."""
    return config.physics.iterations or (30 if config.mixture.rice else 10)
