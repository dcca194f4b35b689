"""The ``slipevo`` command line: one typer app, one small module per command; the commands a
user runs live here, the service's own (``serve``, ``worker``, ``db``, ``token``) in
:mod:`service.cli`, with the one-line error reports (exit status 2) of every command
(:mod:`service.cli.errors`).

- :mod:`clients.cli.main` — the app and the list of command modules
- :mod:`clients.cli.options` — shared options (mode, grid, scenario, --json)
- :mod:`clients.cli.inputs` — genomes from ``--genome`` and ``--genomes-file``
- :mod:`clients.cli.summary` — per-genome figures of an evaluation, as JSON-ready dicts
- :mod:`clients.cli.render` — the stability map drawn in the terminal
- :mod:`clients.cli.evaluate` — ``slipevo evaluate``
"""
