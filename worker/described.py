"""One figure across a group's runs (:class:`Described`), declared apart from the statistics of
:mod:`worker.replicates` (which import NumPy) so that the API's schemas serve it as it is
without loading NumPy."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict


class Described(BaseModel):
    """One figure across a group's runs: null for a group with no finished run; ``sd`` (the
    sample standard deviation, ddof = 1) null for fewer than two."""

    # (Served as it is in a study's summary, service.schemas.summaries: its docstring is the
    # OpenAPI document's description; a sample is the figure of a group's runs, see the module.)
    model_config = ConfigDict(frozen=True)

    mean: float | None
    sd: float | None
    median: float | None
    min: float | None
    max: float | None
