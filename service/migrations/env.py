"""Alembic environment: runs on the connection :func:`service.db.migrate` passes in.

Offline SQL generation and ``alembic.ini`` are not used: migrations always run programmatically
at start (``alembic upgrade head``), inside the caller's transaction.
"""

from alembic import context

from service.models import Base

connection = context.config.attributes.get("connection")
if connection is None:
    raise RuntimeError("run migrations through service.db.migrate(engine)")
context.configure(
    connection=connection,
    target_metadata=Base.metadata,
    transactional_ddl=True,
    render_as_batch=connection.dialect.name == "sqlite",
)
with context.begin_transaction():
    context.run_migrations()
