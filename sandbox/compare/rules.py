"""The particle model's collision rules, in one table: the command line's choices and
help (``chute compare --particle-collisions``), the model's particles and members
(:mod:`sandbox.compare.kinetic`), what ``compare.json`` records and the figures' labels
all read :data:`COLLISION_RULES` (docs/theory.md §9.8-9.9)."""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import ConfigError

COPIES = 20
"""Particles per grain of the particle model under the batch's ``P(t)``
(``continuum.kinetic.particles``; the convergence table of docs/theory.md)."""

FORECAST_MEMBERS = 8
"""Hard-disk gases averaged by the ``forecast`` rule, each from its own moved start."""


@dataclass(frozen=True)
class CollisionRule:
    """One way the particle model's grains collide."""

    name: str
    """The rule's name: ``--particle-collisions NAME`` and ``compare.json``'s
    ``collisions``."""
    rule: str
    """The rule in one line, as ``compare.json`` records it
    (``collision_fraction_rule``)."""
    help: str
    """The command line's words for it."""
    label: str
    """What the figures' "particle model" label adds ("" for the default rule)."""
    copies: int = 1
    """Particles a grain: :data:`COPIES` at ``P(t)``; one where grains meet by their
    own depths (copies of a grain at one depth would meet a near grain's copies all at
    once, theory §9.8)."""
    members: int = 1
    """Models averaged, each from its own moved start (the ensemble forecast)."""
    member: str | None = None
    """The rule each of :attr:`members` runs, where there are several."""
    by_depth: bool = False
    """Two crossing grains collide only where their depths are within a diameter."""
    disks: bool = False
    """Grains are disks of the grains' diameter in the chute plane (a hard-disk gas),
    not points, whose centres stay half a diameter from the walls."""


COLLISION_RULES: dict[str, CollisionRule] = {
    r.name: r
    for r in (
        CollisionRule(
            "batch",
            "P(t) = min(1, d / (sqrt(pi) sd_y(t))), sd_y(t)^2 = var(y + (t - tau0) v_y) at tau0",
            "at the batch's P(t) (batch, the default)",
            "",
            copies=COPIES,
        ),
        CollisionRule(
            "depth",
            "two grains collide where they cross in x with depths within d (one particle a grain)",
            "where two grains cross with depths within a diameter (depth)",
            " (own depths)",
            by_depth=True,
        ),
        CollisionRule(
            "disks",
            "two grains collide where they touch in the chute plane, as frictionless disks "
            "of diameter d (one particle a grain)",
            "where they touch in the plane, as disks (disks, a hard-disk gas)",
            " (hard disks)",
            by_depth=True,
            disks=True,
        ),
        CollisionRule(
            "forecast",
            f"the mean of {FORECAST_MEMBERS} hard-disk gases (disks), each from the batch's "
            "grains moved by normal noise of sd f d in x and y (f: physics.overlap_fraction)",
            f"or the mean of {FORECAST_MEMBERS} hard-disk gases from starts moved by f d "
            "(forecast)",
            f" ({FORECAST_MEMBERS} hard-disk gases)",
            members=FORECAST_MEMBERS,
            member="disks",
        ),
    )
}
"""The rules by name; ``batch`` is the default, of which ``depth`` is the unaveraged
form (theory §9.8); ``disks`` is the hard-disk gas and ``forecast`` its ensemble (§9.9)."""

DEFAULT_RULE = "batch"


def collision_rule(name: str) -> CollisionRule:
    """The rule called ``name``; a :class:`ConfigError` naming the choices otherwise."""
    try:
        return COLLISION_RULES[name]
    except (KeyError, TypeError):
        raise ConfigError(
            f"--particle-collisions = {name!r} is not allowed: one of " + ", ".join(COLLISION_RULES)
        ) from None


def rules_help() -> str:
    """The command line's help of ``--particle-collisions``, from the table."""
    one = [r for r in COLLISION_RULES.values() if r.copies == 1]
    return (
        "the particle model's collisions: "
        + "; ".join(r.help for r in COLLISION_RULES.values())
        + f"; one particle a grain for the last {_count_word(len(one))}"
    )


def _count_word(n: int) -> str:
    return {1: "one", 2: "two", 3: "three", 4: "four"}.get(n, str(n))
