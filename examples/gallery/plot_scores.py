"""
Yield loss per chute
====================

The figure a sorter engineer acts on: the good grains blown out with the defects, per
chute, for the configured air-jet array, at one throughput.
"""

import matplotlib.pyplot as plt

import sandbox

config = sandbox.configure(
    feed={"batches": 6},
    score={"frames": 6, "box_m": 0.005},
    chutes=[
        sandbox.StraightChute(width_m=0.1, length_m=0.5),
        sandbox.BentChute(
            width_m=0.1, shift_m=0.05, bend_start_m=0.15, bend_end_m=0.3, length_m=0.5
        ),
    ],
)
result = sandbox.simulate(config)
fig, axes = plt.subplots(1, 2, figsize=(8, 3.5))
sandbox.draw_scores(result, "yield_loss", ax=axes[0])
sandbox.draw_dispersion(result, ax=axes[1])
fig.tight_layout()
plt.show()
