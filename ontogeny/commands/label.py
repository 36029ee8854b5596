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
        concept: Annotated[
            str | None, typer.Argument(help="The concept's id (v_concepts.concept_id).")
        ] = None,
        name: Annotated[
            str | None, typer.Argument(help="The name to give it, e.g. recycle-bin.")
        ] = None,
        from_truth: Annotated[
            bool,
            typer.Option(
                "--from-truth",
                help="Name every shape concept for the true kind of most of its shapes' objects "
                "(the simulator's truth, as the paper's experimenter; source truth).",
            ),
        ] = False,
        db: DbOption = DEFAULT_URL,
    ) -> None:
        """Name a concept (a name given again moves to it).

        The label is the experimenter's; the KB records its source. --from-truth names them
        all from the simulator's truth of the scenario each was learned in.
        """
        console = Console()
        if from_truth:
            if concept is not None or name is not None:
                raise OptionError(
                    f"--from-truth names every concept itself: give no CONCEPT NAME, actual "
                    f"values: {concept!r} {name!r}"
                )
            from ontogeny.development import truth_labels

            with KnowledgeBase.open(db, create=False) as kb:
                named, missing = truth_labels(kb)
                if not named:
                    raise UnknownNameError(
                        "no concept could be named from the truth: "
                        + ("; ".join(missing) or "the knowledge base holds no shape concept")
                    )
                kb.assert_labels([Label(n, c, "truth") for c, n, _ in named])
            for c, n, why in named:
                console.print(f"concept {c} is labelled {n!r} (source: truth; {why})")
            for line in missing:
                console.print(f"not labelled: {line}")
            return
        if concept is None or name is None:
            raise OptionError("give CONCEPT NAME, or --from-truth")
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
        console.print(f"concept {concept_id} is labelled {name!r} (source: experimenter)")
