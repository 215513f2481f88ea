"""Every continuum model against each chute of a run: the kinetic model on velocity
classes and with particles (``kinetic_compare``) and the thesis's (``compare``), in
processes, with what ``compare.json`` says of them."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..config import ExperimentConfig
from ..geometry import Chute
from .batches import batches_meet
from .kinetic_compare import (
    CLASSES,
    COLLISION_RULES,
    FORECAST_MEMBERS,
    PARTICLE_DT_S,
    REFINE,
    KineticCheck,
    particle_copies,
    predict_batches,
    summarise,
)

Array = NDArray[np.float64]

P_RULE = COLLISION_RULES["batch"]


@dataclass(frozen=True)
class ModelsComparison:
    """Every model against one chute's simulation, and the references: the kinetic
    equation on velocity classes (``kinetic.kinetic``) and with particles
    (``kinetic.particles``, the default: ``l1`` is its distance), and the thesis's
    (``thesis``). The particle model is the default because it carries each grain's
    down-chute speed and depth, which the bent chute needs (docs/theory.md §9.7), and
    is ahead of the class model on every default chute."""

    kinetic: KineticCheck
    thesis: Any  # compare.Comparison
    collisions: str = "batch"  # the particle model's rule (kinetic_compare.COLLISION_RULES)
    batches_meet: float = 0.0  # batches.batches_meet: grains a batch that met another's

    def as_dict(self) -> dict[str, Any]:
        k = self.kinetic
        n = len(k.times)
        out: dict[str, Any] = {
            "times": k.times,
            "batches": k.batches,
            "default_model": "particles",
            "l1": k.particles.l1,
            "l1_se": k.particles.l1_se,
            "l1_baseline": k.baseline.l1,
            "l1_baseline_se": k.baseline.l1_se,
            "l1_ensemble": k.ensemble.l1,
            "l1_ensemble_se": k.ensemble.l1_se,
            "l1_ballistic": k.ballistic.l1,
            "l1_ballistic_se": k.ballistic.l1_se,
            "batches_meet_grains": self.batches_meet,
            "models": {
                "kinetic": {
                    **k.kinetic.as_dict(),
                    "classes": k.classes,
                    "refine": k.refine,
                    "collision_fraction_rule": P_RULE,
                },
                "particles": {**k.particles.as_dict(), "dt_s": PARTICLE_DT_S,
                              "copies": particle_copies(self.collisions),
                              "members": FORECAST_MEMBERS if self.collisions == "forecast" else 1,
                              "collisions": self.collisions,
                              "collision_fraction_rule": COLLISION_RULES[self.collisions]},
            },
        }  # fmt: skip
        th = self.thesis.as_dict()
        m = min(n, len(th["times"]))
        out["models"]["thesis"] = {
            "l1": th["l1"][:m],
            "l1_se": th["l1_se"][:m],
            "correlation": th["correlation"][:m],
            "mass_lost": th["mass_lost"][:m],
            "nu_m2_s": th["nu_m2_s"],
            "diagram_used": th["diagram_used"],
        }
        for key in ("nu_m2_s", "diagram_used", "clusters", "voids", "diagram", "rho_max"):
            out[key] = th[key]  # the thesis model's details, where they have always been
        out["positions_first_batch"] = th["positions_first_batch"]
        return out


def thesis_chute(
    config: ExperimentConfig, traj: dict[str, Array], chute: Chute, settings: Any,
    diagram: Any = None,
) -> Any:  # fmt: skip
    """One chute against the thesis model (``settings``: a ``CompareSettings``): a
    ``compare.Comparison``."""
    from .batches import frame_fields, reference_width
    from .compare import batch_fields, compare_fields, constant_width

    width = constant_width(chute)
    if width is None:  # the thesis model between the walls at the batch's depth
        fields = frame_fields(traj, chute, config, settings)
        width = reference_width(chute)
    else:
        fields = batch_fields(traj, chute, config, settings)
    return compare_fields(fields, width, settings, diagram, scale=diagram is not None)


def compare_models(
    config: ExperimentConfig, trajectories: dict[str, dict[str, Array]], settings: Any,
    diagram: Any = None, workers: int = 1, classes: int = CLASSES, refine: int = REFINE,
    collisions: str = "batch",
) -> dict[str, Any]:  # fmt: skip
    """Per chute: :class:`ModelsComparison`, or ``compare.Skipped`` with the reason;
    the kinetic and the thesis comparison of each chute in ``workers`` processes (the
    results do not depend on it)."""
    from .compare import Skipped

    out: dict[str, Any] = {}
    todo = []
    for chute in config.chutes:
        if config.feed.kind != "batches":
            out[chute.name] = Skipped(
                "the comparison follows batches released together; this run's feed is continuous"
            )
        elif chute.name not in trajectories:
            out[chute.name] = Skipped("no trajectories recorded for this chute")
        else:
            out[chute.name] = None
            todo.append(chute)
    # in processes, each chute's batches in shares, so that the long ones do not wait
    shares = SHARES if workers > 1 else 1
    args = [(("kinetic", (i, shares)), config, trajectories[c.name], c, settings, diagram,
             classes, refine, collisions) for c in todo for i in range(shares)]  # fmt: skip
    args += [(("thesis", (0, 1)), config, trajectories[c.name], c, settings, diagram, classes,
              refine, collisions) for c in todo]  # fmt: skip
    if workers > 1 and len(args) > 1:
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor

        first = sorted(range(len(args)), key=lambda i: _cost(args[i]), reverse=True)
        with ProcessPoolExecutor(min(workers, len(args)), mp_context=mp.get_context("spawn")) as ex:
            futures = {i: ex.submit(_compare_one, args[i]) for i in first}  # longest first
            done = [futures[i].result() for i in range(len(args))]
    else:
        done = [_compare_one(a) for a in args]
    for j, chute in enumerate(todo):
        parts = done[j * shares : (j + 1) * shares]  # consecutive runs of the batches
        outs = [o for os, _ in parts for o in os]
        kin = summarise(outs, [n for _, ns in parts for n in ns], classes, refine)
        meet = batches_meet(trajectories[chute.name], config, settings.tau0_s)
        out[chute.name] = ModelsComparison(kin, done[len(todo) * shares + j], collisions, meet)
    return out


SHARES = 2
"""The shares of a chute's batches that go to the processes as separate tasks."""


def _cost(args: tuple[Any, ...]) -> float:
    """A task's expected cost, in a bent chute's half share: walls that close in throw
    grains fast, and the kinetic model's steps shrink with them (measured: 5, 8, 12 and
    17 s per half share of the default straight, widening, tapered and bent chutes;
    the thesis model 0.5, 1.8, 5.5 and 8.8 s a chute)."""
    (what, (_, shares)), chute = args[0], args[3]
    y = np.linspace(0.0, chute.length_m, 1001)
    left = np.diff(chute.left_x(y)) / (y[1] - y[0])
    right = np.diff(chute.right_x(y)) / (y[1] - y[0])
    inward = max(0.0, float(left.max()), float(-right.min()))
    steepest = float(max(np.abs(left).max(), np.abs(right).max()))
    if what == "kinetic":
        return (0.6 + 2.0 * inward) / shares
    return 0.05 + 1.1 * steepest


def _compare_one(args: tuple[Any, ...]) -> Any:
    (what, share), config, traj, chute, settings, diagram, classes, refine, collisions = args
    if what == "kinetic":
        return predict_batches(traj, chute, config, settings.cells, settings.width_m,
                               settings.tau0_s, classes, refine, share, collisions)  # fmt: skip
    return thesis_chute(config, traj, chute, settings, diagram)
