"""Running one evolution or analysis: the evaluator (and, for analyses, the lane runner) of a
``workers`` choice, and the best rule set's record.

Used by ``slipevo evolve`` and ``slipevo reproduce`` (which checkpoint to files through
:func:`worker.state.save_checkpoint` from the ``on_generation`` callback of
:func:`worker.ga.evolve`), by ``slipevo analyze``, by the service's job worker
(:mod:`service.jobworker`, which stores each generation and checkpoint in the database
instead) and by the API's best rule set (``GET /v1/jobs/{id}/best``).
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from enum import StrEnum
from typing import TYPE_CHECKING

from sim import genome as gn

if TYPE_CHECKING:  # imported by the functions that use them: Workers is an option's type
    from worker.evaluators import Evaluator
    from worker.results import BestRuleSet
    from worker.runners import Check, LaneRunner
    from worker.settings import EvolutionSettings
    from worker.state import GAState


class Workers(StrEnum):
    """Where the lanes are evaluated."""

    LOCAL = "local"  # in this process
    RAY = "ray"  # on the Ray cluster of RAY_ADDRESS, or a local one started for the run


@contextmanager
def evaluator_for(
    settings: EvolutionSettings,
    workers: Workers | str,
    *,
    ray_cpus: int | None = None,
    check: Check | None = None,
) -> Iterator[Evaluator]:
    """A caching evaluator for ``settings`` on ``workers``; a Ray cluster it started is stopped
    on exit. ``ray_cpus`` sizes a local Ray cluster (ignored when connecting to one); ``check``
    is called between kernel calls (:mod:`worker.runners`: it raises to stop the run)."""
    from worker.evaluators import CachingEvaluator, LocalEvaluator, RayEvaluator

    problem, grid = settings.problem(), settings.grid
    if Workers(workers) == Workers.LOCAL:
        yield CachingEvaluator(LocalEvaluator(problem, grid, check))
        return
    with RayEvaluator(problem, grid, num_cpus=ray_cpus, check=check) as ray_evaluator:
        yield CachingEvaluator(ray_evaluator)


@contextmanager
def runner_for(
    workers: Workers | str, *, ray_cpus: int | None = None, check: Check | None = None
) -> Iterator[LaneRunner]:
    """A lane runner on ``workers`` (for analyses); a Ray cluster it started is stopped on exit.
    ``check`` is called between kernel calls (it raises to stop the run)."""
    from worker.runners import LocalRunner, RayRunner

    if Workers(workers) == Workers.LOCAL:
        yield LocalRunner(check)
        return
    with RayRunner(num_cpus=ray_cpus, check=check) as runner:
        yield runner


def best_record(settings: EvolutionSettings, state: GAState) -> BestRuleSet:
    """The best rule set of a run: genes, rendering, figures (also per terrain), settings."""
    from worker.results import BestRuleSet, single_terrain

    if state.best is None:
        raise ValueError("the run has not evaluated any generation yet")
    best = state.best
    return BestRuleSet(
        genome=best.genome.tolist(),
        rendering=gn.render(best.genome),
        success_rate=best.success_rate,
        mean_recovery=best.mean_recovery,
        recovery_unit=settings.mode.recovery_unit,
        generation=best.generation,
        generations_evaluated=state.generation,
        settings=settings.to_dict(),
        terrains=list(best.terrains)
        if best.terrains is not None
        else single_terrain(settings.scenario, best.success_rate, best.mean_recovery),
    )
