"""The service's settings: one pydantic-settings class, every field a ``SLIPEVO_*`` variable."""

from __future__ import annotations

from pathlib import Path

from pydantic import Field, SecretStr, field_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

from service.choices import MAX_WORKER_CONCURRENCY, WORKER_CONCURRENCY
from worker.run import Workers

DATABASE_FILE = "slipevo.db"
#: The default work budget of one request, lane-steps: SPEC's paper-scale offline evolution
#: (8.0e13, :mod:`worker.budget`) and any of its analyses fit, ten of them (8.0e14) do not;
#: a deployment that means to run more raises SLIPEVO_MAX_LANE_STEPS.
MAX_LANE_STEPS = 1e14
#: The default work budget of one study, lane-steps (its jobs' budgets summed): the paper's
#: whole protocol (15 runs, about 1.2e15) fits eight times over.
MAX_STUDY_LANE_STEPS = 1e16
#: The default most jobs one study may make.
MAX_STUDY_VARIANTS = 1000


class ServiceSettings(BaseSettings):
    """Settings of the API and the job worker (``SLIPEVO_DATABASE_URL`` etc.).

    database_url: SQLAlchemy URL; unset means SQLite in ``data_dir/slipevo.db``. PostgreSQL is
    ``postgresql+psycopg://user@host:port/db``. api_token: the shared admin token (named
    ``api-token``, :mod:`service.auth`); when set — or once a person's token was created in the
    database — every request but the open routes needs ``Authorization: Bearer <token>``; an
    empty or blank token is an error
    (it would lock every client out). lease_seconds: how long a claim lives without a
    heartbeat; heartbeat_seconds: how often the worker renews it (default a third of the
    lease). max_attempts: attempts in a row that fail (the run raised an error) without
    recording a new generation before a job fails; retry_wait_seconds: delay before such a job
    may run again (doubled each time). max_worker_deaths: attempts in a row whose worker died
    (killed, its host gone, its lease expired) without recording a new generation before a job
    fails as a poison job; such an attempt is not a failure and the job runs again at once.
    poll_seconds: how often an idle worker looks for work.
    workers, ray_cpus: where a job worker evaluates (``local`` or ``ray``) and the CPUs of a
    local Ray cluster. max_lane_steps: the work budget's limit (:mod:`worker.budget`; the
    default, :data:`MAX_LANE_STEPS`, is sized to the paper's own work); max_study_lane_steps:
    the limit of a study's jobs' budgets summed (:data:`MAX_STUDY_LANE_STEPS`); each of its jobs
    is within max_lane_steps too. max_study_variants: the most jobs one study may make
    (:data:`MAX_STUDY_VARIANTS`). max_body_bytes: the
    largest request body (413 above it). worker_nice: the CPU priority (``nice``, 0–19) a job
    worker lowers itself to at start, with its kernel threads and a local Ray it starts, so that
    an API on the same machine stays prompt while a job computes (0 leaves it as it is).
    worker_concurrency: how many jobs one job worker process runs at once (1 to
    :data:`MAX_WORKER_CONCURRENCY`), each with its own claim, heartbeat and cancel check, all
    on the process's one Ray connection or its local threads (kernel calls of local jobs take
    turns; one job's Python work runs beside another's kernel call).
    """

    model_config = SettingsConfigDict(env_prefix="SLIPEVO_", extra="ignore")

    database_url: str | None = None
    data_dir: Path = Path("data")
    api_token: SecretStr | None = None
    lease_seconds: float = Field(default=60.0, gt=0)
    heartbeat_seconds: float | None = Field(default=None, gt=0)
    max_attempts: int = Field(default=3, ge=1)
    retry_wait_seconds: float = Field(default=0.0, ge=0)
    max_worker_deaths: int = Field(default=10, ge=1)
    poll_seconds: float = Field(default=1.0, gt=0)
    workers: Workers = Workers.RAY
    ray_cpus: int | None = Field(default=None, ge=1)
    max_lane_steps: float = Field(default=MAX_LANE_STEPS, gt=0)
    max_study_lane_steps: float = Field(default=MAX_STUDY_LANE_STEPS, gt=0)
    max_study_variants: int = Field(default=MAX_STUDY_VARIANTS, ge=1)
    max_body_bytes: int = Field(default=65_536, ge=1024)
    worker_nice: int = Field(default=19, ge=0, le=19)
    worker_concurrency: int = Field(default=WORKER_CONCURRENCY, ge=1, le=MAX_WORKER_CONCURRENCY)

    @field_validator("api_token")
    @classmethod
    def _not_blank(cls, token: SecretStr | None) -> SecretStr | None:
        if token is not None and not token.get_secret_value().strip():
            raise ValueError("an empty or blank token locks every client out: unset it or set one")
        return token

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
