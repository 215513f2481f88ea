"""A run's flow against the continuum models (``chute compare``): the batches a
comparison takes (:mod:`~sandbox.compare.batches`), the fields' settings
(:mod:`~sandbox.compare.settings`), the particle model's collision rules
(:mod:`~sandbox.compare.rules`), the kinetic models (:mod:`~sandbox.compare.kinetic`),
the thesis's kinematic-wave model (:mod:`~sandbox.compare.thesis`) and all of them per
chute, in processes (:mod:`~sandbox.compare.models`)."""
