"""The complete state of a genetic-algorithm run between two generations, and its JSON form.

A state is everything :func:`worker.ga.step` needs: a run checkpointed after any generation and
resumed from its JSON gives results identical to an uninterrupted run.

JSON document (``GAState.to_json``; every float is written with Python's shortest round-trip
``repr``, so it reads back bit-exactly; NaN and infinities are refused)::

    {
      "format": "slipevo.ga-state/1",
      "generation": 3,                        # populations evaluated so far
      "population": [[10 floats], ...],       # generation 3, not evaluated yet
      "evaluated": [[10 floats], ...] | null, # generation 2, the last one evaluated
      "fitness": {"success_rate": [...], "mean_recovery": [...],          # of "evaluated"
                  "terrain_success_rate": [[T floats], ...],              # terrain sets only
                  "terrain_mean_recovery": [[T floats], ...]} | null,
      "best": {"genome": [10 floats], "success_rate": 12.5, "mean_recovery": 87.0,
               "generation": 1,
               "terrains": [{"step_height": -0.5, "success_rate": ...,
                             "mean_recovery": ...}, ...]} | null,  # best of all evaluated
      "history": [{"generation": 0, "best_genome": [...], "best_success_rate": ...,
                   "best_mean_recovery": ..., "mean_success_rate": ...,
                   "median_success_rate": ..., "mean_mean_recovery": ...,
                   "median_mean_recovery": ..., "terrains": [...]}, ...], # one per generation
      "rng": {"bit_generator": "PCG64", "state": "0x…", "inc": "0x…",
              "has_uint32": 0, "uinteger": 0} # the generator after breeding "population"
    }

The 128-bit PCG64 words are hex strings so that JSON readers with 53-bit numbers keep them.

Per-terrain figures (``terrains``: one entry per step height of the scenario's ``terrains``, one
for a single terrain) are written by every run since terrain sets; a document from before has
none (its run had one terrain, whose figures are the run's: :func:`worker.results.single_terrain`)
and re-dumps as it was. The fitness's per-terrain arrays are written only for a terrain set
(for one terrain they are the fitness itself).
"""

from __future__ import annotations

import copy
import json
import os
import tempfile
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, cast

import numpy as np

from worker.fitness import Fitness
from worker.operators import N_GENES
from worker.results import GenerationStats, TerrainFigures
from worker.settings import EvolutionSettings

FORMAT = "slipevo.ga-state/1"
CHECKPOINT_FORMAT = "slipevo.ga-checkpoint/1"


@dataclass(frozen=True)
class Best:
    """A genome, shape (10,), its fitness figures and the generation that first evaluated it;
    terrains: its figures per terrain (None in a state from before terrain sets)."""

    genome: np.ndarray
    success_rate: float
    mean_recovery: float
    generation: int
    terrains: tuple[TerrainFigures, ...] | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "genome", _frozen(self.genome, (N_GENES,)))
        object.__setattr__(self, "success_rate", float(self.success_rate))
        object.__setattr__(self, "mean_recovery", float(self.mean_recovery))
        if self.terrains is not None:
            object.__setattr__(self, "terrains", tuple(self.terrains))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Best):
            return NotImplemented
        return np.array_equal(self.genome, other.genome) and (
            self.success_rate,
            self.mean_recovery,
            self.generation,
            self.terrains,
        ) == (other.success_rate, other.mean_recovery, other.generation, other.terrains)

    __hash__ = None  # type: ignore[assignment]

    def to_dict(self) -> dict[str, Any]:
        data: dict[str, Any] = {
            "genome": self.genome.tolist(),
            "success_rate": self.success_rate,
            "mean_recovery": self.mean_recovery,
            "generation": self.generation,
        }
        if self.terrains is not None:
            data["terrains"] = [t.model_dump(mode="json") for t in self.terrains]
        return data

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Best:
        terrains = data.get("terrains")
        return cls(
            genome=np.array(data["genome"], dtype=float),
            success_rate=data["success_rate"],
            mean_recovery=data["mean_recovery"],
            generation=int(data["generation"]),
            terrains=None
            if terrains is None
            else tuple(TerrainFigures.model_validate(t) for t in terrains),
        )


@dataclass(frozen=True)
class GAState:
    """A run after ``generation`` generations have been evaluated (0 = nothing evaluated yet).

    population: shape (P, 10), generation ``generation``, bred and waiting to be evaluated.
    evaluated, fitness: generation ``generation - 1`` (shape (P, 10)) and its fitness; None in
    the initial state. best: the best genome of everything evaluated so far (None at first).
    history: one :class:`GenerationStats` per evaluated generation, ``len == generation``.
    rng_state: ``numpy.random.PCG64().state`` after ``population`` was bred.
    Arrays are read-only copies; compare states with :meth:`to_dict`.
    """

    generation: int
    population: np.ndarray
    rng_state: Mapping[str, Any]
    evaluated: np.ndarray | None = None
    fitness: Fitness | None = None
    best: Best | None = None
    history: tuple[GenerationStats, ...] = field(default_factory=tuple)

    def __post_init__(self) -> None:
        population = _frozen(self.population, (None, N_GENES))
        object.__setattr__(self, "population", population)
        if self.evaluated is not None:
            object.__setattr__(self, "evaluated", _frozen(self.evaluated, population.shape))
        if (self.evaluated is None) != (self.fitness is None):
            raise ValueError("evaluated and fitness must be given together")
        if self.fitness is not None and len(self.fitness) != len(population):
            raise ValueError("fitness must have one entry per evaluated genome")
        if len(self.history) != self.generation or (self.best is None) != (self.generation == 0):
            raise ValueError("history must have one entry per generation, best one if any")
        object.__setattr__(self, "history", tuple(self.history))
        if self.rng_state.get("bit_generator") != "PCG64":
            raise ValueError(f"only PCG64 generator states are supported, got {self.rng_state}")
        object.__setattr__(self, "rng_state", copy.deepcopy(dict(self.rng_state)))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, GAState):
            return NotImplemented
        return self.to_dict() == other.to_dict()

    __hash__ = None  # type: ignore[assignment]

    def rng(self) -> np.random.Generator:
        """A new generator in the state's ``rng_state`` (the state itself is not changed)."""
        bit_generator = np.random.PCG64()
        bit_generator.state = cast(Any, copy.deepcopy(self.rng_state))
        return np.random.Generator(bit_generator)

    def to_dict(self) -> dict[str, Any]:
        """The JSON-ready form (see the module docstring)."""
        fitness = self.fitness
        return {
            "format": FORMAT,
            "generation": self.generation,
            "population": self.population.tolist(),
            "evaluated": None if self.evaluated is None else self.evaluated.tolist(),
            "fitness": None if fitness is None else _fitness_to_json(fitness),
            "best": None if self.best is None else self.best.to_dict(),
            "history": [h.to_dict() for h in self.history],
            "rng": _rng_to_json(self.rng_state),
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> GAState:
        """The inverse of :meth:`to_dict`."""
        if data.get("format") != FORMAT:
            raise ValueError(f"not a {FORMAT} document (format {data.get('format')!r})")
        fitness = data["fitness"]
        return cls(
            generation=int(data["generation"]),
            population=np.array(data["population"], dtype=float),
            evaluated=None if data["evaluated"] is None else np.array(data["evaluated"], float),
            fitness=None if fitness is None else _fitness_from_json(fitness),
            best=None if data["best"] is None else Best.from_dict(data["best"]),
            history=tuple(GenerationStats.from_dict(h) for h in data["history"]),
            rng_state=_rng_from_json(data["rng"]),
        )

    def to_json(self) -> str:
        """Strict JSON text (floats round-trip exactly)."""
        return json.dumps(self.to_dict(), allow_nan=False)

    @classmethod
    def from_json(cls, text: str) -> GAState:
        return cls.from_dict(json.loads(text))


def save_checkpoint(
    path: str | os.PathLike[str], settings: EvolutionSettings, state: GAState
) -> None:
    """Write ``{"format", "settings", "state"}`` to ``path`` atomically (temp file + rename)."""
    document = {
        "format": CHECKPOINT_FORMAT,
        "settings": settings.to_dict(),
        "state": state.to_dict(),
    }
    target = Path(path)
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as out:
            json.dump(document, out, allow_nan=False)
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def load_checkpoint(path: str | os.PathLike[str]) -> tuple[EvolutionSettings, GAState]:
    """Read a file written by :func:`save_checkpoint`."""
    document = json.loads(Path(path).read_text())
    if document.get("format") != CHECKPOINT_FORMAT:
        raise ValueError(f"{path}: not a {CHECKPOINT_FORMAT} file")
    return EvolutionSettings.from_dict(document["settings"]), GAState.from_dict(document["state"])


def _fitness_to_json(fitness: Fitness) -> dict[str, Any]:
    data: dict[str, Any] = {
        "success_rate": fitness.success_rate.tolist(),
        "mean_recovery": fitness.mean_recovery.tolist(),
    }
    if fitness.terrain_count > 1:
        success, recovery = fitness.per_terrain()
        data["terrain_success_rate"] = success.tolist()
        data["terrain_mean_recovery"] = recovery.tolist()
    return data


def _fitness_from_json(data: dict[str, Any]) -> Fitness:
    per_terrain = "terrain_success_rate" in data
    return Fitness(
        np.array(data["success_rate"], dtype=float),
        np.array(data["mean_recovery"], dtype=float),
        np.array(data["terrain_success_rate"], dtype=float) if per_terrain else None,
        np.array(data["terrain_mean_recovery"], dtype=float) if per_terrain else None,
    )


def _rng_to_json(state: Mapping[str, Any]) -> dict[str, Any]:
    inner = state["state"]
    return {
        "bit_generator": state["bit_generator"],
        "state": hex(inner["state"]),
        "inc": hex(inner["inc"]),
        "has_uint32": int(state["has_uint32"]),
        "uinteger": int(state["uinteger"]),
    }


def _rng_from_json(data: dict[str, Any]) -> dict[str, Any]:
    if data.get("bit_generator") != "PCG64":
        raise ValueError(f"only PCG64 generator states are supported, got {data!r}")
    return {
        "bit_generator": "PCG64",
        "state": {"state": int(data["state"], 16), "inc": int(data["inc"], 16)},
        "has_uint32": int(data["has_uint32"]),
        "uinteger": int(data["uinteger"]),
    }


def _frozen(values: np.ndarray, shape: tuple[int | None, ...]) -> np.ndarray:
    arr = np.array(values, dtype=np.float64, copy=True)
    if arr.ndim != len(shape) or any(
        s is not None and s != a for s, a in zip(shape, arr.shape, strict=True)
    ):
        raise ValueError(f"expected an array of shape {shape}, got {arr.shape}")
    arr.flags.writeable = False
    return arr
