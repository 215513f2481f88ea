"""The memory a configuration will take, estimated from its inputs before any work: the
line-scan images the scores tile into boxes, and the trajectory rows a run records. A
configuration beyond :func:`budget_bytes` is refused in one line naming the keys that
set it, so that an 11-line file cannot ask for gigabytes (``CHUTE_MEMORY_GIB`` in the
environment raises the budget for a machine that has the memory)."""

from __future__ import annotations

import math
import os
from typing import Any

from ..errors import ConfigError
from .feedline import (
    line_x,
    max_speed_m_s,
    resolved_duration_s,
    resolved_rate_grains_s,
    transit_s,
)

DEFAULT_BUDGET_GIB = 4.0
"""The memory a command may plan to take (GiB), unless ``CHUTE_MEMORY_GIB`` says more."""

BYTES_PER_BOX = 16
"""A box of a line-scan image: its count (int64) and the binning's (bincount's int64)."""

BYTES_PER_ROW = 64
"""A trajectory row in memory: eight float64 columns."""


def budget_bytes() -> float:
    """The budget: :data:`DEFAULT_BUDGET_GIB`, or ``CHUTE_MEMORY_GIB`` where it is a
    number > 0."""
    text = os.environ.get("CHUTE_MEMORY_GIB", "")
    try:
        gib = float(text) if text else DEFAULT_BUDGET_GIB
    except ValueError:
        raise ConfigError(
            f"CHUTE_MEMORY_GIB = {text!r} is not allowed: a number of GiB > 0"
        ) from None
    if not (gib > 0 and math.isfinite(gib)):
        raise ConfigError(f"CHUTE_MEMORY_GIB = {text!r} is not allowed: a number of GiB > 0")
    return gib * 2**30


def _feed_span_s(config: Any) -> float:
    """How long grains go on entering: the batches' releases, or a continuous feed."""
    fd = config.feed
    if fd.kind == "continuous":
        return resolved_duration_s(fd, config.physics)
    return (fd.batches - 1) * fd.delay_s


def check_budget(config: Any) -> None:
    """Refuse a configuration (an :class:`~sandbox.config.experiment.ExperimentConfig`,
    which calls this as it is made, so it is not imported here) whose line-scan frames or
    trajectory records would take more than :func:`budget_bytes`, naming the keys."""
    budget = budget_bytes()
    sc, fd = config.score, config.feed
    for chute in config.chutes:
        ph = config.physics_of(chute)
        transit = min(transit_s(fd, ph, chute), ph.t_max_s)
        span = min(_feed_span_s(config) + transit, ph.t_max_s)
        speed = sc.scan_speed_m_s or max_speed_m_s(fd, ph, chute)
        left, right = chute.walls()
        width = float(max(right[:, 0].max(), left[:, 0].max()) - min(left[:, 0].min(), 0.0))
        boxes = math.ceil(width / sc.box_m) * math.ceil(speed * span / sc.frames / sc.box_m)
        if boxes * BYTES_PER_BOX > budget:
            raise ConfigError(
                f"score.box_m = {sc.box_m:g} is not allowed with score.scan_speed_m_s = "
                f"{sc.scan_speed_m_s:g} and score.frames = {sc.frames} on chute "
                f"{chute.name!r}: each line-scan frame would hold about {boxes:.3g} boxes "
                f"({boxes * BYTES_PER_BOX / 2**30:.3g} GiB), beyond the "
                f"{budget / 2**30:g} GiB budget (CHUTE_MEMORY_GIB raises it): use larger "
                "boxes or more frames"
            )
        if config.trajectory_interval_s > 0:
            grains = (
                resolved_rate_grains_s(fd, config.mixture) * config.chute_share(chute)
                * _feed_span_s(config) if fd.kind == "continuous"
                else fd.batches * line_x(chute, fd, config.chute_line_count(chute)).size
            )  # fmt: skip
            rows = grains * transit / config.trajectory_interval_s / config.trajectory_every_grain
            if rows * BYTES_PER_ROW > budget:
                raise ConfigError(
                    f"trajectory_interval_s = {config.trajectory_interval_s:g} is not allowed "
                    f"for this feed on chute {chute.name!r}: it would record about "
                    f"{rows:.3g} trajectory rows ({rows * BYTES_PER_ROW / 2**30:.3g} GiB), "
                    f"beyond the {budget / 2**30:g} GiB budget (CHUTE_MEMORY_GIB raises "
                    "it): record less often (a larger interval, or trajectory_every_grain)"
                )
