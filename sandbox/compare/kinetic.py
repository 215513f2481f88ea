"""The simulation against the kinetic model (``continuum.kinetic``), and against two
references that bracket what any model of the across-chute profile can do.

Per chute and batch (grains released together), from the frame at ``tau0`` after the
batch's release, using only what the batch is at ``tau0`` (docs/theory.md §9.6):

- **the walls at the batch's depth**: the batch's mean depth goes down the chute as
  ``y(t) = y0 + v0 (t - tau0) + g_along (t - tau0)^2 / 2`` (frictionless sliding), and
  the walls there, ``l(t)`` and ``l(t) + w(t)``, are the model's moving frame; profiles
  are compared per unit ``xi = (x - l) / w`` at each grain's own depth;
- **the initial data** ``R0(xi, u)``: each grain's kernel (as the simulated profile's)
  in its velocity class, split between the two nearest classes so that number and
  momentum are kept;
- **the collision fraction** ``P(t) = min(1, d / (sqrt(pi) sd_y(t)))``, the chance that
  two grains meeting in ``x`` are within a diameter ``d`` in depth, with ``sd_y(t)`` the
  batch's depth spread carried forward by its own down-chute velocities:
  ``var(y + (t - tau0) v_y)`` at ``tau0``. Nothing is fitted to the distances.

References, per frame: ``l1_baseline`` (a constant density), ``l1_ensemble`` (the mean
profile of the other batches at the same frame: what the chute does on average) and
``l1_ballistic`` (the batch's grains in free flight between the moving walls, which
send a grain at ``u`` back at ``V - e_w (u - V)``: what a collisionless model could do
at best). ``correlation``: Pearson's correlation of predicted and simulated
fluctuations about their means, per frame, mean over batches (L1 rewards smoothing;
this does not).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from analysis.fields import correlation, kernel_profile, kernel_weights, l1
from continuum.kinetic import VelocityClasses
from continuum.kinetic.disks import wall_slope
from continuum.kinetic.frame import Frame, FrameKinetic, run_staged
from continuum.kinetic.particles import ParticleKinetic

from ..config import ExperimentConfig
from ..geometry import Chute
from .batches import BatchGrains, batch_frame, compared_batches, walls_at
from .rules import DEFAULT_RULE, CollisionRule, collision_rule

Array = NDArray[np.float64]

CLASSES = 32
"""Velocity classes of the kinetic model (the convergence table in the README)."""

REFINE = 2
"""The kinetic model's cells per comparison cell: a kernel as wide as a comparison cell
would otherwise be smeared by the transport scheme within a few steps."""

PARTICLE_DT_S = 1e-3
"""The particle model's step: crossings are found exactly whatever the step, and a
sloped wall's mirror image is exact to first order in it; the hard-disk gas
(``"disks"``) is event-driven, walls included, and does not depend on it."""


def xi_profile(
    g: dict[str, Array], chute: Chute, cells: int, kernel_m: float, many: bool = False
) -> Array:
    """Grains per unit ``xi`` at each cell, ``xi`` at each grain's own depth (``many``:
    by ``analysis.fields.kernel_profile``, the same to 1e-13, for many particles)."""
    left, width = walls_at(chute, g["y"])
    xi = np.clip((g["x"] - left) / width, 0.0, 1.0)
    w_mean = float(np.mean(width))
    edges = np.linspace(0.0, 1.0, cells + 1)
    if many:
        return np.asarray(kernel_profile(xi, edges, kernel_m / w_mean) * cells, dtype=float)
    return np.asarray(kernel_weights(xi, edges, kernel_m / w_mean).sum(axis=0) * cells, dtype=float)


def initial_classes(
    g: dict[str, Array], chute: Chute, classes: VelocityClasses, cells: int, kernel_m: float
) -> Array:
    """``R0(xi, class)``: each grain's kernel in its two nearest velocity classes."""
    left, width = walls_at(chute, g["y"])
    xi = np.clip((g["x"] - left) / width, 0.0, 1.0)
    edges = np.linspace(0.0, 1.0, cells + 1)
    k = kernel_weights(xi, edges, kernel_m / float(np.mean(width)))  # (grains, cells)
    pos = np.clip((g["vx"] - classes.u[0]) / classes.du, 0.0, classes.count - 1 - 1e-12)
    lo = np.floor(pos).astype(int)
    share = np.zeros((xi.size, classes.count))
    share[np.arange(xi.size), lo] = 1.0 - (pos - lo)
    share[np.arange(xi.size), lo + 1] += pos - lo
    return np.asarray(k.T @ share * cells, dtype=float)


def collision_fraction(g: dict[str, Array], diameter: float, tau0: float) -> Any:
    """``P(t) = min(1, d / (sqrt(pi) sd_y(t)))`` with ``sd_y`` from the batch at tau0."""
    var_y, var_v = float(np.var(g["y"])), float(np.var(g["vy"]))
    cov = float(np.mean((g["y"] - g["y"].mean()) * (g["vy"] - g["vy"].mean())))

    def p(t: float) -> float:
        s = t - tau0
        sd = math.sqrt(max(var_y + 2 * s * cov + s * s * var_v, 1e-30))
        return min(1.0, diameter / (math.sqrt(math.pi) * sd))

    return p


def class_grids(
    frame: Frame, t0: float, t1: float, u_max: float, e_w: float
) -> list[tuple[float, float]]:
    """The velocity span of the classes from each time on: ``-+u_max`` (the initial
    data's) while the walls of ``frame`` are slow, and from the last 0.5 ms sample
    before a wall first moves in fast enough to send a grain back past ``u_max`` at
    ``V - e_w (u - V)``, the span the fastest inward wall speed ``V_in`` reaches:
    ``1.05 ((1 + e_w) V_in + e_w u_max)``."""
    ts = np.linspace(t0, t1, max(2, int((t1 - t0) / 5e-4) + 1))
    inward = np.zeros(ts.size)
    for i, t in enumerate(ts):
        _, _, dl, dw = frame(float(t))
        inward[i] = max(dl, -(dl + dw), 0.0)
    reach = (1 + e_w) * inward + e_w * u_max
    fast = np.flatnonzero(reach > u_max)
    if fast.size == 0:
        return [(t0, u_max)]
    span = 1.05 * float(reach.max())
    if fast[0] == 0:
        return [(t0, span)]
    return [(t0, u_max), (float(ts[fast[0] - 1]), span)]


def ballistic(g: dict[str, Array], frame: Frame, e_w: float, taus: Array) -> list[Array]:
    """The batch's grains in free flight from ``taus[0]`` between the moving walls of
    ``frame`` (steps of at most 0.5 ms; a grain past a wall is mirrored back and sent
    at ``V - e_w (u - V)``): their ``x`` at each of ``taus``."""
    x, u = g["x"].copy(), g["vx"].copy()
    out = [x.copy()]
    t = float(taus[0])
    for target in taus[1:]:
        while target - t > 1e-12:
            dt = min(5e-4, float(target) - t)
            t += dt
            x += u * dt
            left, width, dl, dw = frame(t)
            for wall, v_wall in ((left, dl), (left + width, dl + dw)):
                past = x < wall if wall == left else x > wall
                x = np.where(past, 2 * wall - x, x)
                u = np.where(past, v_wall - e_w * (u - v_wall), u)
        out.append(x.copy())
    return out


def l1_xi(a: Array, b: Array, count: int) -> Array:
    """L1 distance per frame between profiles per unit xi (cells on [0, 1]), over the
    grains."""
    return np.asarray(l1(a, b, 1.0 / a.shape[-1], count), dtype=float)


@dataclass(frozen=True)
class KineticOutcome:
    """One batch against the kinetic model and the references, per frame."""

    simulated: Array  # (frames, cells), per unit xi
    predicted: Array
    ballistic: Array
    taus: Array
    particles: Array  # the particle model's prediction


def predict_batch(
    bg: BatchGrains, k0: int, n_t: int, chute: Chute, config: ExperimentConfig, cells: int,
    kernel_m: float, classes_count: int = CLASSES, refine: int = REFINE,
    collisions: str = DEFAULT_RULE,
) -> KineticOutcome:  # fmt: skip
    """The kinetic prediction and the ballistic reference of one batch, from frame
    ``k0`` over ``n_t`` frames (``collisions``: the particle model's rule, see
    :func:`particle_prediction`)."""
    g = bg.frames[k0]
    taus = bg.tau[k0 : k0 + n_t]
    frame = batch_frame(chute, float(g["y"].mean()), float(g["vy"].mean()),
                        config.physics.g_along_m_s2, float(taus[0]), float(taus[-1]))  # fmt: skip
    spread = float(np.sqrt(np.mean(g["vx"] ** 2)))
    u_max = max(1.05 * float(np.abs(g["vx"]).max()), 4 * spread, 1e-3)
    phys = config.physics
    grids = class_grids(frame, float(taus[0]), float(taus[-1]), u_max, phys.restitution_grain_wall)
    p_of_t = collision_fraction(g, config.grains.diameter_m, float(taus[0]))
    stages = [
        (start, FrameKinetic(float(frame(start)[1]), cells * refine,
                             VelocityClasses.spanning(classes_count, span),
                             e=phys.restitution_grain_grain, e_w=phys.restitution_grain_wall,
                             p_of_t=p_of_t, frame=frame))
        for start, span in grids
    ]  # fmt: skip
    r0 = initial_classes(g, chute, stages[0][1].classes, cells * refine, kernel_m)
    runs = run_staged(stages, r0, list(taus), float(taus[0]))
    predicted = np.array(
        [runs[float(t)].sum(axis=1).reshape(cells, refine).mean(axis=1) for t in taus]
    )
    simulated = np.array(
        [xi_profile(bg.frames[k0 + m], chute, cells, kernel_m) for m in range(n_t)]
    )
    free = ballistic(g, frame, phys.restitution_grain_wall, taus)
    ball = []
    for m, x in enumerate(free):
        left, width, _, _ = frame(float(taus[m]))
        xi = np.clip((x - left) / width, 0.0, 1.0)
        edges = np.linspace(0.0, 1.0, cells + 1)
        ball.append(kernel_weights(xi, edges, kernel_m / width).sum(axis=0) * cells)
    particles = particle_prediction(
        bg, k0, taus, chute, config, cells, kernel_m, collisions=collisions
    )
    return KineticOutcome(simulated, predicted, np.array(ball), taus, particles)


def moved_start(
    g: dict[str, Array], config: ExperimentConfig, batch: int, member: int
) -> dict[str, Array]:
    """A batch's grains ``g`` moved by normal noise of sd ``f d`` in ``x`` and ``y`` (``f =
    physics.overlap_fraction``): a start the simulation cannot tell apart from its own,
    the ``member``-th of the batch's (seeded by both numbers)."""
    sd = config.physics.overlap_fraction * config.grains.diameter_m
    noise = np.random.default_rng([batch, member]).normal(0.0, sd, (2, g["x"].size))
    return {**g, "x": g["x"] + noise[0], "y": g["y"] + noise[1]}


def depth_blind_start(
    g: dict[str, Array], diameter_m: float, batch: int, member: int
) -> dict[str, Array]:  # fmt: skip
    """A batch's grains ``g`` with each grain's place and speed across the chute kept and
    the depths and down-chute speeds, ``(y, vy)`` in pairs, dealt out among them again at
    random, no two grains closer than ``diameter_m`` (a grain that would be is dealt
    another's): what a model knows that does not know which grain is at which depth
    (docs/theory.md §9.10), the ``member``-th start of the batch's (seeded by both
    numbers)."""
    rng = np.random.default_rng([batch, member, 2])
    n = g["x"].size
    order = rng.permutation(n)
    for _ in range(100 * n):
        close = cKDTree(np.c_[g["x"], g["y"][order]]).query_pairs(diameter_m, output_type="ndarray")
        if close.size == 0:
            return {**g, "y": g["y"][order], "vy": g["vy"][order]}
        i, j = int(close[0, 0]), int(rng.integers(n))
        order[i], order[j] = order[j], order[i]
    raise ValueError(f"batch {batch}: no dealing of its {n} depths leaves the grains apart")


def particle_prediction(
    bg: BatchGrains, k0: int, taus: Array, chute: Chute, config: ExperimentConfig, cells: int,
    kernel_m: float, collisions: str = DEFAULT_RULE, copies: int | None = None,
) -> Array:  # fmt: skip
    """The particle model's profiles per unit ``xi`` (at each particle's own depth), from
    the batch's grains at frame ``k0``: each grain ``copies`` particles (by default the
    rule's :attr:`~sandbox.compare.rules.CollisionRule.copies`) with its place, depth and
    velocity, the chute's own walls, and the random numbers seeded by the batch's number.
    ``collisions`` names a rule of :data:`~sandbox.compare.rules.COLLISION_RULES`:
    ``"batch"``, crossings collide at the class model's ``P(t)``; ``"depth"``, when the
    two grains' depths are within a diameter; ``"disks"``, where two grains touch in the
    plane, as disks whose centres stay half a diameter from the walls; ``"forecast"``,
    the mean of its members' hard-disk gases, each from the grains moved by normal noise
    of sd ``f d`` (how far the simulation's contacts may overlap), seeded by the batch's
    and the member's numbers."""
    rule = collision_rule(collisions)
    g = bg.frames[k0]
    if rule.member is not None:  # the members' mean, each from its own moved start
        members = []
        for m in range(rule.members):
            moved = bg.with_frame(k0, moved_start(g, config, bg.batch, m))
            members.append(particle_prediction(moved, k0, taus, chute, config, cells, kernel_m,
                                               rule.member))  # fmt: skip
        return np.mean(members, axis=0)
    return _one_model(bg, k0, taus, chute, config, cells, kernel_m, rule,
                      rule.copies if copies is None else copies)  # fmt: skip


def _one_model(
    bg: BatchGrains, k0: int, taus: Array, chute: Chute, config: ExperimentConfig, cells: int,
    kernel_m: float, rule: CollisionRule, copies: int,
) -> Array:  # fmt: skip
    """:func:`particle_prediction` of one model under ``rule`` (no members)."""
    g = bg.frames[k0]
    phys = config.physics
    # disks keep their centres half a diameter from a wall, along its normal; the other
    # rules' particles are points, as the class model's grains
    inset = 0.5 * config.grains.diameter_m if rule.disks else 0.0

    def wall(side: Any, sign: float) -> Any:
        def at(y: Array) -> Array:
            y = np.clip(y, 0.0, chute.length_m)
            x = np.asarray(side(y), dtype=float)
            if inset == 0.0:
                return x
            slope = wall_slope(side, y)
            return x + sign * inset * np.sqrt(1.0 + slope * slope)

        return at

    model = ParticleKinetic(
        wall(chute.left_x, 1.0), wall(chute.right_x, -1.0), e=phys.restitution_grain_grain,
        e_w=phys.restitution_grain_wall, g_along=phys.g_along_m_s2,
        p_of_t=collision_fraction(g, config.grains.diameter_m, float(taus[0])), copies=copies,
        dt=PARTICLE_DT_S, seed=bg.batch,
        depth_m=config.grains.diameter_m if rule.by_depth else None,
        contact="disks" if rule.disks else "rods",
    )  # fmt: skip
    out = model.run(g["x"], g["y"], g["vx"], g["vy"], [float(t) for t in taus], float(taus[0]))
    return np.array(
        [xi_profile({"x": st.x, "y": st.y}, chute, cells, kernel_m, many=True) / copies
         for st in (out[float(t)] for t in taus)]
    )  # fmt: skip


@dataclass(frozen=True)
class Curve:
    """A model's or a reference's distance to the simulation per frame: the mean over
    batches and its standard error; with the correlation of the fluctuations (models)."""

    l1: list[float]
    l1_se: list[float]
    correlation: list[float] | None = None
    mass_lost: list[float] | None = None  # the fraction of a batch missing (models)

    def as_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"l1": self.l1, "l1_se": self.l1_se}
        if self.correlation is not None:
            out["correlation"] = self.correlation
        if self.mass_lost is not None:
            out["mass_lost"] = self.mass_lost
        return out


def curve(
    per_batch: list[Array], corr: list[Array] | None = None, lost: list[Array] | None = None
) -> Curve:
    """A :class:`Curve` from per-batch distances (and correlations, and lost grains)."""
    a = np.array(per_batch)
    se = (
        (a.std(axis=0, ddof=1) / math.sqrt(a.shape[0]))
        if a.shape[0] > 1
        else np.full(a.shape[1], np.nan)
    )
    c = None if corr is None else np.nanmean(np.array(corr), axis=0).tolist()
    m = None if lost is None else np.mean(np.array(lost), axis=0).tolist()
    return Curve(a.mean(axis=0).tolist(), se.tolist(), c, m)


@dataclass(frozen=True)
class KineticCheck:
    """The kinetic model and the references for one chute, over the frames compared."""

    times: list[float]
    batches: int
    kinetic: Curve
    baseline: Curve
    ensemble: Curve
    ballistic: Curve
    classes: int
    refine: int
    example: tuple[Array, Array, Array]  # the first batch: simulated, kinetic, particles
    particles: Curve


def check_chute(
    traj: dict[str, Array], chute: Chute, config: ExperimentConfig, cells: int, kernel_m: float,
    tau0: float, classes: int = CLASSES, refine: int = REFINE,
) -> KineticCheck:  # fmt: skip
    """Every batch with two frames after ``tau0`` predicted by the kinetic model and by
    the references, over the frames all of them share."""
    outs, counts = predict_batches(traj, chute, config, cells, kernel_m, tau0, classes, refine)
    return summarise(outs, counts, classes, refine)


def predict_batches(
    traj: dict[str, Array], chute: Chute, config: ExperimentConfig, cells: int, kernel_m: float,
    tau0: float, classes: int = CLASSES, refine: int = REFINE, share: tuple[int, int] = (0, 1),
    collisions: str = DEFAULT_RULE,
) -> tuple[list[KineticOutcome], list[int]]:  # fmt: skip
    """The batches of :func:`check_chute` predicted, with their grains; ``share = (i,
    k)``: only the ``i``-th of ``k`` consecutive runs of them (a share of the work for
    one process; the shares in order are all the batches in order)."""
    usable, n_t = compared_batches(traj, config, tau0)
    i, k = share
    mine = usable[i * len(usable) // k : (i + 1) * len(usable) // k]
    outs = [predict_batch(bg, k0, n_t, chute, config, cells, kernel_m, classes, refine,
                          collisions) for bg, k0 in mine]  # fmt: skip
    return outs, [bg.count for bg, _ in mine]


def summarise(
    outs: list[KineticOutcome], counts: list[int], classes: int = CLASSES, refine: int = REFINE
) -> KineticCheck:
    """The curves of a chute's predicted batches (in the batches' order)."""
    n_t = outs[0].taus.size
    sims = np.array([o.simulated / n for o, n in zip(outs, counts, strict=True)])
    base, ens, ball = [], [], []
    for i, (o, n) in enumerate(zip(outs, counts, strict=True)):
        base.append(l1_xi(np.full_like(o.simulated, n), o.simulated, n))
        ball.append(l1_xi(o.ballistic, o.simulated, n))
        if len(outs) > 1:
            others = np.delete(sims, i, axis=0).mean(axis=0) * n
            ens.append(l1_xi(others, o.simulated, n))
    return KineticCheck(
        times=outs[0].taus.tolist(),
        batches=len(outs),
        kinetic=model_curve([o.predicted for o in outs], outs, counts),
        baseline=curve(base),
        ensemble=curve(ens) if ens else Curve([math.nan] * n_t, [math.nan] * n_t),
        ballistic=curve(ball),
        classes=classes,
        refine=refine,
        example=(outs[0].simulated, outs[0].predicted, outs[0].particles),
        particles=model_curve([o.particles for o in outs], outs, counts),
    )


def model_curve(predicted: list[Array], outs: list[KineticOutcome], counts: list[int]) -> Curve:
    """A model's :class:`Curve` from its prediction of each batch: the distance to the
    simulation, the correlation of the fluctuations, and the grains it lost."""
    dist, corr, lost = [], [], []
    for p, o, n in zip(predicted, outs, counts, strict=True):
        dist.append(l1_xi(p, o.simulated, n))
        corr.append(correlation(p, o.simulated))
        lost.append(1.0 - p.sum(axis=1) / p.shape[1] / n)
    return curve(dist, corr, lost)
