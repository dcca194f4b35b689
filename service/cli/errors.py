"""One-line error reports: every bad option or input ends the command with exit status 2.

Typer's own report of a usage error is a usage line, a hint and a boxed message; the command
line promises instead exactly one line on stderr, ``error: <message>``. :class:`OneLineErrors`
is the click group class of the app and converts every usage error raised while the command
line is parsed or a command runs (click's, or ``typer.BadParameter`` raised by a command).
"""

from typing import Any, NoReturn

import typer

# typer 0.29 vendors click as typer._click: its exceptions, not the click package's, are raised.
from typer._click import ClickException, Context
from typer._click.exceptions import NoArgsIsHelpError, UsageError
from typer.core import TyperGroup

__all__ = ["USAGE_ERROR", "OneLineErrors", "UsageError", "fail", "one_line", "report"]

#: Exit status of a bad command line or input (click's convention for usage errors).
USAGE_ERROR = 2


def one_line(message: str) -> str:
    """``message`` on a single line, without pydantic's "Value error, " prefix."""
    text = " ".join(message.split())
    return text.replace("Value error, ", "")


def report(message: str) -> None:
    """Print ``error: <message>`` as one line on stderr."""
    typer.echo(f"error: {one_line(message)}", err=True)


def fail(message: str, code: int = USAGE_ERROR) -> NoReturn:
    """Report ``message`` and end the command with exit status ``code``."""
    report(message)
    raise typer.Exit(code)


class OneLineErrors(TyperGroup):
    """A typer group that reports usage errors in one line (help on no arguments is kept)."""

    def make_context(
        self,
        info_name: str | None,
        args: list[str],
        parent: Context | None = None,
        **extra: Any,
    ) -> Context:
        """Parse the group's own options; a usage error becomes one line and exit status 2."""
        try:
            return super().make_context(info_name, args, parent=parent, **extra)
        except NoArgsIsHelpError:
            raise
        except ClickException as exc:
            fail(exc.format_message(), exc.exit_code)

    def invoke(self, ctx: Context) -> Any:
        """Resolve, parse and run the subcommand; a usage error becomes one line."""
        try:
            return super().invoke(ctx)
        except NoArgsIsHelpError:
            raise
        except ClickException as exc:
            fail(exc.format_message(), exc.exit_code)
