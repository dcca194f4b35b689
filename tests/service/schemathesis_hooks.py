"""Schemathesis hooks of tests/service/test_schema.py (``SCHEMATHESIS_HOOKS``): what a request
needs beyond its JSON Schema, so that every schema-valid request the run generates must be
accepted (the positive-data check expects 2xx or 401, never 422).

- a job to analyse: ``job_id`` in an analysis is the id of the seeded succeeded job
  (``SLIPEVO_SCHEMA_JOB``), as any client would name a job it has;
- one Idempotency-Key per request: a generated key is made the request's own (the body's
  digest), since a key reused for another request is a 422 by design;
- a grid axis whose max is not above its min (with more than one value) is left out: the one
  rule JSON Schema cannot state (it compares two values).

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


def _axes_ordered(value: Any) -> bool:
    """Whether every grid axis in ``value`` (a JSON body, at any depth) with more than one
    value has its max above its min (a missing min or max is the default grid's)."""
    if isinstance(value, list):
        return all(_axes_ordered(item) for item in value)
    if not isinstance(value, dict):
        return True
    for name in ("angles", "stiffness"):
        axis, default = value.get(name), getattr(sim.Grid(), name)
        if isinstance(axis, dict) and axis.get("count", default.count) != 1:
            low, high = axis.get("min", default.min), axis.get("max", default.max)
            if _numbers(low, high) and not high > low:
                return False
    return all(_axes_ordered(item) for item in value.values())


def _numbers(*values: Any) -> bool:
    return all(isinstance(v, int | float) and not isinstance(v, bool) for v in values)


@schemathesis.hook
def filter_body(context: schemathesis.HookContext, body: Any) -> bool:
    return _axes_ordered(body)


@schemathesis.hook
def map_case(context: schemathesis.HookContext, case: schemathesis.Case) -> schemathesis.Case:
    body = case.body
    if isinstance(body, dict) and isinstance(body.get("job_id"), str):
        body["job_id"] = os.environ["SLIPEVO_SCHEMA_JOB"]
    headers = case.headers or {}
    for name in list(headers):
        if name.lower() == "idempotency-key":
            digest = hashlib.sha256(json.dumps(body, sort_keys=True).encode()).hexdigest()
            headers[name] = f"{case.operation.path}-{digest}"
    return case
