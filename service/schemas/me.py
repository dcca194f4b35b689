"""``GET /v1/me``: who the request's token is (the dashboard shows its role)."""

from __future__ import annotations

from service.choices import Role
from service.schemas.common import PublicModel


class MePublic(PublicModel):
    """The token's name (null: an open service, whose every user is an anonymous admin), its
    role and its quotas: the most queued and running jobs it may hold and the largest work
    budget of one of its jobs, lane-steps (null: none of its own; the service's
    ``SLIPEVO_MAX_LANE_STEPS`` applies to every job)."""

    name: str | None
    role: Role
    max_active_jobs: int | None
    max_job_lane_steps: float | None
