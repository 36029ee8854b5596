"""``ontogeny learn``'s development: phases committed one by one, concepts joined, truth labels."""

from __future__ import annotations

from pathlib import Path

import pytest

from grounding.shapes.shape import pack
from kb.ontology import Run, SituatedView
from kb.store import KnowledgeBase
from ontogeny import development as development_module
from ontogeny.cli import main
from ontogeny.development import Development, Known
from ontogeny.experience import Experience


class Interrupted(Exception):
    """Stands for the kill: raised in the middle of a phase."""


@pytest.fixture(scope="module")
def explored(tmp_path_factory: pytest.TempPathFactory) -> str:
    """A KB after a development killed in its play phase (1 simulated minute in recycle-bin, the
    inspection cut to 40 s: part of the bin's outline)."""
    url = f"sqlite:///{tmp_path_factory.mktemp('dev') / 'kb.db'}"
    said: list[str] = []
    patch = pytest.MonkeyPatch()
    patch.setattr(development_module, "INSPECT_SECONDS", 40.0)
    with KnowledgeBase.open(url) as kb:
        development = Development(
            kb, Experience.in_world("recycle-bin", seed=0), 1.0, "recycle-bin", say=said.append
        )

        def killed() -> None:
            run_id = development._begin("babble")
            development.total = development.ticks + 50
            writer = kb.writer(run_id, every=5)  # never closed: the process dies mid-batch
            for k, _ in enumerate(development._ticks(development.experience.driver, 50, writer)):
                if k == 22:
                    raise Interrupted

        development.play = killed  # type: ignore[method-assign]
        with pytest.raises(Interrupted):
            development.run()
    patch.undo()
    assert any(line.startswith("explore:") for line in said), said
    return url


def test_a_kb_after_an_interrupted_phase_opens_with_the_earlier_phases(explored: str) -> None:
    with KnowledgeBase.open(explored, create=False) as kb:
        runs = kb.runs()
        assert [r.params["phase"] for r in runs] == ["explore", "babble"]
        assert runs[0].params["scenario"] == "recycle-bin"
        shapes = kb.shapes(runs[0].id)
        assert len(shapes) == 1, "the bin was circled and its shape kept"
        (concept,) = kb.concepts()
        assert [m.shape for m in kb.memberships(concept.id)] == [shapes[0].id]
        assert kb.place("center").x == pytest.approx(3.0, abs=0.1)
        # the killed phase kept only its whole batches (every 5 ticks), and nothing after it
        _, rows = kb.query("SELECT count(*) FROM frames WHERE run_id = :r", {"r": runs[1].id})
        assert rows[0][0] == 20, "the 3 ticks after the last whole batch are lost"
        assert kb.actions() == () and kb.pushability() == ()


def test_label_from_truth_names_the_concept_for_its_shapes_true_kind(
    explored: str, tmp_path: Path, capsys
) -> None:
    url = f"sqlite:///{tmp_path / 'copy.db'}"
    Path(url[10:]).write_bytes(Path(explored[10:]).read_bytes())
    assert main(["label", "--from-truth", "--db", url]) == 0
    out = " ".join(capsys.readouterr().out.split())
    assert "is labelled 'recycle-bin' (source: truth; 1 of 1 shapes were of a recycle-bin" in out
    with KnowledgeBase.open(url, create=False) as kb:
        (label,) = kb.labels()
        assert (label.name, label.source) == ("recycle-bin", "truth")
    assert main(["label", "1", "bin", "--from-truth", "--db", url]) == 2
    assert "--from-truth names every concept itself" in capsys.readouterr().err
    assert main(["label", "--db", url]) == 2
    assert "give CONCEPT NAME, or --from-truth" in capsys.readouterr().err


def test_label_from_truth_refuses_concepts_without_recorded_truth(tmp_path: Path, capsys) -> None:
    url = f"sqlite:///{tmp_path / 'kb.db'}"
    with KnowledgeBase.open(url) as kb:
        kb.begin_run(Run("a-log.txt", None, {}))
    assert main(["label", "--from-truth", "--db", url]) == 2
    assert "no concept could be named from the truth" in capsys.readouterr().err


def _second_run_with(
    kb: KnowledgeBase, views: tuple[SituatedView, ...], tracker: int
) -> Development:
    """A development whose explore phase found one object with these views (no simulation)."""
    from ontogeny.learning import _layout

    development = Development(kb, Experience.in_world("recycle-bin", seed=1), 1.0, "recycle-bin")
    run_id = development._begin("explore")
    from kb.ontology import Tracker

    kb.assert_trackers(run_id, [Tracker(tracker, 0.0, 1.0)])
    moved = tuple(SituatedView(tracker, v.t, v.loc, v.head, v.support, v.ranges) for v in views)
    shape = pack(moved)
    known = Known((0.0, 0.0), 0.3, tracker, shape=shape)
    (shape_id,) = kb.assert_shapes(run_id, [shape.to_shape()])
    development.known = [known]
    development._shape_ids = {id(known): shape_id}
    del _layout
    return development


def test_a_second_run_joins_its_shape_to_the_existing_concept(
    explored: str, tmp_path: Path
) -> None:
    url = f"sqlite:///{tmp_path / 'copy.db'}"
    Path(url[10:]).write_bytes(Path(explored[10:]).read_bytes())
    with KnowledgeBase.open(url, create=False) as kb:
        (first,) = kb.shapes(kb.runs()[0].id)
        (concept,) = kb.concepts()
        # the same object seen again (its views, a few of them dropped): joins, no new concept
        development = _second_run_with(kb, first.views[1:], tracker=7)
        development.concepts()
        assert development.summary["new_concepts"] == []
        assert [c.id for c in kb.concepts()] == [concept.id]
        assert len(kb.memberships(concept.id)) == 2
        assert development.known[0].concept == concept.id
        # an object of another shape (the views' ranges shrunk to a third): a new concept
        small = tuple(
            SituatedView(v.tracker, v.t, v.loc, v.head, v.support, tuple(r / 3 for r in v.ranges))
            for v in first.views
        )
        development = _second_run_with(kb, small, tracker=8)
        development.concepts()
        assert len(development.summary["new_concepts"]) == 1
        assert len(kb.concepts()) == 2


def _action(percept: str, drive: float) -> object:
    from kb.ontology import Action, Behaviour, Context, ControlLaw, Description

    return Action(
        Description(percept, Behaviour.UP, 0.1), Context(()), ControlLaw(drive, 0.0), 0.9, 0.9, 0.9
    )


def test_the_planner_plans_with_the_newest_learning_alone(tmp_path: Path) -> None:
    from ontogeny.planning import choose_actions

    with KnowledgeBase.open(f"sqlite:///{tmp_path / 'kb.db'}") as kb:
        old_run = kb.begin_run(Run("recycle-bin", 0, {"phase": "actions"}))
        kb.assert_actions([_action("dist", -0.2), _action("angle", 0.0)], run_id=old_run)
        new_run = kb.begin_run(Run("recycle-bin", 0, {"phase": "actions"}))
        (newest,) = kb.assert_actions([_action("dist", 0.2)], run_id=new_run)
        chosen, described = choose_actions(kb, None)
        assert [a.id for a in chosen] == [newest]
        assert f"newest learning, run {new_run}" in described
        assert "2 older actions not used" in described
        assert kb.latest_learning() == (new_run, tuple(chosen))


def test_the_refusal_names_the_robots_own_record_of_the_labelled_concept(
    explored: str, tmp_path: Path
) -> None:
    from types import SimpleNamespace

    from kb.ontology import Label
    from kb.pushability import Pushability
    from ontogeny.planning import pushability_of

    url = f"sqlite:///{tmp_path / 'copy.db'}"
    Path(url[10:]).write_bytes(Path(explored[10:]).read_bytes())
    with KnowledgeBase.open(url, create=False) as kb:
        (concept,) = kb.concepts()
        kb.assert_labels([Label("crate", concept.id, "truth")])
        # a truth-keyed record under the label says pushable; the robot's own says not
        kb.assert_pushability([Pushability("crate", 20, 15, "truth")])
        kb.assert_pushability([Pushability(concept.id, 12, 1, "robot")])
        reason = pushability_of(kb)(SimpleNamespace(subject="crate", subject_kind="label"))
    assert "'crate' is not pushable" in reason and f"by its concept {concept.id}" in reason
    assert "1 of 12 tries" in reason and "the robot's own pushes" in reason
