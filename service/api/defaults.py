"""``GET /v1/defaults``: a job request's defaults and bounds (the dashboard's form uses them)."""

from __future__ import annotations

from fastapi import APIRouter

from service.schemas.defaults import DefaultsPublic, job_defaults

router = APIRouter(tags=["defaults"])


@router.get("/defaults", response_model=DefaultsPublic)
def get_defaults() -> DefaultsPublic:
    """The defaults of a job request (``job``) and the bounds of every number field."""
    return job_defaults()
