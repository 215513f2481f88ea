"""
A capacity curve
================

One chute with a continuous feed at three feed rates, two seeds each: its yield loss
against throughput, and the throughput at which it reaches the target loss. A real
study uses more rates, seeds and a longer feed (``chute capacity``).
"""

import matplotlib.pyplot as plt

import sandbox
from analysis.capacity import Curve, capacity, rung
from sandbox.draw.capacity import capacity_axes

rates = (0.004, 0.008, 0.016)
rungs = {"yield_loss": [], "collateral_index": []}
for rate in rates:
    values = {k: [] for k in rungs}
    for seed in (1, 2):
        config = sandbox.configure(
            seed=seed,
            physics={"t_max_s": 0.6},
            feed={"kind": "continuous", "rate_t_h": rate, "duration_s": 0.3, "v_mean_m_s": 0.5},
            score={"t_start_s": 0.2, "frames": 4},
            chutes=[sandbox.StraightChute(width_m=0.1, length_m=0.4)],
        )
        scores = sandbox.simulate(config).scores["straight"]
        for k in values:
            values[k].append(scores[k])
    for k in rungs:
        rungs[k].append(rung(rate, values[k]))
target = 0.01
curve = Curve(
    "straight", {k: tuple(v) for k, v in rungs.items()}, capacity(rungs["yield_loss"], target)
)
fig, ax = plt.subplots(figsize=(5, 3.5))
capacity_axes(ax, [curve], "yield_loss", target, "t/h")
ax.set_title(f"capacity at 1% loss: {curve.capacity.text('t/h')}", fontsize=8)
fig.tight_layout()
plt.show()
