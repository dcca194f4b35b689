"""A study's jobs from its request (:func:`expand`), and its ETA from its jobs
(:func:`eta_seconds`; its state is :meth:`service.records.StudyStatus.of`).

Expansion: the full factorial of ``vary`` in the request's key order, the first key slowest,
then the replicate axis of ``replicates`` (``seed`` from the base's, one up per replicate) as
the fastest; a ``vary`` that is a list of such objects is the union of their factorials, one
after the other in the list's order (``replicates`` the last axis of each, a variant's values the
paths of its own object); variant indices 0-based in that order (see
:mod:`service.schemas.studies`). Each
variant is the base as submitted (fields it left unset stay unset) with each varied path set,
validated as ``POST /v1/jobs`` validates a job request and its work budget checked against the
job limit; the jobs' budgets summed against the study limit. What is refused is said as
:class:`Refusal` items (the API's 422 ``detail``), at most :data:`MAX_REFUSALS` of them:

- a path that names no field of a job request that holds a value (``grid`` is refused,
  ``grid.angles.count`` taken), ``name`` (a study names its jobs), ``replicates`` with
  ``seed`` in ``vary``, a ``replicate_over`` that is not varied (but ``seed``, the default:
  then each group is one run), a base with a ``name``: ``loc`` ``["body", "vary", PATH]``
  (or the field's);
- more variants than ``SLIPEVO_MAX_STUDY_VARIANTS``: ``["body", "vary"]``, before any variant
  is built;
- a variant the job request refuses: ``["body", "vary", INDEX, *the field's location in the
  job request]``, the message ``variant INDEX (PATH=VALUE, …): FIELD: REASON``, ``ctx``
  ``{"variant": INDEX}``;
- a variant whose job request an earlier variant of the union already makes:
  ``["body", "vary", INDEX]``, ``ctx`` ``{"variant": INDEX, "duplicates": EARLIER}``;
- a study whose budget exceeds ``SLIPEVO_MAX_STUDY_LANE_STEPS``: ``["body"]``, ``ctx`` with
  both figures, as the job limit's 422.
"""

from __future__ import annotations

import itertools
import json
import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from functools import cache
from typing import Any, NamedTuple

from pydantic import BaseModel, ValidationError

from service.records import StudyTotals
from service.schemas.jobs import JobCreate
from service.schemas.studies import SEED, StudyCreate
from service.store import KINDS
from worker.budget import Budget
from worker.settings import EvolutionSettings

#: At most this many reasons in one refusal (the API's limit of a 422).
MAX_REFUSALS = 20
#: A variant's values are named in a message up to this many characters.
MAX_VALUES_TEXT = 120
#: The largest study budget stored (``studies.lane_steps``, a 64-bit integer), whatever the
#: setting says.
MAX_STORED_LANE_STEPS = 2**63 - 1
#: What sets one job's work budget limit unless a token's quota is smaller.
JOB_LIMIT_SETTING = "SLIPEVO_MAX_LANE_STEPS"
#: Job request fields a study cannot vary.
FIXED = frozenset({"name"})


class Refusal(NamedTuple):
    """One reason a study request is refused: where, why, what kind, figures."""

    loc: tuple[str | int, ...]
    msg: str
    type: str = "value_error"
    ctx: dict[str, Any] | None = None


class StudyRefusedError(ValueError):
    """A study request that cannot run: its :class:`Refusal` items."""

    def __init__(self, refusals: Sequence[Refusal]) -> None:
        super().__init__("; ".join(r.msg for r in refusals))
        self.refusals = tuple(refusals)


@dataclass(frozen=True)
class Variant:
    """One job of a study: its index, values (path → value, every varied path), validated
    request, settings and work budget."""

    index: int
    values: dict[str, Any]
    request: JobCreate
    settings: EvolutionSettings
    budget: Budget


@dataclass(frozen=True)
class JobLimit:
    """The largest work budget of one job, lane-steps, and what sets it (named in a 422): the
    setting, or a token's quota (:func:`service.api.quotas.job_limit`)."""

    lane_steps: float
    source: str = JOB_LIMIT_SETTING


@dataclass(frozen=True)
class Limits:
    """What a study may ask for: variants, one job's lane-steps and all its jobs'."""

    max_variants: int
    job: JobLimit
    max_study_lane_steps: float


@cache
def variable_paths() -> frozenset[str]:
    """The dotted path of every field of a job request that holds a value (the fields of its
    nested models, not the models themselves) but :data:`FIXED`."""
    found: set[str] = set()

    def walk(model: type[BaseModel], prefix: str) -> None:
        for name, info in model.model_fields.items():
            kind = info.annotation
            if isinstance(kind, type) and issubclass(kind, BaseModel):
                walk(kind, prefix + name + ".")
            else:
                found.add(prefix + name)

    walk(JobCreate, "")
    return frozenset(found - FIXED)


def axes(study: StudyCreate, factorial: dict[str, list[Any]]) -> list[tuple[str, list[Any]]]:
    """A factorial's axes in order, slowest first: its own, then the replicate axis."""
    found = list(factorial.items())
    if study.replicates is not None:
        first = study.base.to_settings().seed
        found.append((SEED, [first + r for r in range(study.replicates)]))
    return found


def variant_count(study: StudyCreate) -> int:
    """How many jobs the study makes (each factorial's product of its axes' lengths, summed)."""
    return sum(
        math.prod(len(values) for _, values in axes(study, factorial))
        for factorial in study.factorials()
    )


def check_request(study: StudyCreate) -> list[Refusal]:
    """What is wrong with the request as a whole (before any variant is built)."""
    refusals: list[Refusal] = []
    known = variable_paths()
    factorials = study.factorials()
    for path in dict.fromkeys(path for factorial in factorials for path in factorial):
        if path in FIXED:
            refusals.append(
                Refusal(("body", "vary", path), f"{path} cannot vary: a study names its jobs")
            )
        elif path not in known:
            refusals.append(
                Refusal(
                    ("body", "vary", path),
                    f"unknown path {path!r}: vary takes dotted field paths of a job request "
                    "(seed, body.mass, scenario.step_heights, grid.angles.count, …)",
                )
            )
    if study.replicates is not None and any(SEED in factorial for factorial in factorials):
        refusals.append(
            Refusal(
                ("body", "replicates"),
                "replicates varies seed: give seed in vary or replicates, not both",
            )
        )
    if study.replicate_over != SEED and any(study.replicate_over not in f for f in factorials):
        refusals.append(
            Refusal(
                ("body", "replicate_over"),
                f"replicate_over names {study.replicate_over!r}, which vary does not vary"
                + ("" if isinstance(study.vary, dict) else " in each of its objects"),
            )
        )
    if study.replicates is not None and study.replicate_over != SEED:
        refusals.append(
            Refusal(
                ("body", "replicate_over"),
                "replicates varies seed, so replicate_over must be seed",
            )
        )
    if study.base.name is not None:
        refusals.append(
            Refusal(
                ("body", "base", "name"),
                "a study's jobs are named after the study ('NAME #INDEX'): leave name out",
            )
        )
    return refusals


def expand(study: StudyCreate, limits: Limits) -> list[Variant]:
    """The study's variants in order, each validated and within the job limit, their budgets
    summed within the study limit; :class:`StudyRefusedError` otherwise (see the module)."""
    refusals = check_request(study)
    if refusals:
        raise StudyRefusedError(refusals)
    count = variant_count(study)
    if count > limits.max_variants:
        raise StudyRefusedError(
            [
                Refusal(
                    ("body", "vary"),
                    f"this study has {count:,} variants; the limit is {limits.max_variants:,} "
                    "(SLIPEVO_MAX_STUDY_VARIANTS): fewer values or replicates",
                    ctx={"variants": count, "limit": limits.max_variants},
                )
            ]
        )
    variants: list[Variant] = []
    for index, values in enumerate(combinations(study)):
        try:
            variants.append(variant(study, index, values, limits))
        except StudyRefusedError as refused:
            refusals.extend(refused.refusals)
            if len(refusals) >= MAX_REFUSALS:
                break
    refusals.extend(_duplicates(variants))
    if refusals:
        raise StudyRefusedError(refusals[:MAX_REFUSALS])
    total = sum(v.budget.lane_steps for v in variants)
    if total > min(limits.max_study_lane_steps, MAX_STORED_LANE_STEPS):
        largest = max(v.budget.lane_steps for v in variants)
        raise StudyRefusedError(
            [
                Refusal(
                    ("body",),
                    f"this study needs up to {total:.3g} lane-steps in all ({len(variants):,} "
                    f"jobs, the largest {largest:.3g}); the limit is "
                    f"{limits.max_study_lane_steps:.3g} (SLIPEVO_MAX_STUDY_LANE_STEPS): fewer "
                    "variants or replicates, or smaller jobs",
                    ctx={"lane_steps": total, "limit": limits.max_study_lane_steps},
                )
            ]
        )
    return variants


def combinations(study: StudyCreate) -> Iterator[dict[str, Any]]:
    """Every variant's values (path → value), in the study's order: factorial after factorial,
    in each the first axis slowest."""
    for factorial in study.factorials():
        names = [path for path, _ in axes(study, factorial)]
        for values in itertools.product(*(values for _, values in axes(study, factorial))):
            yield dict(zip(names, values, strict=True))


def _duplicates(variants: Sequence[Variant]) -> list[Refusal]:
    """A refusal for each variant whose request an earlier one already makes (the union of
    a list of factorials may repeat one)."""
    first: dict[str, int] = {}
    refusals = []
    for v in variants:
        request = json.dumps(v.request.model_dump(mode="json"), sort_keys=True)
        if request in first:
            label = f"variant {v.index} ({values_text(v.values)})"
            refusals.append(
                Refusal(
                    ("body", "vary", v.index),
                    f"{label}: the same job request as variant {first[request]}: a study runs "
                    "each request once",
                    ctx={"variant": v.index, "duplicates": first[request]},
                )
            )
        else:
            first[request] = v.index
    return refusals


def variant(study: StudyCreate, index: int, values: dict[str, Any], limits: Limits) -> Variant:
    """The variant ``index`` with ``values``, validated (:class:`StudyRefusedError` naming it)."""
    data = study.base.model_dump(mode="json", exclude_unset=True)
    for path, value in values.items():
        place(data, path, value)
    label = f"variant {index} ({values_text(values)})"
    try:
        request = JobCreate.model_validate(data)
        settings = request.to_settings()
    except ValidationError as exc:
        raise StudyRefusedError(
            [_refusal(index, label, error) for error in exc.errors()[:MAX_REFUSALS]]
        ) from None
    budget = KINDS.of(settings).budget(settings)
    max_lane_steps = limits.job.lane_steps
    if budget.lane_steps > max_lane_steps:
        raise StudyRefusedError(
            [
                Refusal(
                    ("body", "vary", index),
                    f"{label}: this needs up to {budget.lane_steps:.3g} lane-steps "
                    f"({budget.lanes:,} lanes × {budget.steps_per_lane:,} RK4 steps each); the "
                    f"limit is {max_lane_steps:.3g} ({limits.job.source}): fewer "
                    "generations, genomes or starts, a shorter t_max or a larger dt",
                    ctx={
                        "variant": index,
                        "lane_steps": budget.lane_steps,
                        "limit": max_lane_steps,
                    },
                )
            ]
        )
    return Variant(index, values, request, settings, budget)


def place(data: dict[str, Any], path: str, value: Any) -> None:
    """Set the dotted ``path`` of the request ``data`` to ``value`` (making the objects on the
    way that the base left out)."""
    *parents, last = path.split(".")
    for name in parents:
        inner = data.get(name)
        if not isinstance(inner, dict):
            inner = data[name] = {}
        data = inner
    data[last] = value


def values_text(values: dict[str, Any]) -> str:
    """``path=value, …`` (JSON values; strings as they are), at most :data:`MAX_VALUES_TEXT`
    characters."""
    text = ", ".join(f"{path}={_value_text(value)}" for path, value in values.items())
    return text if len(text) <= MAX_VALUES_TEXT else text[: MAX_VALUES_TEXT - 1] + "…"


def _value_text(value: Any) -> str:
    if isinstance(value, str):
        return value
    try:
        return json.dumps(value, separators=(",", ":"))
    except (TypeError, ValueError):
        return repr(value)


def _refusal(index: int, label: str, error: Any) -> Refusal:
    """A pydantic error of the variant ``index``'s job request as a :class:`Refusal`."""
    loc = tuple(error.get("loc", ()))
    field = ".".join(str(part) for part in loc) or "request"
    message = str(error.get("msg", "invalid")).removeprefix("Value error, ")
    return Refusal(
        ("body", "vary", index, *loc),
        f"{label}: {field}: {message}",
        str(error.get("type", "value_error")),
        {"variant": index},
    )


def eta_seconds(totals: StudyTotals) -> float | None:
    """Seconds until the study's unfinished jobs are done at the pace so far: their
    generations left × (wall time from the first start to the latest change of a job) ÷
    generations done in all. None before any generation is done; 0 once every job finished."""
    if totals.status.finished:
        return 0.0
    if totals.generations_done == 0 or totals.started_at is None:
        return None
    elapsed = (totals.updated_at - totals.started_at).total_seconds()
    return max(elapsed, 0.0) / totals.generations_done * totals.generations_left
