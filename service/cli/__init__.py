"""The service's own processes, run by whoever runs the service (``slipevo`` registers them,
:mod:`clients.cli.main`): ``serve`` and its supervisor, the job ``worker``, ``token`` and ``db``
administration on the service's database; with the one-line errors every ``slipevo`` command
reports (:mod:`service.cli.errors`)."""
