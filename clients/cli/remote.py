"""What the commands that talk to the job service share: ``--url``, ``--token``, errors, and
the lists' ``--submitted-by``.

``--url`` defaults to ``SLIPEVO_URL`` (else http://127.0.0.1:8000), ``--token`` to
``SLIPEVO_API_TOKEN``. :func:`connect` yields a :class:`clients.client.SlipevoClient` and turns
its :class:`clients.client.SlipevoError` into one line on stderr: exit status 1 for a server
that is down or an API error (unknown id, finished job, ...), 2 for a request the server
refused as invalid (422), like the command line's own usage errors.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from typing import TYPE_CHECKING, Annotated

import typer

from clients.defaults import DEFAULT_URL
from service.cli.errors import USAGE_ERROR, fail

if TYPE_CHECKING:
    from clients.client import SlipevoClient, SlipevoError

SERVER_PANEL = "Server"
#: Exit status of a server that is down or an API error.
API_ERROR = 1

UrlOption = Annotated[
    str,
    typer.Option(
        "--url",
        envvar="SLIPEVO_URL",
        help="The job service's base URL [SLIPEVO_URL].",
        rich_help_panel=SERVER_PANEL,
    ),
]
TokenOption = Annotated[
    str | None,
    typer.Option(
        "--token",
        envvar="SLIPEVO_API_TOKEN",
        show_default=False,
        help="Bearer token of the service [SLIPEVO_API_TOKEN].",
        rich_help_panel=SERVER_PANEL,
    ),
]
JobIdArgument = Annotated[str, typer.Argument(metavar="ID", help="The job's id.")]
SubmittedByOption = Annotated[
    str | None,
    typer.Option(
        "--submitted-by",
        metavar="NAME",
        show_default=False,
        help="Only those submitted by the token of this name (`slipevo token list`).",
    ),
]


def exit_code(error: SlipevoError) -> int:
    """2 for a request refused as invalid (422), 1 otherwise."""
    return USAGE_ERROR if error.status == 422 else API_ERROR


@contextmanager
def connect(url: str = DEFAULT_URL, token: str | None = None) -> Iterator[SlipevoClient]:
    """A client of the service at ``url``; its errors end the command with one line.

    The client (and httpx) is imported here, when a command talks to the service, so that
    ``--help`` does not load it."""
    from clients.client import SlipevoClient, SlipevoError

    try:
        with SlipevoClient(url, token) as client:
            yield client
    except SlipevoError as exc:
        fail(str(exc), exit_code(exc))
