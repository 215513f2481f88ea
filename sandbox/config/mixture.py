"""The grain types of a feed taken together (:class:`Mixture`): what the feed checks,
the world and the scores need of them all at once."""

from __future__ import annotations

from .sections import GrainConfig, PhysicsConfig


class Mixture:
    """The grain types of a feed and what follows from them together: the bounds the
    feed checks and the world need (largest, thinnest), the shares, and the
    restitution of every pair. One type is the plain case."""

    def __init__(self, types: tuple[GrainConfig, ...], physics: PhysicsConfig) -> None:
        self.types = types
        self.physics = physics
        rest = 1.0 - sum(t.fraction for t in types[1:])
        self.fractions = (rest, *(t.fraction for t in types[1:]))

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(t.name for t in self.types)

    @property
    def uniform(self) -> bool:
        """One type of one size: every grain has the same mass and moment."""
        return len(self.types) == 1 and self.types[0].size_spread == 0

    @property
    def rice(self) -> bool:
        return any(t.rice for t in self.types)

    @property
    def size_m(self) -> float:
        return max(t.size_m for t in self.types)

    @property
    def thin_m(self) -> float:
        return min(t.thin_m for t in self.types)

    @property
    def reach_m(self) -> float:
        return max(t.reach_m for t in self.types)

    @property
    def mass_mean_kg(self) -> float:
        """Mean mass of a grain fed (nominal sizes)."""
        return sum(f * t.mass_nominal_kg for f, t in zip(self.fractions, self.types, strict=True))

    def restitution(self, a: str, b: str) -> float:
        """e of a contact between types ``a`` and ``b`` (``b = "wall"``: with a wall).

        Parameters
        ----------
        a : str
            A grain type's name.
        b : str
            Another's, or ``"wall"``.

        Returns
        -------
        float
            The coefficient of restitution.
        """
        pairs = self.physics.restitution_pairs
        for key in (f"{a}-{b}", f"{b}-{a}"):
            if key in pairs:
                return float(pairs[key])
        ph = self.physics
        return ph.restitution_grain_wall if b == "wall" else ph.restitution_grain_grain
