"""The protocol's work as job-service requests: a GA run as a ``POST /v1/jobs`` body, the GA runs
together as one ``POST /v1/studies`` body, an analysis as a ``POST /v1/analyses`` body.

Each conversion is checked against the service's own schema: the request, validated as the
service validates it, must give back exactly the settings (or spec) it was made from, else
``ValueError``. So a run or an analysis on the service is the one the local reproduction makes.

The study (:func:`study_request`) is derived from the runs' settings, whatever they are: its
``base`` is the first run's request; its ``vary`` the paths in which the runs' requests differ,
as a list of factorials (a union, in order; a single factorial is sent as the object itself):
each stretch of consecutive runs that differ in the same paths and are their full factorial (in
the service's order, the first key slowest) is one object; a stretch that is not is one object
per run. For the paper's protocol that is two: mode × criterion × seed on flat ground, then the
terrain-set runs (online, success_rate, the terrain set, each seed).
"""

from __future__ import annotations

import hashlib
import itertools
import json
from collections.abc import Sequence
from typing import Any

from service.schemas.analyses import AnalysisCreate
from service.schemas.jobs import JobCreate
from worker.analyses import AnalysisSpec
from worker.settings import EvolutionSettings

#: The fields a job request must give (the rest default to SPEC's).
REQUIRED = ("mode", "criterion", "generations")
Flat = dict[str, Any]  # dotted path -> a leaf value (a list stays one value)


def job_request(settings: EvolutionSettings) -> dict[str, Any]:
    """The ``POST /v1/jobs`` body of ``settings``: every field but those at their defaults."""
    data = settings.to_dict()
    scenario = data["scenario"]
    if not scenario.pop("shortcut", True):
        raise ValueError("a job service always takes the periodic-gait shortcut")
    if scenario.get("step_heights") is not None:  # a terrain set: step_height is not its field
        scenario.pop("step_height", None)
    defaults = _flatten(JobCreate.model_validate({k: data[k] for k in REQUIRED}).model_dump(
        mode="json", exclude={"priority", "name"}
    ))  # fmt: skip
    given = {p: v for p, v in _flatten(data).items() if p in REQUIRED or defaults.get(p) != v}
    request = _unflatten(given)
    if JobCreate.model_validate(request).to_settings() != settings:
        raise ValueError(f"the job service cannot express the settings {data}")
    return request


def study_request(name: str, runs: Sequence[EvolutionSettings]) -> dict[str, Any]:
    """The ``POST /v1/studies`` body whose variants, in order, are ``runs`` (see the module)."""
    if not runs:
        raise ValueError("a study has at least one run")
    requests = [_flatten(job_request(settings)) for settings in runs]
    paths = list(dict.fromkeys(p for request in requests for p in request))
    varied = [p for p in paths if len({_key(r.get(p, _MISSING)) for r in requests}) > 1]
    base = requests[0]
    variants = []
    for request in requests:
        if any(p in base and p not in request for p in varied):
            raise ValueError(f"a study cannot unset a field of its base: {request}")
        variants.append({p: request[p] for p in varied if p in request})
    vary = [factorial for group in _stretches(variants) for factorial in _factorials(group)]
    study = {"name": name, "base": _unflatten(base), "vary": vary[0] if len(vary) == 1 else vary}
    if expand(study) != [job_request(settings) for settings in runs]:  # the module's promise
        raise ValueError("the study's variants are not the runs")
    return study


def expand(study: dict[str, Any]) -> list[dict[str, Any]]:
    """The job requests of a study body made by :func:`study_request` (its union of
    factorials over its base, in the service's order), each with its defaults left out."""
    base = _flatten(study["base"])
    vary = study["vary"]
    out = []
    for factorial in [vary] if isinstance(vary, dict) else vary:
        for values in itertools.product(*factorial.values()):
            request = _unflatten({**base, **dict(zip(factorial, values, strict=True))})
            out.append(job_request(JobCreate.model_validate(request).to_settings()))
    return out


def analysis_request(spec: AnalysisSpec) -> dict[str, Any]:
    """The ``POST /v1/analyses`` body of ``spec``."""
    data = spec.to_dict()
    if data.get("genome") is None:
        data.pop("genome", None)
        data.pop("adapt", None)
        data["non_adapting"] = True
    for option in ("step_heights", "starts"):  # the options of other kinds are empty
        if not data.get(option):
            data.pop(option, None)
    scenario = data["scenario"]
    if not scenario.pop("shortcut", True):
        raise ValueError("a job service always takes the periodic-gait shortcut")
    if scenario.get("step_heights") is None:
        scenario.pop("step_heights", None)
    if AnalysisCreate.model_validate(data).to_spec() != spec:
        raise ValueError(f"the job service cannot express the analysis {data}")
    return data


def fingerprint(request: dict[str, Any]) -> str:
    """A hex digest of a request's canonical JSON: equal requests, equal fingerprints."""
    text = json.dumps(request, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


_MISSING = object()


def _key(value: Any) -> str:
    return "<missing>" if value is _MISSING else json.dumps(value, sort_keys=True)


def _stretches(variants: list[Flat]) -> list[list[Flat]]:
    """Consecutive variants that set the same paths."""

    def paths(variant: Flat) -> tuple[str, ...]:
        return tuple(variant)

    return [list(group) for _, group in itertools.groupby(variants, key=paths)]


def _factorials(group: list[Flat]) -> list[dict[str, list[Any]]]:
    """``group`` as one factorial (its paths slowest first: the fewest changes along it) or,
    when it is not one, one object per variant."""
    changes = {p: sum(a[p] != b[p] for a, b in itertools.pairwise(group)) for p in group[0]}
    paths = sorted(group[0], key=lambda p: changes[p])  # stable: ties in the request's order
    values = {p: list({_key(v[p]): v[p] for v in group}.values()) for p in paths}
    product = [
        dict(zip(paths, combo, strict=True)) for combo in itertools.product(*values.values())
    ]
    if [_keyed(v) for v in product] == [_keyed(v) for v in group]:
        return [values]
    return [{p: [v[p]] for p in v} for v in group]


def _keyed(variant: Flat) -> list[tuple[str, str]]:
    return sorted((p, _key(v)) for p, v in variant.items())


def _flatten(data: dict[str, Any], prefix: str = "") -> Flat:
    """``{"grid": {"angles": {"count": 4}}}`` -> ``{"grid.angles.count": 4}``."""
    out: Flat = {}
    for key, value in data.items():
        if isinstance(value, dict):
            out.update(_flatten(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


def _unflatten(flat: Flat) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for path, value in flat.items():
        *parents, leaf = path.split(".")
        node = out
        for part in parents:
            node = node.setdefault(part, {})
        node[leaf] = value
    return out
