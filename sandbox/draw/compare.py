"""``compare_<chute>.png``: the simulation against every continuum model, and the
references (:mod:`sandbox.compare.kinetic`)."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from ..compare.models import ModelsComparison
from ..compare.rules import collision_rule

__all__ = ["models_figure"]


def models_figure(name: str, result: ModelsComparison) -> Figure:
    """The first batch simulated and predicted (x-tau images, per unit xi), the L1
    distance of each model and reference against tau, and the correlation of the
    models' fluctuations with the simulation's.

    Parameters
    ----------
    name : str
        The chute's name, for the title.
    result : ModelsComparison
        The chute's comparison (:func:`sandbox.compare.models.compare_models`).

    Returns
    -------
    matplotlib.figure.Figure
        The images, the L1 panel and the correlation panel.
    """
    d = result.as_dict()
    taus = np.asarray(d["times"])
    sim, pred, part = result.kinetic.example
    # the rule the model ran, called the default only when it is
    rule = collision_rule(result.collisions).label or " (the default)"
    particle_label = "particle model" + rule
    fig = Figure(figsize=(19, 4.8), layout="constrained")
    ax = fig.subplots(1, 5)
    extent = (0.0, 1.0, float(taus[0]), float(taus[-1]))
    vmax = float(max(sim.max(), pred.max(), part.max()))
    for a, data, title in (
        (ax[0], sim, "simulation (first batch)"),
        (ax[1], part, particle_label),
        (ax[2], pred, "kinetic model (velocity classes)"),
    ):
        im = a.imshow(data, origin="lower", aspect="auto", extent=extent, vmin=0, vmax=vmax,
                      cmap="viridis", interpolation="nearest")  # fmt: skip
        a.set_xlabel("xi = (x - left wall) / width")
        a.set_ylabel("tau: time since release (s)")
        a.set_title(title)
    bar = fig.colorbar(im, ax=ax[2])
    # titled above, not labelled at its side: there the label would run into the
    # distance panel's own axis label and read as one
    bar.ax.set_title("grains\nper unit xi", fontsize=9)
    particles, classes = d["models"]["particles"], d["models"]["kinetic"]
    curves = [
        (particle_label, particles["l1"], particles["l1_se"], "tab:orange", "-"),
        ("kinetic model (velocity classes)", classes["l1"], classes["l1_se"], "tab:green", "-"),
        ("thesis model", d["models"]["thesis"].get("l1"), d["models"]["thesis"].get("l1_se"),
         "tab:red", "-"),
        ("constant density", d["l1_baseline"], d["l1_baseline_se"], "0.4", "--"),
        ("other batches' mean", d["l1_ensemble"], d["l1_ensemble_se"], "tab:purple", ":"),
        ("free flight (no collisions)", d["l1_ballistic"], d["l1_ballistic_se"], "tab:blue", ":"),
    ]  # fmt: skip
    for label, l1, se, colour, ls in curves:
        if l1 is None:
            continue
        t = taus[: len(l1)]
        ax[3].errorbar(t, l1, yerr=np.nan_to_num(np.asarray(se, float)), label=label,
                       color=colour, ls=ls, capsize=2)  # fmt: skip
    ax[3].set_xlabel("tau (s)")
    ax[3].set_ylabel("L1 distance / grains")
    ax[3].set_ylim(bottom=0)
    ax[3].set_title(f"{d['batches']} batches (lower is better)")
    ax[3].legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=2)
    for label, key, colour in ((particle_label, "particles", "tab:orange"),
                               ("kinetic model (velocity classes)", "kinetic", "tab:green"),
                               ("thesis model", "thesis", "tab:red")):  # fmt: skip
        c = d["models"][key].get("correlation")
        if c is not None:
            ax[4].plot(taus[: len(c)], c, color=colour, label=label, marker="o", ms=3)
    ax[4].axhline(0, color="k", lw=0.6)
    ax[4].set_ylim(-0.5, 1.05)
    ax[4].set_xlabel("tau (s)")
    ax[4].set_ylabel("correlation of the fluctuations")
    ax[4].set_title("pattern: 1 the same, 0 unrelated")
    ax[4].legend(fontsize=7)
    fig.suptitle(f"{name}: simulation against the continuum models", fontsize=10)
    return fig
