"""The run folder on disk: its files written atomically and read back with checks
(:mod:`sandbox.store.folder`), and the checkpoints of a run that is going
(:mod:`sandbox.store.checkpoints`)."""
