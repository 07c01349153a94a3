"""The ``mrta`` command line: :mod:`mrta.cli.main` builds the parser from one module per
command family (model, solve, study, show) over what they share (:mod:`mrta.cli.args`)."""
