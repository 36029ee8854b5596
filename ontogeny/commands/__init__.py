"""The command line's commands, one module each; each module's ``register`` adds its commands.

``EVALUATIONS`` lists the modules of the ``eval`` group (``ontogeny eval classify | actions |
tasks | goals``): each has ``register(eval_app)`` adding its one command to the group.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial

import typer

from ontogeny.commands import (
    demo,
    eval_actions,
    eval_classify,
    eval_goals,
    eval_tasks,
    evaluate,
    export,
    goal,
    kb_cmds,
    label,
    learn,
    parse,
    perceive,
    serve,
    simulate,
    trace,
)

EVALUATIONS: tuple[Callable[[typer.Typer], None], ...] = (
    eval_classify.register,
    eval_actions.register,
    eval_tasks.register,
    eval_goals.register,
)

COMMANDS: tuple[Callable[[typer.Typer], None], ...] = (
    simulate.register,
    perceive.register,
    learn.register,
    kb_cmds.register,
    label.register,
    parse.register,
    demo.register,
    goal.register,
    trace.register,
    serve.register,
    export.register,
    partial(evaluate.register_group, evaluations=EVALUATIONS),
)
