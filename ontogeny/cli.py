"""The ``ontogeny`` command line: one typer app, each command in a module of ``ontogeny.commands``.

Every error of ours (an ``OntogenyError``, or the simulator's ``ScenarioError``/``LogFormatError``),
and an ``OSError`` on a file the user named, becomes one line on stderr and exit status 2, never a
traceback.
"""

from __future__ import annotations

import contextvars
import sys
from importlib.metadata import PackageNotFoundError, version
from typing import Annotated

import typer

from kb.errors import OntogenyError
from ontogeny.commands import COMMANDS

app = typer.Typer(
    name="ontogeny",
    help="A robot learns a grounded object ontology from its own experience, then plans with it.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


def package_version() -> str:
    """The installed package's version, from its metadata (``pyproject.toml``'s ``version``)."""
    try:
        return version("ontogeny")
    except PackageNotFoundError:  # run from a checkout that was never installed
        return "unknown"


def _print_version(asked: bool) -> None:
    if asked:
        print(f"ontogeny {package_version()}")
        raise typer.Exit()


@app.callback()
def _root(
    show_version: Annotated[
        bool,
        typer.Option(
            "--version",
            callback=_print_version,
            is_eager=True,
            help="Print the version and exit.",
        ),
    ] = False,
) -> None:
    """A robot learns a grounded object ontology from its own experience, then plans with it."""


for register in COMMANDS:
    register(app)


def user_errors() -> tuple[type[BaseException], ...]:
    """The exception classes that mean bad input, not a bug: shown as one line, exit 2."""
    from sim.errors import SimError

    return (OntogenyError, SimError)


def main(argv: list[str] | None = None) -> int:
    """Run the command line; return (and, as a script, exit with) its status."""
    try:
        # A context of its own per run, so a command's choices (ontogeny.executors) end with it.
        contextvars.copy_context().run(app, args=argv, prog_name="ontogeny")
    except SystemExit as done:
        return done.code if isinstance(done.code, int) else (0 if done.code is None else 1)
    except user_errors() as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    except OSError as error:  # the machine refused a file the user named: bad input, not a bug
        print(f"error: {error}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
