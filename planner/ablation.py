"""Ablation: the planner's stated constants switched off one at a time, for the evaluation only.

``ONTOGENY_ABLATE`` (a comma-separated list of ``ABLATIONS``' names) switches each off in this
process and the worker processes it starts; ``ontogeny eval goals --ablate NAME`` sets it. Nothing
but the evaluation sets it: a planner run as ``ontogeny goal`` runs with every constant on.

- ``binding-margin``: a tracker binds to a concept as soon as that concept is its best match
  within the bound (``planner.binding.MARGIN`` taken as 1: no margin over the next concept).
- ``stop-margin``: a one-sided bound is aimed at the bound itself (``planner.backchain.MARGIN``
  taken as 0), not a quarter of the action's epsilon inside it.
- ``furniture``: no place goal is refused up front for a target inside furniture
  (``planner.route.blocked_target`` says nothing); a route that does not exist still is.
- ``tie-rule``: of several trackers matching one name the lowest accumulated cost is chosen at
  once, with no second line of sight (``planner.binding.ConceptBinder.two_views`` False).
- ``settle``: a place goal that holds within ``planner.execute.SETTLE`` of its tolerance is still
  pushed towards its centre when that takes a reposition.
- ``hidden``: a view partly hidden behind a nearer object (``planner.binding.occluded``) is
  matched as any other.
- ``nav-stall``: a drive along a path that gets no nearer its end (``planner.navigate.Progress``)
  runs on to the segment bound (60 s) rather than ending after ``NAV_STALL`` s.
- ``look-round``: a search that has nothing else left to look from ends "covered" without
  looking from round where the object was last seen (``planner.skills.search.ROUND``).
- ``settle-unreachable``: a place goal that holds but whose object no push pose can be reached
  to bring nearer its centre fails as the reposition did, rather than being confirmed as it is.
- ``detour``: a push with no pose behind the object that fits fails as the reposition did,
  rather than going first to a point from which one does (``planner.reposition.detour``).
- ``dwell``: at the place chosen to look at a tracker in doubt from another side, the robot turns
  a full look round (as anywhere else) rather than standing facing the tracker while its views
  come in (``planner.skills.search.AGAIN``).
- ``breadth-first``: the trackers in doubt are looked at again in order of their match cost,
  both sides of one before the next, rather than every one from a second side before any from
  a third.
- ``split-heir``: when the bound tracker splits, the part born nearest where the object was is
  rebound only when its view is not refuted by shape (``planner.identity.same_shape``), as any
  tracker seen there, rather than taken as the object with the views seen before the split
  (``planner.identity.split_heirs``).
- ``trim``: Eq 14 matches the bound object's whole snapshot, the readings at its ends that lie
  off the concept's outline too (``planner.binding.TRIM``, ``grounding.shapes.object_pose.
  trim_support``).
"""

from __future__ import annotations

import os

from kb.errors import OntogenyError

ENV = "ONTOGENY_ABLATE"
ABLATIONS = {
    "binding-margin": "bind to the best concept within the bound, no margin over the next",
    "stop-margin": "aim a one-sided bound at the bound itself",
    "furniture": "no up-front refusal of a target inside furniture",
    "tie-rule": "of trackers matching one name, choose the lowest cost at once",
    "settle": "polish a place goal that holds near its centre, repositioning",
    "hidden": "match views partly hidden behind a nearer object as any other",
    "nav-stall": "a drive along a path that gets no nearer runs on to the segment bound",
    "look-round": "a search does not look from round where the object was last seen",
    "settle-unreachable": "a goal that holds fails when no pose to push it nearer is reachable",
    "detour": "a push with no pose behind the object that fits fails, without a detour",
    "dwell": "a tracker in doubt looked at again from its other side gets a full look round",
    "breadth-first": "a tracker in doubt is looked at from both sides before the next one",
    "split-heir": "a bound tracker that splits is rebound only to a part its shape vets",
    "trim": "Eq 14 matches the bound object's whole snapshot, readings off its outline too",
}
"""The constants that can be switched off, and what switching each off does."""


class AblationError(OntogenyError, ValueError):
    """Raised when an ablation names no constant of ``ABLATIONS``."""


def parse(names: str) -> tuple[str, ...]:
    """The ablations a comma-separated list names (empty: none).

    Raises:
        AblationError: a name not in ``ABLATIONS``.

    >>> parse("stop-margin, furniture")
    ('stop-margin', 'furniture')
    """
    out = tuple(n.strip() for n in names.split(",") if n.strip())
    for name in out:
        if name not in ABLATIONS:
            raise AblationError(
                f"an ablation must be one of {', '.join(ABLATIONS)}, actual value: {name!r}"
            )
    return out


def off(name: str) -> bool:
    """Whether the constant ``name`` is switched off in this process (``ENV``)."""
    assert name in ABLATIONS, name
    return name in parse(os.environ.get(ENV, ""))
