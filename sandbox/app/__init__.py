"""The application: the ``chute`` command line (:mod:`sandbox.app.cli`, its arguments
in :mod:`sandbox.app.parser`, its commands in :mod:`sandbox.app.commands`), whole
experiments (:mod:`sandbox.app.experiment`), sweeps (:mod:`sandbox.app.sweep`), the
HTML report (:mod:`sandbox.app.report`) and the progress displays
(:mod:`sandbox.app.progress`)."""
