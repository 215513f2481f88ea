"""Check a simulated chute flow against the continuum model, as numbers.

What ``chute compare RUN_DIR`` does for the thesis model, per chute:

1. Coarse-grain every batch (grains released together on the feed line) at
   each recorded frame: the across-chute density rho(x, tau) and flux
   q = rho u (u the horizontal speed), tau the time since the batch's release
   (the continuum model's "t ~ time down the chute"), x measured from the
   local left wall (so the bent chute's dog-leg is followed). Only frames with
   the whole batch still on the chute are used (mass = batch size exactly).
2. The measured fundamental diagram: all (rho, q) samples, split by the sign
   of u, binned; a closed one-maximum curve fitted to the binned |q|
   (``analysis.fields.measured_diagram``), used through
   ``continuum.wave.diagrams.from_table``. rho_max is 1.05 times the largest density
   seen: a batch spreads down the chute as well as across, so its across-chute
   density (a projection) can exceed 1 / diameter where grains overlap in x.
3. For each batch, the profile at ``tau0`` is the initial condition of the
   continuum model (conservative Godunov scheme, walls at both sides, branch
   = sign of the measured flux); it is marched to the later frames.
   The viscosity nu is fitted once per chute (documented rule): the value in
   [1e-8, 1e-2] m^2/s minimising the mean L1 distance at the *first* later
   frame only, so every later frame is an out-of-sample prediction.
4. Distances: ``l1(tau) = int |rho_continuum - rho_sim| dx / N`` (N grains in
   the batch), and the baseline ``l1_baseline`` of a constant density N / W;
   means over batches with their standard errors.
5. Clusters and voids (thesis App. B): predicted at roots of the measured
   u(x, tau0) where u falls (clusters) or rises (voids); observed as density
   maxima / minima of the simulation at the last frame; the fraction of
   predictions with an observation within two kernel widths.

On a chute whose width varies (widening, tapered) the fields are drawn per unit
``xi * W_ref`` (``xi`` a grain's place between the walls at its own depth, ``W_ref`` the
exit's width), the diagram is fitted to the lab density and flux, and the model is
marched between the walls at each batch's depth (``continuum.wave.thesis_frame``,
docs/theory.md §9.5).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray
from scipy import optimize

from analysis.fields import (
    MeasuredDiagram,
    correlation,
    density_extrema,
    l1,
    match_fraction,
    measured_diagram,
    velocity_roots,
)
from continuum.kinetic.frame import Frame
from continuum.wave import diagrams
from continuum.wave.grid import Grid, Wall
from continuum.wave.march import initial_state, march
from continuum.wave.schemes import GodunovScheme, Problem
from continuum.wave.thesis_frame import march_frame

from ..config import ExperimentConfig
from ..errors import ConfigError
from ..geometry import Chute
from .batches import batch_frame, batch_grains, walls_at
from .settings import CompareSettings, usable_batches

Array = NDArray[np.float64]


@dataclass(frozen=True)
class BatchFields:
    """Coarse-grained fields of one batch: shape (frames, cells)."""

    batch: int
    count: int  # grains in the batch
    tau: Array
    density: Array
    flux: Array
    frame: Frame | None = None  # varying width: the walls at the batch's depth, in tau
    stretch: Array | None = None  # varying width: w(tau) / the reference width, per frame

    def lab(self) -> tuple[Array, Array]:
        """Density and flux in the lab (per metre across): the fields are per unit
        ``xi * W_ref`` where the width varies."""
        if self.stretch is None:
            return self.density, self.flux
        return self.density / self.stretch[:, None], self.flux / self.stretch[:, None]


def constant_width(chute: Chute) -> float | None:
    """The chute's width if it is the same all the way down, else None."""
    left, right = chute.walls()
    ys = np.union1d(left[:, 1], right[:, 1])
    w = chute.right_x(ys) - chute.left_x(ys)
    return float(w[0]) if np.ptp(w) <= 1e-9 * max(float(w[0]), 1e-12) else None


def batch_fields(
    traj: dict[str, Array], chute: Chute, config: ExperimentConfig, settings: CompareSettings
) -> list[BatchFields]:
    """Fields of every batch at every frame where the whole batch is on the chute."""
    width = constant_width(chute)
    if width is None:
        raise ConfigError(
            f"chute {chute.name!r}: its width varies; the 1-D model needs a fixed one"
        )
    batch = traj["batch"].astype(int)
    t = traj["t"]
    xi = np.clip(traj["x"] - chute.left_x(traj["y"]), 0.0, width)
    out = []
    for b in np.unique(batch):
        sel = batch == b
        sizes = np.bincount(traj["grain_id"][sel].astype(int))
        n = int(np.count_nonzero(sizes))
        tb = b * config.feed.delay_s
        frames = np.unique(t[sel])
        taus, dens, flux = [], [], []
        for tf in frames:
            here = sel & (t == tf)
            if np.count_nonzero(here) != n:
                continue  # part of the batch has left (or not all of it is recorded)
            f = settings.coarse_grain(xi[here], traj["vx"][here], width)
            taus.append(tf - tb)
            dens.append(f.density)
            flux.append(f.flux)
        if len(taus) >= 3:
            out.append(BatchFields(int(b), n, np.array(taus), np.array(dens), np.array(flux)))
    return out


def reference_width(chute: Chute) -> float:
    """The width the fields of a chute of varying width are drawn on: its exit's."""
    return float(chute.right_x(chute.exit_y) - chute.left_x(chute.exit_y))


def frame_fields(
    traj: dict[str, Array], chute: Chute, config: ExperimentConfig, settings: CompareSettings
) -> list[BatchFields]:
    """Fields of every batch of a chute whose width varies, per unit ``xi * W_ref``
    (``xi`` each grain's place between the walls at its own depth, ``W_ref`` the exit's
    width: :func:`reference_width`), at every frame with the whole batch on the chute;
    each batch with the walls at its depth predicted from its mean depth and speed at
    tau0 (free fall, the kinetic comparison's rule), which the thesis model follows."""
    w_ref = reference_width(chute)
    g = config.physics.g_along_m_s2
    out = []
    for bg in batch_grains(traj, config):
        k0 = min(int(np.searchsorted(bg.tau, settings.tau0_s - 1e-9)), bg.tau.size - 1)
        g0 = bg.frames[k0]
        frame = batch_frame(chute, float(g0["y"].mean()), float(g0["vy"].mean()), g,
                            float(bg.tau[k0]), float(bg.tau[-1]))  # fmt: skip
        dens, flux = [], []
        for fr in bg.frames:
            left, width = walls_at(chute, fr["y"])
            xi = np.clip((fr["x"] - left) / width, 0.0, 1.0)
            f = settings.coarse_grain(xi * w_ref, fr["vx"], w_ref)
            dens.append(f.density)
            flux.append(f.flux)
        stretch = np.array([frame(float(t))[1] / w_ref for t in bg.tau])
        fields = BatchFields(bg.batch, bg.count, bg.tau, np.array(dens), np.array(flux),
                             frame=frame, stretch=stretch)  # fmt: skip
        out.append(fields)
    return out


def continuum_prediction(
    diagram: diagrams.FundamentalDiagram,
    width: float,
    nu: float,
    density0: Array,
    flux0: Array,
    taus: Array,
) -> Array:
    """March the continuum model from (density0, flux0) at taus[0] to every tau."""
    cells = density0.size
    p = Problem(diagram, Grid(x_left=0.0, x_right=width, cells=cells), nu, Wall(), Wall())
    top = diagram.rho_max * (1 - 1e-9)
    rho0 = np.clip(density0, 0.0, top)
    branch = np.where(flux0 < 0, -1, 1)
    st = initial_state(p, rho0, branch)
    st.t = float(taus[0])
    res = march(p, GodunovScheme(order=2), st, list(taus))
    return res.rho


@dataclass(frozen=True)
class FeatureMatch:
    """Clusters and voids of one comparison (thesis App. B), means per batch: predicted
    at the roots of the measured u(x, tau0), observed as density extrema of the
    simulation at the last frame, and the fraction of predictions matched."""

    predicted_per_batch: float
    observed_per_batch: float
    matched_fraction: float


@dataclass(frozen=True)
class Comparison:
    """The simulation against the continuum model for one chute.

    Everything but :attr:`example` and :attr:`measured` (kept for the picture) goes to
    ``compare.json`` through :meth:`as_dict`.
    """

    times: list[float]
    l1: list[float]
    l1_se: list[float]
    l1_baseline: list[float]
    l1_baseline_se: list[float]
    correlation: list[float]
    """Pearson's correlation of predicted and simulated fluctuations, mean over batches."""
    mass_lost: list[float]
    """The fraction of a batch's grains missing from the prediction, mean over batches:
    round-off between fixed walls; where walls close on a batch, the grains the model's
    density cap took out (``continuum.wave.thesis_frame``)."""
    nu_m2_s: float
    diagram_used: str
    scale_density: float
    scale_flux: float
    rho_max: float
    width_m: float
    batches: int
    clusters: FeatureMatch
    voids: FeatureMatch
    positions_first_batch: dict[str, Any]
    example: tuple[Array, Array]
    """The first batch's simulated and predicted density, shape (frames, cells)."""
    measured: MeasuredDiagram

    def as_dict(self) -> dict[str, Any]:
        """The JSON-ready record (no arrays kept for plotting)."""
        md = self.measured
        out = {
            f.name: getattr(self, f.name)
            for f in dataclasses.fields(self)
            if f.name not in ("example", "measured", "clusters", "voids")
        }
        out["diagram"] = {
            "rho": md.rho_fit.tolist(),
            "q": md.q_fit.tolist(),
            "rho_bins": md.rho.tolist(),
            "q_right": md.q_right.tolist(),
            "q_left": md.q_left.tolist(),
            "count_right": md.count_right.tolist(),
            "count_left": md.count_left.tolist(),
        }
        out["clusters"] = dataclasses.asdict(self.clusters)
        out["voids"] = dataclasses.asdict(self.voids)
        return out


@dataclass(frozen=True)
class _Predictor:
    """The continuum model in the measured units: densities scaled by ``a`` and
    fluxes by ``b`` into the diagram's own units (1 and 1 for a fitted diagram).
    rho_t + q_x = nu rho_xx with rho' = a rho, q' = b q holds for t' = (a / b) t and
    nu' = (b / a) nu."""

    diagram: diagrams.FundamentalDiagram
    width: float
    a: float = 1.0
    b: float = 1.0

    def __call__(self, f: BatchFields, k0: int, nu: float, frames: int | None = None) -> Array:
        """The prediction from frame ``k0`` to the last (or to ``frames`` frames)."""
        end = f.tau.size if frames is None else k0 + frames
        taus = f.tau[k0:end] * (self.a / self.b)
        if f.frame is not None:
            return self._in_frame(f.frame, f, k0, nu, taus)
        rho = continuum_prediction(
            self.diagram,
            self.width,
            nu * self.b / self.a,
            self.a * f.density[k0],
            self.b * f.flux[k0],
            taus,
        )
        return rho / self.a

    def _in_frame(self, frame: Frame, f: BatchFields, k0: int, nu: float, taus: Array) -> Array:
        """The march between the batch's walls (``continuum.wave.thesis_frame``), in the
        diagram's units (time ``t' = (a / b) t``), back per unit ``xi * W_ref``."""
        back = self.b / self.a

        def scaled(t: float) -> tuple[float, float, float, float]:  # the frame in t'
            left, width, dl, dw = frame(t * back)
            return left, width, dl * back, dw * back

        r0 = self.a * self.width * f.density[k0]  # R = W_ref rho' grains per unit xi
        branch = np.where(f.flux[k0] < 0, -1, 1).astype(np.int8)
        res = march_frame(self.diagram, nu * self.b / self.a, scaled, r0, branch,
                          list(taus), GodunovScheme(order=2))  # fmt: skip
        return np.asarray(res.R / (self.a * self.width), dtype=float)


def compare_fields(
    fields: list[BatchFields],
    width: float,
    settings: CompareSettings,
    diagram: diagrams.FundamentalDiagram | None = None,
    nu: float | None = None,
    scale: bool = False,
) -> Comparison:
    """The check itself, on fields of any origin (simulation or synthetic).

    ``diagram`` defaults to the one fitted to the fields; ``nu`` to the fit on
    the first frame after tau0 (see the module docstring). With ``scale`` the
    diagram is in its own units (e.g. the thesis's rho_max = 15): densities are
    scaled by ``a = rho_max(diagram) / rho_max(measured)``, fluxes by
    ``b = Q_max(diagram) / Q_max(fitted)``, so time is ``t' = (a / b) t`` and
    ``nu' = (b / a) nu`` in those units; results come back in the
    measured units (grains per metre, seconds, m^2/s). The shape of the diagram
    is then what is tested.
    """
    if not fields:
        raise ConfigError("no batch has enough frames on the chute to compare")
    labs = [f.lab() for f in fields]
    rho_max = 1.05 * max(float(d.max()) for d, _ in labs)
    md = measured_diagram(
        np.concatenate([d.ravel() for d, _ in labs]),
        np.concatenate([q.ravel() for _, q in labs]),
        rho_max,
        settings.bins,
    )
    diag = diagram or diagrams.from_table(md.rho_fit, md.q_fit, name="measured")
    usable = usable_batches(fields, settings.tau0_s)
    predict = _Predictor(diag, width)
    if scale:
        a = diag.rho_max / rho_max
        b = diag.q_max / max(float(md.q_fit.max()), 1e-300)
        predict = _Predictor(diag, width, a, b)
    dx = width / settings.cells
    if nu is None:
        nu = _fit_nu(predict, usable[: settings.fit_batches], dx)
    return _compare_batches(predict, usable, nu, settings, md, rho_max)


def _fit_nu(predict: _Predictor, batches: list[tuple[BatchFields, int]], dx: float) -> float:
    """The viscosity in [1e-8, 1e-2] m^2/s that minimises the mean L1 distance at the
    first frame after tau0 only: every later frame is an out-of-sample prediction."""

    def objective(log_nu: float) -> float:
        errs = []
        for f, k0 in batches:
            pr = predict(f, k0, 10.0**log_nu, frames=2)
            errs.append(float(l1(pr[1], f.density[k0 + 1], dx, f.count)))
        return float(np.mean(errs))

    res = optimize.minimize_scalar(
        objective, bounds=(-8.0, -2.0), method="bounded", options={"xatol": 0.05}
    )
    return float(10.0**res.x)


class _BatchOutcome(NamedTuple):
    """One batch compared: its L1 curves, and its clusters and voids."""

    l1: Array
    l1_baseline: Array
    correlation: Array
    mass_lost: Array  # the batch's grains missing from the prediction (fraction)
    clusters: tuple[int, int, float]  # predicted, observed, matched fraction
    voids: tuple[int, int, float]


def _compare_batch(
    f: BatchFields, k0: int, pr: Array, n_t: int, width: float, settings: CompareSettings
) -> tuple[_BatchOutcome, dict[str, Any]]:
    """L1 distances of one batch's prediction ``pr`` and of the constant density, and
    the App. B features; with the positions of the features, for the first batch."""
    dx = width / settings.cells
    x = (np.arange(settings.cells) + 0.5) * dx
    sim = f.density[k0 : k0 + n_t]
    with np.errstate(invalid="ignore", divide="ignore"):
        rho0 = f.density[k0]
        u0 = np.where(rho0 > 0.2 * rho0.mean(), f.flux[k0] / rho0, np.nan)
    pred = velocity_roots(x, u0)
    obs = density_extrema(x, sim[-1], prominence=0.3 * float(sim[-1].mean()))
    cont = density_extrema(x, pr[-1], prominence=0.3 * float(pr[-1].mean()))
    tol = 2 * settings.width_m
    outcome = _BatchOutcome(
        l1(pr, sim, dx, f.count),
        l1(np.full_like(sim, f.count / width), sim, dx, f.count),
        correlation(pr, sim),
        1.0 - pr.sum(axis=-1) * dx / f.count,
        (pred.clusters.size, obs.clusters.size, match_fraction(pred.clusters, obs.clusters, tol)),
        (pred.voids.size, obs.voids.size, match_fraction(pred.voids, obs.voids, tol)),
    )
    positions = {
        "clusters_predicted_m": pred.clusters.tolist(),
        "clusters_observed_m": obs.clusters.tolist(),
        "clusters_continuum_m": cont.clusters.tolist(),
        "voids_predicted_m": pred.voids.tolist(),
        "voids_observed_m": obs.voids.tolist(),
        "voids_continuum_m": cont.voids.tolist(),
    }
    return outcome, positions


def _compare_batches(
    predict: _Predictor,
    usable: list[tuple[BatchFields, int]],
    nu: float,
    settings: CompareSettings,
    md: MeasuredDiagram,
    rho_max: float,
) -> Comparison:
    """Every usable batch predicted from tau0 and compared over the frames all share;
    means over batches with their standard errors."""
    n_t = min(f.tau.size - k0 for f, k0 in usable)
    first, k_first = usable[0]
    outcomes, example, positions = [], None, {}
    for f, k0 in usable:
        pr = predict(f, k0, nu)[:n_t]
        outcome, where = _compare_batch(f, k0, pr, n_t, predict.width, settings)
        if example is None:
            example = (f.density[k0 : k0 + n_t], pr)
            positions = {"batch": f.batch, "tau_s": float(f.tau[k0 + n_t - 1]), **where}
        outcomes.append(outcome)
    assert example is not None  # usable is never empty
    cur = np.array([o.l1 for o in outcomes])
    bas = np.array([o.l1_baseline for o in outcomes])
    return Comparison(
        times=first.tau[k_first : k_first + n_t].tolist(),
        l1=cur.mean(axis=0).tolist(),
        l1_se=_se(cur),
        l1_baseline=bas.mean(axis=0).tolist(),
        l1_baseline_se=_se(bas),
        correlation=np.nanmean(np.array([o.correlation for o in outcomes]), axis=0).tolist(),
        mass_lost=np.mean([o.mass_lost for o in outcomes], axis=0).tolist(),
        nu_m2_s=nu,
        diagram_used=predict.diagram.name,
        scale_density=predict.a,
        scale_flux=predict.b,
        rho_max=rho_max,
        width_m=predict.width,
        batches=len(outcomes),
        clusters=_features([o.clusters for o in outcomes]),
        voids=_features([o.voids for o in outcomes]),
        positions_first_batch=positions,
        example=example,
        measured=md,
    )


def _se(a: Array) -> list[float]:
    """Standard errors over batches (rows), per frame; nan with one batch."""
    nb = a.shape[0]
    return (a.std(axis=0, ddof=1) / math.sqrt(nb)).tolist() if nb > 1 else [math.nan] * a.shape[1]


def _features(per_batch: list[tuple[int, int, float]]) -> FeatureMatch:
    matched = np.array([m for _, _, m in per_batch], dtype=float)
    return FeatureMatch(
        predicted_per_batch=float(np.mean([p for p, _, _ in per_batch])),
        observed_per_batch=float(np.mean([o for _, o, _ in per_batch])),
        matched_fraction=float(np.nanmean(matched)) if np.any(np.isfinite(matched)) else math.nan,
    )


class Skipped(NamedTuple):
    """A chute that was not compared, and why."""

    skipped: str

    def as_dict(self) -> dict[str, Any]:
        return {"skipped": self.skipped}
