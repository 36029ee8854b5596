"""``ontogeny label CONCEPT NAME``: the experimenter names one of the robot's concepts."""

from __future__ import annotations

from typing import Annotated

import typer
from rich.console import Console

from kb.errors import UnknownNameError
from kb.ontology import Label
from kb.store import DEFAULT_URL, KnowledgeBase
from ontogeny.options import DbOption, OptionError


def register(app: typer.Typer) -> None:
    """Add ``label`` to ``app``."""

    @app.command()
    def label(
        concept: Annotated[str, typer.Argument(help="The concept's id (v_concepts.concept_id).")],
        name: Annotated[str, typer.Argument(help="The name to give it, e.g. recycle-bin.")],
        db: DbOption = DEFAULT_URL,
    ) -> None:
        """Name a concept (a name given again moves to it).

        The label is the experimenter's; the KB records its source.
        """
        try:
            concept_id = int(concept)
        except ValueError:
            raise OptionError(
                f"CONCEPT must be a concept's id (a whole number), actual value: {concept!r}"
            ) from None
        if not name.strip():
            raise OptionError(f"NAME must not be empty, actual value: {name!r}")
        with KnowledgeBase.open(db, create=False) as kb:
            known = [c.id for c in kb.concepts()]
            if concept_id not in known:
                shown = ", ".join(str(k) for k in known[:20]) or "none"
                more = " ..." if len(known) > 20 else ""
                raise UnknownNameError(
                    f"no concept has id {concept_id}; the knowledge base's concepts: {shown}{more}"
                )
            kb.assert_labels([Label(name, concept_id, "experimenter")])
        Console().print(f"concept {concept_id} is labelled {name!r} (source: experimenter)")
