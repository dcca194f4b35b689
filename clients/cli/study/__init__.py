"""``slipevo study …``: studies on the service — a named set of evolution jobs made from one
request, compared across replicates (``POST /v1/studies``).

- ``study submit``: every job option of ``slipevo submit`` (the base job), ``--vary PATH=V1,…``
  (repeatable, :mod:`clients.cli.vary`), ``--replicates N``, ``--replicate-over PATH``,
  ``--name`` (required), ``--idempotency-key``, ``--wait``;
- ``study watch ID``: follow it to the end (exit 1 unless every job succeeded);
- ``study status ID`` (``--json``), ``study list``, ``study cancel ID``;
- ``study summary ID``: the groups' statistics as a table (``--json``, ``--csv``,
  ``--reference N``);
- ``study best ID``: the study's best rule set, as ``slipevo best`` writes a job's (``-o``).

Each command is in its own module of this package with a ``register(app)`` function, as the
top-level commands are (:mod:`clients.cli.main`).
"""

from types import ModuleType

import typer

from clients.cli.study import follow, show, submit, summary
from service.cli.errors import OneLineErrors

#: Command modules, in the order of ``slipevo study --help``.
COMMANDS: tuple[ModuleType, ...] = (submit, follow, show, summary)

study_app = typer.Typer(
    name="study",
    cls=OneLineErrors,
    no_args_is_help=True,
    rich_markup_mode="markdown",
    help="Studies: many evolution jobs from one request (a factorial of varied fields × seeds), "
    "followed as one and compared across replicates.",
)

for _module in COMMANDS:
    _module.register(study_app)


def register(app: typer.Typer) -> None:
    """Add the ``study`` command group to the app."""
    app.add_typer(study_app, name="study")
