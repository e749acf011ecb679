"""The multi-seed training benchmark: settings × env × seed (:mod:`.runs`), aggregated with
rliable (:mod:`.aggregate`); the ``duck-benchmark`` command is :mod:`agents.cli.benchmark`."""
