"""
Line-scan images of two chutes
==============================

What the sorter's camera sees at the exit of a straight and a tapered chute fed at one
rate: position across the exit against the time each grain leaves, grains to scale.
"""

import matplotlib.pyplot as plt

import sandbox

config = sandbox.configure(
    feed={"batches": 6},
    score={"frames": 6, "box_m": 0.005},
    chutes=[
        sandbox.StraightChute(width_m=0.1, length_m=0.5),
        sandbox.TaperedChute(
            width_m=0.1, outlet_width_m=0.06, taper_start_m=0.15, taper_end_m=0.3, length_m=0.5
        ),
    ],
)
result = sandbox.simulate(config)
fig, axes = plt.subplots(1, 2, figsize=(7, 6))
for ax, name in zip(axes, result.chutes, strict=True):
    sandbox.draw_linescan(result, name, ax=ax)
fig.tight_layout()
plt.show()
