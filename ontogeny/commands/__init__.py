"""The command line's commands, one module each; each module's ``register`` adds its commands."""

from __future__ import annotations

from collections.abc import Callable

import typer

from ontogeny.commands import demo, kb_cmds, learn, parse, perceive, simulate

COMMANDS: tuple[Callable[[typer.Typer], None], ...] = (
    simulate.register,
    perceive.register,
    learn.register,
    kb_cmds.register,
    parse.register,
    demo.register,
)
