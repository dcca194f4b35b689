"""The service's settings: one pydantic-settings class, every field a ``SLIPEVO_*`` variable."""

from __future__ import annotations

from pathlib import Path

from pydantic import Field, SecretStr
from pydantic_settings import BaseSettings, SettingsConfigDict

from worker.run import Workers

DATABASE_FILE = "slipevo.db"


class ServiceSettings(BaseSettings):
    """Settings of the API and the job worker (``SLIPEVO_DATABASE_URL`` etc.).

    database_url: SQLAlchemy URL; unset means SQLite in ``data_dir/slipevo.db``. PostgreSQL is
    ``postgresql+psycopg://user@host:port/db``. api_token: when set, every request but
    ``/healthz`` needs ``Authorization: Bearer <token>``. lease_seconds: how long a claim lives
    without a heartbeat; heartbeat_seconds: how often the worker renews it (default a third of
    the lease). max_attempts: failed attempts (error or lost lease) before a job fails;
    retry_wait_seconds: delay before a failed job may run again (doubled each time).
    poll_seconds: how often an idle worker looks for work. workers, ray_cpus: where a job
    worker evaluates (``local`` or ``ray``) and the CPUs of a local Ray cluster.
    """

    model_config = SettingsConfigDict(env_prefix="SLIPEVO_", extra="ignore")

    database_url: str | None = None
    data_dir: Path = Path("data")
    api_token: SecretStr | None = None
    lease_seconds: float = Field(default=60.0, gt=0)
    heartbeat_seconds: float | None = Field(default=None, gt=0)
    max_attempts: int = Field(default=3, ge=1)
    retry_wait_seconds: float = Field(default=0.0, ge=0)
    poll_seconds: float = Field(default=1.0, gt=0)
    workers: Workers = Workers.RAY
    ray_cpus: int | None = Field(default=None, ge=1)

    @property
    def url(self) -> str:
        """The database URL in force (the SQLite default under ``data_dir`` when unset)."""
        if self.database_url:
            return self.database_url
        return f"sqlite:///{(self.data_dir / DATABASE_FILE).resolve()}"

    @property
    def heartbeat_interval(self) -> float:
        """Seconds between two heartbeats of a running job."""
        if self.heartbeat_seconds is not None:
            return self.heartbeat_seconds
        return self.lease_seconds / 3
