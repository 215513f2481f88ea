"""The physics: the pymunk world of the chute plane and the loop that runs a feed
down one chute.

- :mod:`sandbox.model.world`: the one module that builds pymunk objects (walls,
  grains, restitution per contact, body reads);
- :mod:`sandbox.model.feed`: the random draws of each new grain;
- :mod:`sandbox.model.run`: :func:`~sandbox.model.run.simulate_chute`, the loop;
- :mod:`sandbox.model.records`: what a run produces (exit records, results,
  invariants), plain arrays;
- :mod:`sandbox.model.pool`: every chute of an experiment, in parallel processes;
- :mod:`sandbox.model.stop`: signals turned into clean stops.
"""
