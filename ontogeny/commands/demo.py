"""``ontogeny demo``: everything that exists, end to end, on the built-in default scenario."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer


def register(app: typer.Typer) -> None:
    """Add ``demo`` to ``app``."""

    @app.command()
    def demo(
        out: Annotated[Path, typer.Option(help="Folder for the pictures.")] = Path("out"),
    ) -> None:
        """Run every stage that exists on the default scenario and show what it learned."""
        out.mkdir(parents=True, exist_ok=True)
        typer.echo("demo: nothing yet")
