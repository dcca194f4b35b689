"""Genomes from the command line: ``--genome G`` and ``--genomes-file F``.

``None`` stands for the non-adapting model (``--genome baseline``), as in :func:`sim.evaluate`.
Every bad input raises ``typer.BadParameter`` naming the option and, in a file, the genome.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

import sim
from service.cli.errors import UsageError

if TYPE_CHECKING:
    import numpy as np

BASELINE_WORD = "baseline"

GenomeOption = Annotated[
    str | None,
    typer.Option(
        "--genome",
        "-g",
        metavar="G",
        help="Ten comma-separated genes (SPEC §3), or 'baseline' for the non-adapting model.",
    ),
]
GenomesFileOption = Annotated[
    Path | None,
    typer.Option(
        "--genomes-file",
        metavar="FILE",
        help="A JSON list of genomes, each a list of ten numbers ('-' reads stdin).",
    ),
]


def parse_genome(text: str) -> np.ndarray | None:
    """One genome of shape (10,) from ``--genome``, or ``None`` for ``baseline``."""
    hint = "'--genome'"
    if text.strip().lower() == BASELINE_WORD:
        return None
    count = len(text.split(","))
    if count != sim.genome.N_GENES:
        raise typer.BadParameter(
            f"expected {sim.genome.N_GENES} comma-separated genes or '{BASELINE_WORD}', "
            f"got {count} value{'s' if count != 1 else ''} in {text!r}",
            param_hint=hint,
        )
    try:
        return sim.genome.parse(text)
    except sim.genome.GenomeError as exc:
        raise typer.BadParameter(str(exc), param_hint=hint) from None


def read_json(path: Path, hint: str) -> Any:
    """The JSON value of a file given to the option ``hint`` (``-`` is stdin), or
    ``typer.BadParameter`` saying why it cannot be read."""
    try:
        text = sys.stdin.read() if str(path) == "-" else path.read_text(encoding="utf-8")
    except OSError as exc:
        raise typer.BadParameter(
            f"cannot read {path}: {exc.strerror or exc}", param_hint=hint
        ) from None
    except UnicodeDecodeError:
        raise typer.BadParameter(f"{path} is not a UTF-8 text file", param_hint=hint) from None
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise typer.BadParameter(
            f"{path} is not valid JSON: {exc.msg} at line {exc.lineno}, column {exc.colno}",
            param_hint=hint,
        ) from None


def load_genomes(path: Path) -> np.ndarray:
    """Genomes of shape (n, 10) from a JSON file (``-`` is stdin)."""
    import numpy as np

    hint = "'--genomes-file'"
    data = read_json(path, hint)
    expected = f"expected a JSON list of genomes, each a list of {sim.genome.N_GENES} numbers"
    if not isinstance(data, list) or not data:
        raise typer.BadParameter(f"{path}: {expected}", param_hint=hint)
    genomes = []
    for number, item in enumerate(data, start=1):
        if not _is_number_list(item):
            raise typer.BadParameter(f"{path}: genome {number}: {expected}", param_hint=hint)
        try:
            genomes.append(sim.genome.validate(item)[0])
        except sim.genome.GenomeError as exc:
            raise typer.BadParameter(f"{path}: genome {number}: {exc}", param_hint=hint) from None
    return np.stack(genomes)


def _is_number_list(item: object) -> bool:
    """Whether ``item`` is a JSON list of exactly ten numbers (booleans are not numbers)."""
    return (
        isinstance(item, list)
        and len(item) == sim.genome.N_GENES
        and all(isinstance(v, int | float) and not isinstance(v, bool) for v in item)
    )


def genomes_from_options(genome: str | None, genomes_file: Path | None) -> np.ndarray | None:
    """The genomes of exactly one of ``--genome`` / ``--genomes-file``: shape (n, 10) or None."""
    if genome is not None and genomes_file is not None:
        raise UsageError("use either --genome or --genomes-file, not both")
    if genomes_file is not None:
        return load_genomes(genomes_file)
    if genome is None:
        raise UsageError("give --genome G (ten genes or 'baseline') or --genomes-file FILE")
    parsed = parse_genome(genome)
    return None if parsed is None else parsed[None, :]
