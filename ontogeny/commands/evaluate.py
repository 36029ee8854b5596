"""``ontogeny eval ...``: the paper's experiments (Figure 6, Figure 5, Table 1), each beside the paper."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import typer


def register_group(app: typer.Typer, evaluations: Sequence[Callable[[typer.Typer], None]]) -> None:
    """Add the ``eval`` group to ``app``, with each evaluation module's command in it."""
    if not evaluations:
        return
    eval_app = typer.Typer(
        name="eval",
        help="Reproduce the paper's Figures 5 and 6 and Table 1.",
        no_args_is_help=True,
    )
    for register in evaluations:
        register(eval_app)
    app.add_typer(eval_app, name="eval")
