"""Schemathesis hooks of tests/service/test_schema.py (``SCHEMATHESIS_HOOKS``): what a request
needs beyond its JSON Schema, so that every schema-valid request the run generates must be
accepted (the positive-data check expects 2xx or 401, never 422).

- a job to analyse: ``job_id`` in an analysis is the id of the seeded succeeded job
  (``SLIPEVO_SCHEMA_JOB``), as any client would name a job it has;
- one Idempotency-Key per request: a generated key is made the request's own (the body's
  digest), since a key reused for another request is a 422 by design;
- a grid axis whose max is not above its min, with more than one value, gets one value: the one
  rule JSON Schema cannot state (it compares two values);
- an integral number such as ``-81.0`` is sent as ``-81``: JSON Schema's ``integer`` includes
  it, the API's integers do not (issue 23: ``1.0`` is not an integer), and a number field takes
  either;
- an integer past 2**63 − 1 (the seed's bound), which the generator's float comparison takes
  for the bound (9223372036854775999 and 2**63 − 1 are the same double), is sent as the bound.

The work budget, the other refusal of a schema-valid request, is a setting: the test's server
runs with a limit no generated request reaches (and no worker).
"""

from __future__ import annotations

import hashlib
import json
import os
from typing import Any

import schemathesis

import sim

#: The largest integer bound of the schema (a seed's: 2**63 − 1).
INT64 = 2**63 - 1


def _mend(value: Any) -> Any:
    """``value`` (a JSON body) with integral floats as integers and unordered axes of one value."""
    if isinstance(value, float) and value.is_integer():
        value = int(value)
    if isinstance(value, int) and not isinstance(value, bool):
        return max(-INT64 - 1, min(INT64, value))
    if isinstance(value, list):
        return [_mend(item) for item in value]
    if not isinstance(value, dict):
        return value
    mended = {key: _mend(item) for key, item in value.items()}
    for name in ("angles", "stiffness"):
        axis, default = mended.get(name), getattr(sim.Grid(), name)
        if isinstance(axis, dict) and axis.get("count", default.count) != 1:
            low, high = axis.get("min", default.min), axis.get("max", default.max)
            if _numbers(low, high) and not high > low:
                axis["count"] = 1
    return mended


def _numbers(*values: Any) -> bool:
    return all(isinstance(v, int | float) and not isinstance(v, bool) for v in values)


@schemathesis.hook
def map_case(context: schemathesis.HookContext, case: schemathesis.Case) -> schemathesis.Case:
    """A schema-valid case made one the API must accept; other cases stay as generated."""
    if case.meta is None or not case.meta.generation.mode.is_positive:
        return case
    if isinstance(case.body, dict | list):
        case.body = _mend(case.body)
    body = case.body
    if isinstance(body, dict) and isinstance(body.get("job_id"), str):
        body["job_id"] = os.environ["SLIPEVO_SCHEMA_JOB"]
    headers = case.headers or {}
    for name in list(headers):
        if name.lower() == "idempotency-key":
            text = json.dumps(body, sort_keys=True, default=repr)  # no body: NOT_SET
            digest = hashlib.sha256(text.encode()).hexdigest()
            headers[name] = f"{case.operation.path}-{digest}"
    return case
