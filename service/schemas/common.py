"""What every schema shares: strict number and text types, page bounds and the error bodies.

Inputs are checked as their JSON Schema says and nothing more lenient: a number field takes a
JSON number but never a boolean or a string; an integer field takes a JSON integer, never a
number with a fraction or an exponent (``150.0``, ``1e-400``, which JSON reads as 0.0); NaN and
±Infinity (which Python's JSON parser lets through) are refused as not finite; a number that
must be > 0 is at least :data:`sim.settings.SMALLEST` (no subnormal); text is one line of
Unicode without NUL or other control characters (PostgreSQL cannot store NUL; a lone surrogate
is not Unicode).

Error bodies: ``ErrorPublic`` (``{"detail": "…"}``) for 400, 401, 403, 404, 405, 409, 413, 415
and 429;
``ValidationErrorPublic`` (``{"detail": [{type, loc, msg, ctx?}, …]}``) for every 422.
"""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import BaseModel, ConfigDict, Field, StrictFloat, StrictInt

#: Every schema's validator and serializer are built when the model is first used, not when its
#: module is imported: the client imports every schema and uses a few (the API builds those of
#: its routes when it starts).
DEFERRED = ConfigDict(defer_build=True)
#: Request models: unknown fields and non-finite numbers are refused.
STRICT = ConfigDict(**DEFERRED, extra="forbid", allow_inf_nan=False)
#: A route's body (``JobCreate``, ``AnalysisCreate``, ``StudyCreate``): as strict, but built
#: when it is declared. FastAPI builds a body's validator when its route is registered, under
#: the alias it gives the body parameter (the parameter's name), and expects the build then;
#: deferred, it would happen later, where pydantic warns that the alias has no effect.
BODY = ConfigDict(**{**STRICT, "defer_build": False})
#: The largest page offset (every backend's 32-bit integer; far beyond any real listing).
MAX_OFFSET = 2**31 - 1
#: One line of text: no C0 control character (NUL included) and no DEL.
LINE_PATTERN = r"^[^\x00-\x1f\x7f]*$"
#: An idempotency key: 1 to 200 visible ASCII characters.
KEY_PATTERN = r"^[!-~]{1,200}$"


def json_number(value: Any) -> Any:
    """Refuse what JSON Schema's ``integer`` refuses but pydantic's lax int would convert."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ValueError("Input should be a valid integer")
    return value


#: An integer field: a JSON integer, never 150.0, 1e-400, true or "1".
Int = StrictInt
#: A number field: a JSON number, never true or "1" (finite, by :data:`STRICT`).
Float = StrictFloat
#: A one-line name or label.
Line = Annotated[str, Field(pattern=LINE_PATTERN)]
#: What a job, an analysis or a study says of who submitted it (``jobs.submitted_by``,
#: ``studies.submitted_by``); null by default, as a service from before tokens answers.
SubmittedBy = Annotated[
    str | None,
    Field(
        description="the name of the token that submitted it (`slipevo token create NAME`; "
        "the shared SLIPEVO_API_TOKEN is `api-token`); null: submitted before per-person "
        "tokens, or to an open service (no token at all)"
    ),
]


class PublicModel(BaseModel):
    """A response model (built when first used, :data:`DEFERRED`)."""

    model_config = DEFERRED


class ErrorPublic(PublicModel):
    """An error with one message."""

    detail: str


class FieldErrorPublic(PublicModel):
    """One reason a request was refused: where (``loc``, e.g. ``["body", "scenario", "dt"]``),
    what (``type``), why (``msg``); ``ctx`` holds figures some errors name (e.g. the work
    budget's estimate and limit)."""

    type: str
    loc: list[str | int]
    msg: str
    ctx: dict[str, Any] | None = None


class ValidationErrorPublic(PublicModel):
    """A request refused as invalid (HTTP 422): every reason found (at most a few dozen)."""

    detail: list[FieldErrorPublic]


_DESCRIPTIONS = {
    400: "The request could not be read",
    401: "A valid bearer token is required: none, an unknown or a revoked one was given "
    "(SLIPEVO_API_TOKEN is set, or a token was created)",
    403: "The token's role does not allow this (the detail names the role needed), or the job "
    "or study is someone else's",
    404: "No such resource",
    409: "The resource's state does not allow this",
    413: "The request body is larger than SLIPEVO_MAX_BODY_BYTES",
    415: "The request body is not application/json (charset utf-8)",
    422: "The request is invalid: every field and reason",
    429: "The token's quota of queued and running jobs is used up (the detail names it)",
}


#: OpenAPI ``responses`` of a route: status → description, model, headers, content.
Responses = dict[int | str, dict[str, Any]]


def responses(*codes: int) -> Responses:
    """The OpenAPI ``responses`` of the error statuses ``codes``, with their body models."""
    return {
        code: {
            "model": ValidationErrorPublic if code == 422 else ErrorPublic,
            "description": _DESCRIPTIONS[code],
        }
        for code in codes
    }
