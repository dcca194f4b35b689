"""Alembic environment: runs on the connection :func:`service.db.upgrade` passes in.

Offline SQL generation and ``alembic.ini`` are not used: migrations run programmatically, on
request (``slipevo db upgrade``), inside the caller's transaction.
"""

from alembic import context

from service.models import Base

connection = context.config.attributes.get("connection")
if connection is None:
    raise RuntimeError("run migrations through service.db.upgrade(engine)")
context.configure(
    connection=connection,
    target_metadata=Base.metadata,
    transactional_ddl=True,
    render_as_batch=connection.dialect.name == "sqlite",
)
with context.begin_transaction():
    context.run_migrations()
