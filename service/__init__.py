"""slipevo.service: the job service — REST API, durable queue and result store, job worker.

Data flows one way: clients → HTTP → :mod:`service.app` (API) → :mod:`service.store` (the only
module that knows SQL) ← :mod:`service.jobworker` → :mod:`worker` → :mod:`sim`.

- :mod:`service.settings` — ``ServiceSettings``, every ``SLIPEVO_*`` environment variable;
- :mod:`service.db` — engines (SQLite pragmas, ``BEGIN IMMEDIATE`` writes) and migrations;
- :mod:`service.models` — the SQLAlchemy tables; :mod:`service.migrations` — Alembic;
- :mod:`service.records` — the frozen records and the status enums the store returns;
- :mod:`service.queue` — the retry strategy; :mod:`service.store` — every query (a package);
- :mod:`service.jobworker` — claims jobs and runs them with :func:`worker.ga.evolve`;
- :mod:`service.app`, :mod:`service.api`, :mod:`service.schemas` — the FastAPI app;
- :mod:`service.cli` — the commands of whoever runs the service (``serve``, ``worker``, ``db``,
  ``token``);
- ``service/dashboard/`` — the web dashboard's files (no Python; :mod:`service.api.dashboard`
  serves them).
"""
