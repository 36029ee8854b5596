"""``ontogeny eval tasks``: the paper's three tasks (Table 1) over many trials, beside the paper."""

from __future__ import annotations

import typer


def register(eval_app: typer.Typer) -> None:
    """Add ``tasks`` to the ``eval`` group."""
