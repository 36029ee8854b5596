"""The planner's skills: one module each, one interface, and the trace names the skill each segment ran."""

from __future__ import annotations

import importlib
import inspect
import pkgutil

import pytest

import planner.skills
from ontogeny.experiments.tasks import GOAL_XY, scenario_for
from ontogeny.planning import run_goal
from planner.skills import SKILLS, Segment


def _skill_modules() -> list[str]:
    return [
        m.name
        for m in pkgutil.iter_modules(planner.skills.__path__)
        if not m.name.startswith("_") and m.name != "base"
    ]


def test_each_skill_module_defines_one_registered_skill_with_its_own_name():
    modules = _skill_modules()
    assert sorted(modules) == sorted(
        ["face", "approach", "standoff", "dock", "push", "back_out", "search"]
    )
    defined = {}
    for name in modules:
        module = importlib.import_module(f"planner.skills.{name}")
        own = [
            cls
            for _, cls in inspect.getmembers(module, inspect.isclass)
            if cls.__module__ == module.__name__ and callable(getattr(cls, "run", None))
        ]
        assert len(own) == 1, (name, own)
        defined[name] = own[0]
    assert len({cls.name for cls in defined.values()}) == len(defined)  # names unique
    assert {cls.name: cls for cls in defined.values()} == SKILLS
    for cls in SKILLS.values():
        assert list(inspect.signature(cls.run).parameters) == ["self", "actor", "parent"]


def _skills_ran(steps) -> list[str]:
    return [s.data["skill"] for s in steps if s.kind in ("segment", "look")]


@pytest.mark.slow
def test_a_face_then_push_trace_names_the_skills_it_ran_in_order():
    goal = f"face recycle-bin then push recycle-bin to ({GOAL_XY[0]:g}, {GOAL_XY[1]:g})"
    run = run_goal(goal, scenario=scenario_for("push", 0, 0), seed=0, actions="paper", nearest=True)
    face, push = run.results
    assert str(face.outcome) == "succeeded", face.reason
    assert set(_skills_ran(face.plan.steps)) == {"face"}
    ran = _skills_ran(push.plan.steps)
    assert set(ran) <= set(SKILLS), ran
    # To push, the robot drives to a standoff behind the bin, docks, then pushes.
    first = {name: ran.index(name) for name in ("standoff", "dock", "push")}
    assert first["standoff"] < first["dock"] < first["push"], ran
    # The printed words stay the trace's own: a standoff is still "navigate ...".
    summaries = {
        s.data["skill"]: s.summary.split(" ", 1)[0] for s in push.plan.steps if s.kind == "segment"
    }
    assert summaries["standoff"] == "navigate" and summaries["push"] == "run"
    assert summaries["dock"] == "dock:"
    assert Segment("push", "done", 3).ran and not Segment("back out", "skipped", None).ran
