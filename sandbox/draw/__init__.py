"""Pictures: the figures of a run (:mod:`sandbox.draw.figures`) and animations of the
flow (:mod:`sandbox.draw.animation`). They take records and return figures or write
the one file asked for; they never read a run folder."""
