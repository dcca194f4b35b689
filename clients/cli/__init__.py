"""The ``slipevo`` command line: one typer app, one small module per command.

- :mod:`clients.cli.main` — the app and the list of command modules
- :mod:`service.cli.errors` — one-line error reports with exit status 2
- :mod:`clients.cli.options` — shared options (mode, grid, scenario, --json)
- :mod:`clients.cli.inputs` — genomes from ``--genome`` and ``--genomes-file``
- :mod:`clients.cli.summary` — per-genome figures of an evaluation, as JSON-ready dicts
- :mod:`clients.cli.render` — the stability map drawn in the terminal
- :mod:`clients.cli.evaluate` — ``slipevo evaluate``
"""
