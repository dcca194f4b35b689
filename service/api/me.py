"""``GET /v1/me``: who the request's bearer token is, with its role and quotas."""

from __future__ import annotations

from fastapi import APIRouter

from service.api.deps import PrincipalDep
from service.schemas.me import MePublic

router = APIRouter(tags=["me"])


@router.get("/me", response_model=MePublic)
async def get_me(principal: PrincipalDep) -> MePublic:
    """The token's name, role and quotas (on an open service: no name, the admin role)."""
    return MePublic.model_validate(principal, from_attributes=True)
