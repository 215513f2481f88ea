"""Checks of the simulation against what is known: the validation cases with closed
forms (:mod:`sandbox.checks.validation`), an independent hard-disk model
(:mod:`sandbox.checks.reference`), and the simulation against the continuum model
(:mod:`sandbox.checks.compare`)."""
