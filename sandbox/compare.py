"""Check a simulated chute flow against the continuum model, as numbers.

What ``chute compare RUN_DIR`` does, per chute of constant width:

1. Coarse-grain every batch (grains released together on the feed line) at
   each recorded frame: the across-chute density rho(x, tau) and flux
   q = rho u (u the horizontal speed), tau the time since the batch's release
   (the continuum model's "t ~ time down the chute"), x measured from the
   local left wall (so the bent chute's dog-leg is followed). Only frames with
   the whole batch still on the chute are used (mass = batch size exactly).
2. The measured fundamental diagram: all (rho, q) samples, split by the sign
   of u, binned; a closed one-maximum curve fitted to the binned |q|
   (``analysis.fields.measured_diagram``), used through
   ``continuum.diagrams.from_table``. rho_max is 1.05 times the largest density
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

Chutes whose width varies (widening, tapered) are skipped with the reason:
the 1-D model has a fixed width.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy import optimize

from analysis.fields import (
    coarse_grain,
    density_extrema,
    match_fraction,
    measured_diagram,
    velocity_roots,
)
from continuum import diagrams
from continuum.grid import Grid, Wall
from continuum.march import initial_state, march
from continuum.schemes import GodunovScheme, Problem

from .config import ExperimentConfig
from .errors import ConfigError
from .geometry import Chute

Array = NDArray[np.float64]


@dataclass(frozen=True, kw_only=True)
class CompareSettings:
    """How fields are made and compared."""

    cells: int = 150
    width_m: float = 0.002
    kernel: str = "gaussian"
    tau0_s: float = 0.04
    bins: int = 24
    fit_batches: int = 3

    def __post_init__(self) -> None:
        if isinstance(self.cells, bool) or not isinstance(self.cells, int) or self.cells < 10:
            raise ConfigError(f"cells = {self.cells!r} is not allowed: a whole number >= 10")
        if not (self.width_m > 0):
            raise ConfigError(f"width_m = {self.width_m!r} is not allowed: > 0 (metres)")
        if self.kernel not in ("gaussian", "lucy"):
            raise ConfigError(f"kernel = {self.kernel!r} is not allowed: gaussian or lucy")
        if not (self.tau0_s >= 0):
            raise ConfigError(f"tau0_s = {self.tau0_s!r} is not allowed: >= 0 (seconds)")


@dataclass(frozen=True)
class BatchFields:
    """Coarse-grained fields of one batch: shape (frames, cells)."""

    batch: int
    grains: int
    tau: Array
    density: Array
    flux: Array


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
            f = coarse_grain(
                xi[here],
                traj["vx"][here],
                window=(0.0, width),
                cells=settings.cells,
                width=settings.width_m,
                kernel=settings.kernel,
            )
            taus.append(tf - tb)
            dens.append(f.density)
            flux.append(f.flux)
        if len(taus) >= 3:
            out.append(BatchFields(int(b), n, np.array(taus), np.array(dens), np.array(flux)))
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


def l1(a: Array, b: Array, dx: float, mass: float) -> Array:
    """L1 distance per frame, normalised by the mass."""
    return np.sum(np.abs(a - b), axis=-1) * dx / mass


def compare_fields(
    fields: list[BatchFields],
    width: float,
    settings: CompareSettings,
    diagram: diagrams.FundamentalDiagram | None = None,
    nu: float | None = None,
    scale: bool = False,
) -> dict[str, Any]:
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
    dx = width / settings.cells
    rho_max = 1.05 * max(float(f.density.max()) for f in fields)
    md = measured_diagram(
        np.concatenate([f.density.ravel() for f in fields]),
        np.concatenate([f.flux.ravel() for f in fields]),
        rho_max,
        settings.bins,
    )
    diag = diagram or diagrams.from_table(md.rho_fit, md.q_fit, name="measured")
    usable = []
    for f in fields:
        k0 = int(np.searchsorted(f.tau, settings.tau0_s - 1e-9))
        if f.tau.size - k0 >= 3:
            usable.append((f, k0))
    if not usable:
        raise ConfigError(f"no batch has two frames after tau0 = {settings.tau0_s} s")

    a = b = 1.0
    if scale:
        a = diag.rho_max / rho_max
        b = diag.q_max / max(float(md.q_fit.max()), 1e-300)

    def predict(f: BatchFields, k0: int, nu_: float) -> Array:
        # rho_t + q_x = nu rho_xx with rho' = a rho, q' = b q holds for t' = (a/b) t
        # and nu' = (b/a) nu
        taus = f.tau[k0:] * (a / b)
        rho = continuum_prediction(
            diag, width, nu_ * b / a, a * f.density[k0], b * f.flux[k0], taus
        )
        return rho / a

    if nu is None:

        def objective(log_nu: float) -> float:
            errs = []
            for f, k0 in usable[: settings.fit_batches]:
                pr = predict(f, k0, 10.0**log_nu)
                errs.append(float(l1(pr[1], f.density[k0 + 1], dx, f.grains)))
            return float(np.mean(errs))

        res = optimize.minimize_scalar(
            objective, bounds=(-8.0, -2.0), method="bounded", options={"xatol": 0.05}
        )
        nu = float(10.0**res.x)
    n_t = min(f.tau.size - k0 for f, k0 in usable)
    taus = usable[0][0].tau[usable[0][1] : usable[0][1] + n_t]
    curves, base, first_pred = [], [], None
    clusters_pred, clusters_obs, voids_pred, voids_obs = [], [], [], []
    example: dict[str, Any] = {}
    hits_c: list[float] = []
    hits_v: list[float] = []
    x = (np.arange(settings.cells) + 0.5) * dx
    for f, k0 in usable:
        pr = predict(f, k0, nu)[:n_t]
        sim = f.density[k0 : k0 + n_t]
        curves.append(l1(pr, sim, dx, f.grains))
        base.append(l1(np.full_like(sim, f.grains / width), sim, dx, f.grains))
        if first_pred is None:
            first_pred = (sim, pr)
            example.update(batch=f.batch, tau_s=float(f.tau[k0 + n_t - 1]))
        with np.errstate(invalid="ignore", divide="ignore"):
            rho0 = f.density[k0]
            u0 = np.where(rho0 > 0.2 * rho0.mean(), f.flux[k0] / rho0, np.nan)
        pred = velocity_roots(x, u0)
        obs = density_extrema(x, sim[-1], prominence=0.3 * float(sim[-1].mean()))
        if len(hits_c) == 0:
            cont = density_extrema(x, pr[-1], prominence=0.3 * float(pr[-1].mean()))
            example.update(
                clusters_predicted_m=pred.clusters.tolist(),
                clusters_observed_m=obs.clusters.tolist(),
                clusters_continuum_m=cont.clusters.tolist(),
                voids_predicted_m=pred.voids.tolist(),
                voids_observed_m=obs.voids.tolist(),
                voids_continuum_m=cont.voids.tolist(),
            )
        tol = 2 * settings.width_m
        hits_c.append(match_fraction(pred.clusters, obs.clusters, tol))
        hits_v.append(match_fraction(pred.voids, obs.voids, tol))
        clusters_pred.append(pred.clusters.size)
        clusters_obs.append(obs.clusters.size)
        voids_pred.append(pred.voids.size)
        voids_obs.append(obs.voids.size)
    cur, bas = np.array(curves), np.array(base)
    nb = cur.shape[0]

    def se(a: Array) -> list[float]:
        return (
            (a.std(axis=0, ddof=1) / math.sqrt(nb)).tolist() if nb > 1 else [math.nan] * a.shape[1]
        )

    def nanmean(v: list[float]) -> float:
        a = np.array(v, dtype=float)
        return float(np.nanmean(a)) if np.any(np.isfinite(a)) else math.nan

    return {
        "times": taus.tolist(),
        "l1": cur.mean(axis=0).tolist(),
        "l1_se": se(cur),
        "l1_baseline": bas.mean(axis=0).tolist(),
        "l1_baseline_se": se(bas),
        "nu_m2_s": nu,
        "diagram_used": diag.name,
        "scale_density": a,
        "scale_flux": b,
        "rho_max": rho_max,
        "width_m": width,
        "batches": nb,
        "diagram": {
            "rho": md.rho_fit.tolist(),
            "q": md.q_fit.tolist(),
            "rho_bins": md.rho.tolist(),
            "q_right": md.q_right.tolist(),
            "q_left": md.q_left.tolist(),
            "count_right": md.count_right.tolist(),
            "count_left": md.count_left.tolist(),
        },
        "clusters": {
            "predicted_per_batch": float(np.mean(clusters_pred)),
            "observed_per_batch": float(np.mean(clusters_obs)),
            "matched_fraction": nanmean(hits_c),
        },
        "voids": {
            "predicted_per_batch": float(np.mean(voids_pred)),
            "observed_per_batch": float(np.mean(voids_obs)),
            "matched_fraction": nanmean(hits_v),
        },
        "positions_first_batch": example,
        "_example": first_pred,
        "_measured": md,
    }


def compare_run(
    config: ExperimentConfig,
    trajectories: dict[str, dict[str, Array]],
    settings: CompareSettings,
    diagram: diagrams.FundamentalDiagram | None = None,
) -> dict[str, dict[str, Any]]:
    """Per chute: the comparison, or ``{"skipped": reason}``."""
    out: dict[str, dict[str, Any]] = {}
    for chute in config.chutes:
        width = constant_width(chute)
        if config.feed.kind != "batches":
            out[chute.name] = {
                "skipped": "the comparison follows batches released together; this run's "
                "feed is continuous"
            }
            continue
        if width is None:
            out[chute.name] = {
                "skipped": "its width varies down the chute; the 1-D model has a fixed width"
            }
            continue
        if chute.name not in trajectories:
            out[chute.name] = {"skipped": "no trajectories recorded for this chute"}
            continue
        fields = batch_fields(trajectories[chute.name], chute, config, settings)
        out[chute.name] = compare_fields(
            fields, width, settings, diagram, scale=diagram is not None
        )
    return out


def public(result: dict[str, Any]) -> dict[str, Any]:
    """The JSON-ready part of a comparison (no arrays kept for plotting)."""
    return {k: v for k, v in result.items() if not k.startswith("_")}
