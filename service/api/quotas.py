"""The limits a submission is held to: the service's (``SLIPEVO_MAX_LANE_STEPS``) and the
submitting token's quotas (a ``submit`` token's, set by an admin: ``slipevo token quota``).

- one job's work budget: the smaller of ``SLIPEVO_MAX_LANE_STEPS`` and the token's
  ``max_job_lane_steps`` (422 naming the one that refused it, :func:`job_limit`);
- queued and running jobs: at most the token's ``max_active_jobs`` (429 naming it and the
  numbers), counted by the store in the transaction that inserts the jobs
  (:func:`service.store.tokens.hold_quota`).
"""

from __future__ import annotations

from service.auth import Principal
from service.settings import ServiceSettings
from service.studies import JobLimit


def job_limit(settings: ServiceSettings, principal: Principal) -> JobLimit:
    """The work budget ``principal`` may give one job: its token's quota when that is the
    smaller (the service's limit holds for every token)."""
    own = principal.max_job_lane_steps
    if own is not None and own < settings.max_lane_steps:
        return JobLimit(own, f"the quota max_job_lane_steps of the token {principal.name!r}")
    return JobLimit(settings.max_lane_steps)
