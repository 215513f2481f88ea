"""Every continuum model against each chute of a run: the kinetic model on velocity
classes and with particles (:mod:`sandbox.compare.kinetic`) and the thesis's
(:mod:`sandbox.compare.thesis`), as tasks in processes, with what ``compare.json`` says
of them."""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from continuum.wave.diagrams import FundamentalDiagram

from ..config import ExperimentConfig
from ..geometry import Chute
from ..model.stop import stop_pool, submit_all, worker_started
from .batches import batches_meet
from .kinetic import (
    CLASSES,
    PARTICLE_DT_S,
    REFINE,
    KineticCheck,
    KineticOutcome,
    predict_batches,
    summarise,
)
from .rules import COLLISION_RULES, DEFAULT_RULE, collision_rule
from .settings import CompareSettings
from .thesis import (
    Comparison,
    Skipped,
    batch_fields,
    compare_fields,
    constant_width,
    frame_fields,
    reference_width,
)

Array = NDArray[np.float64]

P_RULE = COLLISION_RULES[DEFAULT_RULE].rule
"""The class model's collision fraction: always the batch's ``P(t)``."""


@dataclass(frozen=True)
class ModelsComparison:
    """Every model against one chute's simulation, and the references: the kinetic
    equation on velocity classes (``kinetic.kinetic``) and with particles
    (``kinetic.particles``, the default: ``l1`` is its distance), and the thesis's
    (``thesis``). The particle model is the default because it carries each grain's
    down-chute speed and depth, which the bent chute needs (docs/theory.md §9.7), and
    is ahead of the class model on every default chute."""

    kinetic: KineticCheck
    thesis: Comparison
    collisions: str = DEFAULT_RULE  # the particle model's rule (rules.COLLISION_RULES)
    batches_meet: float = 0.0  # batches.batches_meet: grains a batch that met another's

    def as_dict(self) -> dict[str, Any]:
        k = self.kinetic
        rule = collision_rule(self.collisions)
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
                "particles": {
                    **k.particles.as_dict(),
                    "dt_s": PARTICLE_DT_S,
                    "copies": rule.copies,
                    "members": rule.members,
                    "collisions": rule.name,
                    "collision_fraction_rule": rule.rule,
                },
            },
        }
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
    config: ExperimentConfig, traj: dict[str, Array], chute: Chute, settings: CompareSettings,
    diagram: FundamentalDiagram | None = None,
) -> Comparison:  # fmt: skip
    """One chute against the thesis model."""
    width = constant_width(chute)
    if width is None:  # the thesis model between the walls at the batch's depth
        fields = frame_fields(traj, chute, config, settings)
        width = reference_width(chute)
    else:
        fields = batch_fields(traj, chute, config, settings)
    return compare_fields(fields, width, settings, diagram, scale=diagram is not None)


@dataclass(frozen=True)
class ModelOptions:
    """What ``chute compare`` asks of the models beside the fields' settings: the class
    model's velocity classes and cells per comparison cell, and the particle model's
    collision rule (a name of :data:`~sandbox.compare.rules.COLLISION_RULES`)."""

    classes: int = CLASSES
    refine: int = REFINE
    collisions: str = DEFAULT_RULE

    def __post_init__(self) -> None:
        collision_rule(self.collisions)  # one line naming the choices


@dataclass(frozen=True)
class CompareTask:
    """One process's work: the kinetic models on a share of a chute's batches (the
    ``share``-th of ``shares`` consecutive runs of them), or the thesis model on all."""

    what: Literal["kinetic", "thesis"]
    share: int
    shares: int
    config: ExperimentConfig
    traj: dict[str, Array]
    chute: Chute
    settings: CompareSettings
    diagram: FundamentalDiagram | None
    options: ModelOptions

    def cost(self) -> float:
        """The expected cost, in a bent chute's half share: walls that close in throw
        grains fast, and the kinetic model's steps shrink with them (measured: 5, 8, 12
        and 17 s per half share of the default straight, widening, tapered and bent
        chutes; the thesis model 0.5, 1.8, 5.5 and 8.8 s a chute)."""
        chute = self.chute
        y = np.linspace(0.0, chute.length_m, 1001)
        left = np.diff(chute.left_x(y)) / (y[1] - y[0])
        right = np.diff(chute.right_x(y)) / (y[1] - y[0])
        inward = max(0.0, float(left.max()), float(-right.min()))
        steepest = float(max(np.abs(left).max(), np.abs(right).max()))
        if self.what == "kinetic":
            return (0.6 + 2.0 * inward) / self.shares
        return 0.05 + 1.1 * steepest


TaskResult = tuple[list[KineticOutcome], list[int]] | Comparison


def run_task(task: CompareTask) -> TaskResult:
    """A task's result: the kinetic outcomes of its batches with their grains, or the
    thesis model's :class:`~sandbox.compare.thesis.Comparison`."""
    s, o = task.settings, task.options
    config = task.config.for_chute(task.chute)  # the physics at the chute's own incline
    if task.what == "kinetic":
        return predict_batches(task.traj, task.chute, config, s.cells, s.width_m,
                               s.tau0_s, o.classes, o.refine, (task.share, task.shares),
                               o.collisions)  # fmt: skip
    return thesis_chute(config, task.traj, task.chute, s, task.diagram)


SHARES = 2
"""The shares of a chute's batches that go to the processes as separate tasks."""


def compare_models(
    config: ExperimentConfig, trajectories: dict[str, dict[str, Array]],
    settings: CompareSettings, diagram: FundamentalDiagram | None = None, workers: int = 1,
    options: ModelOptions | None = None,
) -> dict[str, ModelsComparison | Skipped]:  # fmt: skip
    """Per chute: :class:`ModelsComparison`, or :class:`~sandbox.compare.thesis.Skipped`
    with the reason; the kinetic and the thesis comparison of each chute in ``workers``
    processes (the results do not depend on it)."""
    options = options or ModelOptions()
    out: dict[str, ModelsComparison | Skipped] = {}
    todo = []
    for chute in config.chutes:
        if config.feed.kind != "batches":
            out[chute.name] = Skipped(
                "the comparison follows batches released together; this run's feed is continuous"
            )
        elif chute.name not in trajectories:
            out[chute.name] = Skipped("no trajectories recorded for this chute")
        else:
            todo.append(chute)
    # in processes, each chute's batches in shares, so that the long ones do not wait
    shares = SHARES if workers > 1 else 1
    common = (config, settings, diagram, options)
    tasks = [_task("kinetic", i, shares, c, trajectories, *common)
             for c in todo for i in range(shares)]  # fmt: skip
    tasks += [_task("thesis", 0, 1, c, trajectories, *common) for c in todo]
    done = _run_all(tasks, workers)
    for j, chute in enumerate(todo):
        parts = [p for p in done[j * shares : (j + 1) * shares] if isinstance(p, tuple)]
        outs = [o for os, _ in parts for o in os]
        kin = summarise(outs, [n for _, ns in parts for n in ns], options.classes, options.refine)
        meet = batches_meet(trajectories[chute.name], config.for_chute(chute), settings.tau0_s)
        thesis = done[len(todo) * shares + j]
        assert isinstance(thesis, Comparison)
        out[chute.name] = ModelsComparison(kin, thesis, options.collisions, meet)
    return {c.name: out[c.name] for c in config.chutes}


def _task(
    what: Literal["kinetic", "thesis"], share: int, shares: int, chute: Chute,
    trajectories: dict[str, dict[str, Array]], config: ExperimentConfig,
    settings: CompareSettings, diagram: FundamentalDiagram | None, options: ModelOptions,
) -> CompareTask:  # fmt: skip
    return CompareTask(what, share, shares, config, trajectories[chute.name], chute, settings,
                       diagram, options)  # fmt: skip


def _run_all(tasks: list[CompareTask], workers: int) -> list[TaskResult]:
    """Every task's result in the tasks' order; in ``workers`` processes, the longest
    first, where there are several. An interrupt or an error stops every worker at
    once (they die with the parent too)."""
    if workers <= 1 or len(tasks) <= 1:
        return [run_task(t) for t in tasks]
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    first = sorted(range(len(tasks)), key=lambda i: tasks[i].cost(), reverse=True)
    pool = ProcessPoolExecutor(min(workers, len(tasks)), mp_context=mp.get_context("spawn"),
                               initializer=worker_started, initargs=(os.getpid(),))  # fmt: skip
    try:
        submitted = submit_all(pool, [(run_task, tasks[i]) for i in first])  # longest first
        futures = dict(zip(first, submitted, strict=True))
        return [futures[i].result() for i in range(len(tasks))]
    except BaseException:
        stop_pool(pool, wait=False)
        raise
    finally:
        pool.shutdown(wait=True)
