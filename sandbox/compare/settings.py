"""How a run is compared with the continuum models: the fields' settings
(:class:`CompareSettings`) and the batches a comparison can take (:func:`usable_batches`)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol, TypeVar

import numpy as np
from numpy.typing import NDArray

from analysis.fields import Field, coarse_grain

from ..errors import ConfigError

Array = NDArray[np.float64]


MAX_KERNEL_M = 0.05
"""The widest coarse-graining kernel (metres)."""


@dataclass(frozen=True, kw_only=True)
class CompareSettings:
    """How fields are made and compared."""

    cells: int = 150
    width_m: float = 0.002
    kernel: str = "gaussian"
    tau0_s: float = 0.04
    bins: int = 24
    fit_batches: int = 3

    def coarse_grain(self, x: Array, vx: Array, width: float) -> Field:
        """The density and flux fields of grains at ``x`` in ``[0, width]`` moving at
        ``vx`` across (``analysis.fields.coarse_grain`` with these settings)."""
        return coarse_grain(
            x, vx, window=(0.0, width), cells=self.cells, width=self.width_m, kernel=self.kernel
        )

    def __post_init__(self) -> None:
        if (
            isinstance(self.cells, bool)
            or not isinstance(self.cells, int)
            or not 10 <= self.cells <= 100_000
        ):
            raise ConfigError(
                f"cells = {self.cells!r} is not allowed: a whole number from 10 to 100000"
            )
        if not (0 < self.width_m <= MAX_KERNEL_M):
            raise ConfigError(
                f"width_m = {self.width_m!r} is not allowed: > 0 and <= {MAX_KERNEL_M:g} "
                "(metres: a kernel wider than a chute smooths every profile flat)"
            )
        if self.kernel not in ("gaussian", "lucy"):
            raise ConfigError(f"kernel = {self.kernel!r} is not allowed: gaussian or lucy")
        if not (self.tau0_s >= 0):
            raise ConfigError(f"tau0_s = {self.tau0_s!r} is not allowed: >= 0 (seconds)")


_B = TypeVar("_B", bound="_HasTau")


class _HasTau(Protocol):
    @property
    def tau(self) -> Array: ...


def usable_batches(fields: Sequence[_B], tau0_s: float) -> list[tuple[_B, int]]:
    """The batches (anything with frame times ``tau``) with at least two frames after
    tau0, each with tau0's frame index."""
    usable = []
    for f in fields:
        k0 = int(np.searchsorted(f.tau, tau0_s - 1e-9))
        if f.tau.size - k0 >= 3:
            usable.append((f, k0))
    if not usable:
        raise ConfigError(f"no batch has two frames after tau0 = {tau0_s} s")
    return usable
