"""Alembic migrations of the service's tables (run by :func:`service.db.upgrade`)."""
