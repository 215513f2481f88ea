"""
The simulation against the continuum models
===========================================

Three batches down a straight chute, each started from its grains 0.04 s after release:
the particle model, the kinetic model on velocity classes and the thesis's kinematic
wave predict the across-chute profile at the later frames; their L1 distance to the
simulation beside a constant density and the grains in free flight.
"""

import io

import matplotlib.pyplot as plt

import sandbox
from sandbox.compare.models import compare_models
from sandbox.compare.settings import CompareSettings
from sandbox.draw.compare import models_figure

config = sandbox.configure(
    feed={"batches": 3},
    score={"frames": 4, "box_m": 0.005},
    chutes=[sandbox.StraightChute(width_m=0.1, length_m=0.6)],
)
result = sandbox.simulate(config)
trajectories = {
    name: {c: result.trajectories[name][c] for c in result.trajectories[name].dtype.names}
    for name in result.chutes
}
comparison = compare_models(config, trajectories, CompareSettings())["straight"]
figure = models_figure("straight", comparison)  # a Figure of its own, as compare_<chute>.png

# shown through pyplot, which the gallery collects
figure.savefig(buffer := io.BytesIO(), format="png", dpi=90)
fig, ax = plt.subplots(figsize=(12, 3.2))
ax.imshow(plt.imread(io.BytesIO(buffer.getvalue())))
ax.set_axis_off()
fig.tight_layout()
plt.show()
