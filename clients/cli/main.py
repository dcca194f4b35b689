"""The ``slipevo`` app (console script ``slipevo = "clients.cli.main:app"``).

Each command lives in its own module with a ``register(app)`` function: a user's in
:mod:`clients.cli` (on this machine, or on a service), the service's own — ``serve``, ``worker``,
``db``, ``token``, run by whoever runs the service — in :mod:`service.cli`; to add one, write the
module and append it to :data:`COMMANDS`. Usage errors of every command are one line on stderr
with exit status 2 (:class:`service.cli.errors.OneLineErrors`).

Every command module is imported to build the app, so a module imports at its top only what its
options need; the heavy stacks are imported by the command that uses them: Matplotlib when a
figure is drawn here, SQLAlchemy and Alembic by the commands that open a database, FastAPI and
uvicorn by ``serve``, the store and Ray by ``worker``, the client and httpx by the commands
that talk to the service (:func:`clients.cli.remote.connect`; their defaults come from
:mod:`clients.defaults`), the schemas, NumPy, the GA and the lane runners by the commands that
run (the options name light enums: :mod:`service.choices`, ``AnalysisKind``, ``Workers``).
What ``slipevo --help`` still loads is measured in BENCHMARKS.md ("Light processes").
"""

from types import ModuleType

import typer

from clients.cli import (
    analyze,
    best,
    cancel,
    evaluate,
    evolve,
    genomes,
    jobs,
    plot,
    reproduce,
    status,
    study,
    submit,
    watch,
    workers,
)
from service.cli import database, jobworker, serve, tokens
from service.cli.errors import OneLineErrors

#: Command modules, in the order of ``slipevo --help``.
COMMANDS: tuple[ModuleType, ...] = (
    evaluate,
    evolve,
    analyze,
    plot,
    serve,
    jobworker,
    database,
    tokens,
    submit,
    watch,
    status,
    jobs,
    best,
    cancel,
    genomes,
    workers,
    study,
    reproduce,
)

app = typer.Typer(
    name="slipevo",
    cls=OneLineErrors,
    no_args_is_help=True,
    rich_markup_mode="markdown",  # docstring paragraphs are reflowed, not broken at each line
    add_completion=False,
    pretty_exceptions_show_locals=False,
    context_settings={"help_option_names": ["-h", "--help"]},
)


@app.callback()
def main() -> None:
    """Evolve adaptation rules for the SLIP hopper (Walker & Hauser 2019; model: docs/MODEL.md)."""


for _module in COMMANDS:
    _module.register(app)
