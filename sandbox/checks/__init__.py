"""Checks of the simulation against what is known: the validation cases with closed
forms (:mod:`sandbox.checks.validation`) and an independent hard-disk model
(:mod:`sandbox.checks.reference`). The comparison with the continuum models has its own
room, :mod:`sandbox.compare`."""
