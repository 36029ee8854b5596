"""The robot's development in one world: map, babble and inspect, concepts, actions, pushability, places.

``ontogeny learn --scenario S`` runs this: the paper's robot learning everything it knows from its
own experience in the user's world, each phase committed to the knowledge base on its own, so that
a run killed part way leaves every phase before it intact.

1. **map + explore** (run ``phase = explore``): the robot turns once on the spot (the static map),
   then babbles; when a tracker appears away from every object it knows, it circles it (the
   pre-wired inspection skill, ``grounding.shapes.inspection``) and makes its shape from the views
   it kept (``grounding.shapes.shape.consistent_shape``). The run, its shapes and the place
   ``center`` (the centroid of the floor ever seen clear) are committed.
2. **concepts** (Eq 10, ``grounding.shapes.concepts.ConceptLearner``): the new shapes, one at a
   time, against the KB's concepts first (their prototypes packed from the stored views), so a
   second run's shape joins the concept of its kind instead of starting another; the new concepts
   and every membership are committed.
3. **play** (run ``phase = babble``): the robot goes to each object it knows in turn (the same
   pre-wired spatial skill: drive to a point near it, turn to it, sometimes creep into contact)
   and babbles there; trackers are matched to the concepts' shapes (``grounding.shapes.recognition``)
   so loc(tau) is Eq 14's. Babbling alone, far from objects, seldom reaches one.
   **trials** (runs ``phase = babble``, ``trial`` N): the paper's experimenter "changed the
   environment between trials"; here, between babbling trials, the experimenter (not the robot)
   puts an object of a kind the robot has met (the experimenter's notes of what it inspected)
   in front of it in an empty room of the scenario's size, and the robot babbles
   (``ontogeny.experiments.action_trials``, as in ``eval actions``). The robot recognises the
   object by its own concepts' shapes (Eq 14) and never reads where it was put. Babbling alone
   seldom reaches contact: about one drive-ahead step in nine starts touching in the play
   phase, too few pushes for the push action. The trials run over ``workers`` processes, in the
   specs' order whatever their number (seeded by the run's seed and the trial's index); each is
   stored as a babbling run of its own.
4. **actions** (Eq 15-22, ``grounding.actions.learning``): learned again from every babbling run
   the KB holds (``tick_log_from_kb``), this development's and earlier ones'; committed with a
   run of their own (``phase = actions``): the planner plans with the newest learning's actions
   (``kb.store.Actions.latest_learning``).
5. **pushability**: the experimenter's push trials (the object put against the robot's front,
   the robot gives the learned push action's command), then push tries in the world (run
   ``phase = push``); every push episode of this development is judged by the push action
   (``grounding.actions.pushability``) and counted per the robot's own concept of its tracker,
   judged and unjudged episodes apart; committed. Push trials are not learned from. In the
   world the concept is that of the object the robot took the tracker for (by where it was);
   in a trial (one object, the experimenter's) it is decided over all the views of the trackers
   pushed (``grounding.shapes.recognition.decide``: the best concept with a margin over the
   next, else undecided and not counted), never by the simulator; the experimenter's kinds
   are counted apart (source ``truth``), for evaluation only.

Grounding never reads the simulator. The experimenter's notes (which object each inspected
tracker truly was, from the simulator's beams) are kept in the explore run's params under
``truth``, for ``ontogeny label --from-truth`` and evaluation only.
"""

from __future__ import annotations

import math
import time
from collections import Counter
from collections.abc import Callable, Iterator
from concurrent.futures import ProcessPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from functools import partial
from typing import Any

import numpy as np

from grounding.actions.action_data import (
    Steps,
    steps_from_log,
    steps_from_logs,
    tick_log_from_kb,
)
from grounding.actions.babbling import DRIVES, TURNS, Babbler
from grounding.actions.learning import ActionLearningError, LearningConfig, learn_actions
from grounding.actions.pushability import push_episodes
from grounding.loop import Hold
from grounding.pipeline import Percepts
from grounding.shapes.concepts import ConceptLearner, memberships
from grounding.shapes.inspection import Inspection
from grounding.shapes.recognition import KEY_MARGIN, Recognizer, decide, pool
from grounding.shapes.shape import ShapeModel, consistent_shape, pack
from grounding.shapes.shape_search import distance
from kb.errors import OntogenyError, ShapeError
from kb.ontology import Behaviour, Concept, Place, Run
from kb.pushability import MIN_PUSHES, Pushability
from kb.store import KnowledgeBase
from ontogeny.experience import Experience, free_space_center
from ontogeny.experiments.action_trials import (
    PUSH_INDEX,
    PUSH_SECONDS,
    TrialResult,
    TrialSpec,
    run_trial,
)
from ontogeny.experiments.actions import TRIAL_SECONDS, default_workers
from ontogeny.learning import _layout, frame_record
from sim.sensors import STOP, TICK, MotorCommand, wrap_angle

ETA_LEARN = 1.7e-5
"""Eq 10's eta for a KB without concepts, m^2: ``eval classify``'s calibrated threshold (Youden's J
over 14 kinds x 5 occasions, docs/results.md); the paper's 0.02 puts most kinds in one concept
on this project's normalisation of d. A KB's existing concepts keep their own eta."""
MAP_TURN = 0.8
"""rad/s: the turn on the spot that maps the room before anything else (one full turn)."""
INSPECT_SECONDS = 150.0
"""s an inspection may take at most (as ``eval classify``'s occasions)."""
EXPLORE_SHARE = 0.4
"""The explore phase's share of the minutes at most."""
QUIET_SECONDS = 30.0
"""s of exploring without a new object after which the explore phase ends."""
PLAY_SHARE = 0.15
"""The play phase's share of the minutes left after exploring."""
WORLD_PUSH_SHARE = 0.05
"""The push phase's share (in the world) of the minutes left after exploring."""
PUSH_TRIALS_PER_KIND = 14
"""The experimenter's push trials per kind the robot has met (each one push episode: 10 judged
episodes make a pushability record count, ``kb.pushability.MIN_PUSHES``)."""
PUSH_TRIAL_SHARE = 0.3
"""The push trials' share of the minutes left after exploring, at most."""
KNOWN = 0.6
"""m beyond an object's size within which a snapshot is of that object (object permanence)."""
MIN_NEW_SUPPORT = 6
"""Readings a new tracker's snapshot needs before the robot goes to inspect it."""
VISIT_SECONDS = 25.0
"""s a visit may spend getting to its object before it is given up."""
VISITS_IN_A_ROW = 3
"""Visits to one object before the robot goes on to the next (going between objects is the
cost: babbling at one object from three sides takes a third of the travel)."""
BABBLE_STEPS = 6
"""Babble steps at each object in the play phase."""
PUSH_TRIES = 3
"""Push tries per visit in the push phase (each 2 s of the push's command, then 1 s still)."""
TOUCH_SHARE = 0.7
"""The share of play visits that creep into contact before babbling (pushing needs contact)."""
TOUCH_DIST = 0.215
"""m: the dist percept at which the robot stops creeping (touching: about 0.2)."""

Say = Callable[[str], None]


class DevelopmentError(OntogenyError, ValueError):
    """Raised when a development cannot be run as asked (a recording for the simulator's phases)."""


@dataclass
class Known:
    """An object the robot knows: where it last saw it (map frame), how big, and what it is."""

    centre: tuple[float, float]
    size: float
    tracker: int
    shape: ShapeModel | None = None
    concept: int | None = None
    error: str = ""


def _go(pose: Any, target: tuple[float, float], reach: float = 0.08) -> MotorCommand | None:
    """Turn to ``target`` and drive there (None once within ``reach``)."""
    gap = math.hypot(target[0] - pose.x, target[1] - pose.y)
    if gap < reach:
        return None
    error = wrap_angle(math.atan2(target[1] - pose.y, target[0] - pose.x) - pose.theta)
    if abs(error) > math.radians(20.0):
        return MotorCommand(0.0, _clip(1.5 * error, 0.8))
    return MotorCommand(min(0.3, 1.5 * gap + 0.05), _clip(1.5 * error, 0.8))


def _face(pose: Any, target: tuple[float, float], offset: float = 0.0) -> MotorCommand | None:
    """Turn so that ``target`` lies ``offset`` rad to the left of ahead (None once within 4 deg)."""
    error = wrap_angle(math.atan2(target[1] - pose.y, target[0] - pose.x) - pose.theta - offset)
    if abs(error) < math.radians(4.0):
        return None
    return MotorCommand(0.0, _clip(1.5 * error, 0.8))


def _clip(value: float, limit: float) -> float:
    return max(-limit, min(limit, value))


class Visits:
    """A driver: go to the known objects in turn and do a few 1 s steps at each (play or push).

    At each visit: go to a point near the object on the side the robot comes from, turn to it
    (``offset`` off straight ahead), creep into contact when ``touch``, then give the visit's
    steps (``step(k)``: the command held for step k, None when the visit is done), each held for
    exactly 1 s (a babble step). In a touching visit the robot turns back to the object and
    creeps into contact again before each step that would not start touching it (pushing needs
    contact, which babbling loses in a step or two). The objects' centres follow what the robot
    sees (``Development.track``), never the simulator.
    """

    def __init__(
        self,
        known: list[Known],
        rng: np.random.Generator,
        plan: Callable[[Known, np.random.Generator], tuple[float, float, bool, Any]],
        dist_of: Callable[[Known], float | None],
        touch_dist: float = TOUCH_DIST,
        towards: tuple[float, float] | None = None,
    ) -> None:
        self.known = [k for k in known if k.concept is not None] or list(known)
        self.touch_dist = touch_dist
        self.towards = towards
        self.rng = rng
        self.plan = plan
        self.dist_of = dist_of
        self.order: list[int] = []
        self.visits = 0
        self.steps = 0
        self._start()

    def _start(self) -> None:
        if not self.order:
            self.order = [
                int(k)
                for k in self.rng.permutation(len(self.known))
                for _ in range(VISITS_IN_A_ROW)
            ]
        self.target = self.known[self.order.pop()]
        self.gap, self.offset, self.touch, self.step = self.plan(self.target, self.rng)
        self.state = "go"
        self.began: float | None = None
        self.stand: tuple[float, float] | None = None
        self.k = 0
        self.held: MotorCommand | None = None
        self.held_ticks = 0
        self.visits += 1

    def command(self, percepts: Percepts) -> MotorCommand:
        pose = percepts.pose
        t = percepts.t
        if self.began is None:
            self.began = t
        cx, cy = self.target.centre
        r = self.target.size + 0.2 + max(self.gap, 0.12)
        if self.stand is None:
            if self.towards is not None:  # stand where pushing moves it towards open floor
                away = math.atan2(cy - self.towards[1], cx - self.towards[0])
            else:  # the side the robot comes from
                away = math.atan2(pose.y - cy, pose.x - cx)
            self.stand = (cx + r * math.cos(away), cy + r * math.sin(away))
            self.side = away
        if self.state == "step":
            if self.held_ticks < round(1.0 / TICK):
                self.held_ticks += 1
                return self.held  # type: ignore[return-value]
            self.k += 1
            self.state = "next"
        if self.state in ("go", "face", "creep") and t - self.began > VISIT_SECONDS:
            self._start()
            return STOP
        if self.state == "go":
            near = math.dist((pose.x, pose.y), (cx, cy)) < self.target.size + 0.3
            here = math.atan2(pose.y - cy, pose.x - cx)
            turn = wrap_angle(self.side - here)
            target = self.stand
            if abs(turn) > math.radians(50.0):  # round the object, not through it
                ahead = here + math.copysign(math.radians(45.0), turn)
                target = (cx + (r + 0.3) * math.cos(ahead), cy + (r + 0.3) * math.sin(ahead))
                near = False
            move = None if near else _go(pose, target, 0.08 if target is self.stand else 0.2)
            if move is not None:
                return move
            self.state = "face"
        if self.state == "next":
            d = self.dist_of(self.target)
            far = d is None or d > self.touch_dist + 0.04
            self.state = "face" if self.touch and far else "ready"
            self.began = t
        if self.state == "face":
            move = _face(pose, (cx, cy), self.offset)
            if move is not None:
                return move
            self.state = "creep" if self.touch else "ready"
        if self.state == "creep":
            d = self.dist_of(self.target)
            if d is not None and d > self.touch_dist:
                return MotorCommand(0.1, 0.0)
            self.state = "ready"
        command = self.step(self.k)
        if command is None:
            self._start()
            return STOP
        self.steps += 1
        self.state, self.held, self.held_ticks = "step", command, 1
        return command


@dataclass
class Development:
    """One development (module doc) of ``experience`` into ``kb``; ``run()`` goes phase by phase."""

    kb: KnowledgeBase
    experience: Experience
    minutes: float
    scenario_ref: str
    say: Say = print
    every: int = 100
    known: list[Known] = field(default_factory=list)
    summary: dict[str, Any] = field(default_factory=dict)
    recognizer: Recognizer | None = None
    workers: int = field(default_factory=default_workers)
    """Processes the experimenter's trials run over (the results do not depend on it)."""
    progress: Callable[[str, int, int], None] | None = None
    """Called with (what, done, total) as the trials go."""
    _dist: dict[int, float] = field(default_factory=dict)
    _owner: dict[int, int] = field(default_factory=dict)
    """tracker -> index into ``known`` (the object the robot takes it for)."""

    def __post_init__(self) -> None:
        self.total = round(self.minutes * 60.0 / TICK)
        self.ticks = 0
        self.rng = np.random.default_rng(self.experience.seed)

    # -- the loop, recorded -------------------------------------------------------------------

    def _begin(self, phase: str, extra: dict[str, Any] | None = None) -> int:
        first = self.experience.first.scan
        params = {
            "phase": phase,
            "scenario": self.scenario_ref,
            "minutes": self.minutes,
            "frames": False,
            "babbling": phase in ("explore", "babble"),
            "n_beams": first.n,
            "laser": _layout(first),
            **(extra or {}),
        }
        return self.kb.begin_run(Run(self.experience.source, self.experience.seed, params))

    def _ticks(self, driver: Any, n: int, writer: Any) -> Iterator[tuple[Any, Percepts]]:
        """Run the loop ``n`` ticks with ``driver``, each tick recorded and tracked."""
        loop = self.experience.loop
        for frame, percepts in loop.run(driver, max(0, min(n, self.total - self.ticks))):
            writer.add_tick(percepts, frame=frame_record(frame, percepts, scan=False))
            self.ticks += 1
            self.track(percepts)
            yield frame, percepts

    def track(self, percepts: Percepts) -> None:
        """Follow the known objects in this tick's snapshots (object permanence, by position)."""
        if self.recognizer is not None:
            self.recognizer.observe(percepts)
        dists = {p.subject: p.value for p in percepts.percepts if p.name == "dist"}
        for snapshot in percepts.snapshots:
            tracker = snapshot.tracker
            if tracker is None:
                continue
            owner = self._owner.get(tracker)
            if owner is None and self.known:
                near = min(
                    range(len(self.known)),
                    key=lambda k: math.dist(snapshot.center, self.known[k].centre),
                )
                if (
                    math.dist(snapshot.center, self.known[near].centre)
                    <= self.known[near].size + KNOWN
                ):
                    owner = self._owner[tracker] = near
            if owner is not None:
                self.known[owner].centre = tuple(snapshot.center)  # type: ignore[assignment]
                if tracker in dists:
                    self._dist[owner] = float(dists[tracker])  # type: ignore[arg-type]

    def _dist_of(self, known: Known) -> float | None:
        return self._dist.get(self.known.index(known))

    def _close(self, writer: Any, run_id: int) -> None:
        last = self.experience.finish(self.ticks * TICK)
        if last is not None:
            writer.add_tick(last)
        writer.close(end_run=True)

    # -- the phases ---------------------------------------------------------------------------

    def run(self) -> dict[str, Any]:
        """Every phase in order; the summary of what was learned."""
        clock = time.perf_counter()
        self.explore()
        self.concepts()
        self.play()
        self.trials()
        self.actions()
        self.pushability()
        self.summary["scenario"] = self.scenario_ref
        self.summary["simulated_s"] = round(self.ticks * TICK, 1)
        self.summary["wall_s"] = round(time.perf_counter() - clock, 1)
        return self.summary

    def explore(self) -> None:
        """Phase 1: map the room, babble, inspect every new object, make its shape."""
        world = self.experience.world
        run_id = self._begin("explore")
        budget = round(EXPLORE_SHARE * self.total)
        babbler = Babbler(int(self.rng.integers(2**31)))
        truth: dict[int, Counter[str]] = {}
        self.say("map: one turn on the spot")
        with self.kb.writer(run_id, every=self.every) as writer:
            turn = Hold(MotorCommand(0.0, MAP_TURN))
            for _ in self._ticks(turn, round(2 * math.pi / MAP_TURN / TICK), writer):
                pass
            self.say("babble: until something the map does not explain appears")
            last_new = self.ticks
            while self.ticks < budget and self.ticks - last_new < QUIET_SECONDS / TICK:
                fresh = None
                for _frame, percepts in self._ticks(babbler, 1, writer):
                    fresh = self._new_object(percepts)
                if fresh is None:
                    if self.ticks >= self.total:
                        break
                    continue
                self.say(
                    f"inspect: tracker {fresh.tracker} at ({fresh.center[0]:.2f}, "
                    f"{fresh.center[1]:.2f}): circling it"
                )
                inspection = Inspection(target=fresh.tracker, trackers=[fresh.tracker])
                start = self.ticks
                for _frame, percepts in self._ticks(
                    inspection, round(INSPECT_SECONDS / TICK), writer
                ):
                    inspection.observe(percepts)
                    if world is not None:  # the experimenter's notes: which object it was
                        self._note_truth(world, percepts, inspection, truth)
                    if inspection.done:
                        break
                known = self._made(inspection)
                self.known.append(known)
                last_new = self.ticks
                made = f"shape of {known.shape.n_views} views" if known.shape else known.error
                self.say(
                    f"  {made} ({(self.ticks - start) * TICK:.0f} s, "
                    f"{len(inspection.views.views)} views kept)"
                )
            self._close(writer, run_id)
        center = free_space_center(self.experience.perception)
        if center is not None:
            self.kb.assert_places([Place("center", *center)])
        shaped = [k for k in self.known if k.shape is not None]
        ids = self.kb.assert_shapes(run_id, [k.shape.to_shape() for k in shaped]) if shaped else ()
        self._shape_ids = dict(zip([id(k) for k in shaped], ids, strict=True))
        kinds = {
            str(k.tracker): truth[k.tracker].most_common(1)[0][0]
            for k in shaped
            if truth.get(k.tracker)
        }
        self._truth_kinds = {int(t): k for t, k in kinds.items()}
        if world is not None:
            self.kb.note_run(run_id, {"truth": {"tracker_kinds": kinds, "source": "simulator"}})
        self.summary.update(
            explore_run=run_id,
            objects=len(self.known),
            shapes=[int(i) for i in ids],
            shape_failures=[k.error for k in self.known if k.shape is None],
            center=center,
        )
        self.say(
            f"explore: {len(self.known)} objects, {len(ids)} shapes, place center = {center} "
            f"(run {run_id}, committed)"
        )

    def _new_object(self, percepts: Percepts) -> Any:
        for snapshot in percepts.snapshots:
            if snapshot.tracker is None or len(snapshot.support) < MIN_NEW_SUPPORT:
                continue
            if snapshot.tracker in self._owner:
                continue
            return snapshot
        return None

    def _note_truth(
        self, world: Any, percepts: Percepts, inspection: Inspection, truth: dict
    ) -> None:
        mine = [s for s in percepts.snapshots if s.tracker == inspection.target]
        if not mine:
            return
        names = world.beam_objects()
        hit = Counter(names[i] for i in mine[0].support if names[i] is not None)
        if hit:
            name = hit.most_common(1)[0][0]
            kind = next(o.kind for o in self.experience.scenario.objects if o.name == name)
            truth.setdefault(inspection.trackers[0], Counter())[kind] += 1

    def _made(self, inspection: Inspection) -> Known:
        first = inspection.trackers[0]
        centre = inspection.views.centre or (math.nan, math.nan)
        for tracker in inspection.trackers:
            self._owner[tracker] = len(self.known)
        known = Known(centre, inspection.size, first)
        try:
            known.shape = consistent_shape(inspection.views.of_tracker(first))
        except ShapeError as failure:
            known.error = str(failure)
        return known

    def concepts(self) -> None:
        """Phase 2: Eq 10 over the new shapes, against the KB's concepts first."""
        old = [c for c in self.kb.concepts() if c.percept == "shape"]
        stored = {s.id: s for s in self.kb.shapes()}
        shapes: list[ShapeModel] = []
        learner_concepts = []
        eta = old[0].eta if old else ETA_LEARN
        # a KB whose concepts bound the inconsistency ratio (the ratio rule, calibrated by the
        # demo or eval classify --db) keeps it for its new concepts; Eq 10 alone otherwise
        rho = old[0].rho if old and old[0].rho is not None else math.inf
        for c in old:
            prototype = stored.get(c.prototype if isinstance(c.prototype, int) else c.prototype.id)
            if prototype is None:
                continue
            shapes.append(pack(prototype.views))
            learner_concepts.append(c)
        from grounding.shapes.concepts import ShapeConcept, ratio_of, stored_rho

        learner = ConceptLearner(
            eta, lambda i, j: distance(shapes[i], shapes[j]), rho=rho, ratio=ratio_of(shapes)
        )
        for k in range(len(shapes)):
            own = learner_concepts[k].rho
            learner.concepts.append(
                ShapeConcept(k, learner_concepts[k].eta, [], math.inf if own is None else own)
            )
        first_new = len(shapes)
        new_known = [k for k in self.known if k.shape is not None]
        for k in new_known:
            shapes.append(k.shape)  # type: ignore[arg-type]
        placed = [learner.add(i) for i in range(first_new, len(shapes))]
        shape_ids = [self._shape_ids[id(k)] for k in new_known]
        fresh = [c for c in learner.concepts[len(learner_concepts) :]]
        records = [
            Concept("shape", shape_ids[c.prototype - first_new], eta, rho=stored_rho(rho))
            for c in fresh
        ]
        new_ids = list(self.kb.assert_concepts(records)) if records else []
        concept_ids = [c.id for c in learner_concepts] + new_ids
        groups = [
            [(shape_ids[i - first_new], float(d)) for i, d in c.members if i >= first_new]
            for c in learner.concepts
        ]
        self.kb.assert_memberships(memberships(concept_ids, groups))
        joined = []
        for k, (index, d, is_new) in zip(new_known, placed, strict=True):
            k.concept = int(concept_ids[index])
            joined.append({"shape": shape_ids[new_known.index(k)], "concept": k.concept,
                           "new": is_new, "distance": d})  # fmt: skip
        self.summary.update(
            eta=eta, new_concepts=new_ids, memberships=joined, concepts_before=len(old)
        )
        self.say(
            f"concepts (Eq 10, eta {eta:g}): {len(new_ids)} new "
            f"({', '.join(str(i) for i in new_ids) or 'none'}), "
            f"{sum(not j['new'] for j in joined)} shapes joined existing ones (committed)"
        )

    def _shapes_for_recognition(self) -> dict[str, ShapeModel]:
        from planner.binding import centred

        wanted = {
            c.id: (c.prototype if isinstance(c.prototype, int) else c.prototype.id)
            for c in self.kb.concepts()
            if c.percept == "shape"
        }
        stored = {s.id: s for s in self.kb.shapes()}
        shapes = {}
        for cid, sid in wanted.items():
            try:
                shapes[str(cid)] = centred(pack(stored[sid].views).in_object_frame())
            except (ShapeError, KeyError):
                continue
        return shapes

    def _recognize(self) -> None:
        shapes = self._shapes_for_recognition()
        self.recognizer = Recognizer(shapes, self.experience.perception) if shapes else None

    def _concept_of(self, tracker: int) -> int | None:
        """The robot's concept of a tracker: that of the object it took the tracker for (by where
        it was: the inspected object's concept), else the recognizer's."""
        owner = self._owner.get(tracker)
        if owner is not None and self.known[owner].concept is not None:
            return self.known[owner].concept
        if self.recognizer is not None and tracker in self.recognizer.concept:
            return int(self.recognizer.concept[tracker])
        return None

    def play(self) -> None:
        """Phase 3: babble near each known object in turn (loc(tau) by Eq 14)."""
        self._play_run = None
        if not self.known:
            self.say("play: no object to play with (nothing appeared while exploring)")
            return
        self._recognize()
        run_id = self._begin("babble")
        self._play_run = run_id
        babbler = Babbler(int(self.rng.integers(2**31)))

        def plan(known: Known, rng: np.random.Generator) -> tuple[float, float, bool, Any]:
            touch = bool(rng.random() < TOUCH_SHARE)
            gap = 0.0 if touch else float(rng.uniform(0.05, 1.0))
            wide = rng.random() < 0.25
            offset = float(rng.uniform(-1.4, 1.4) if wide else rng.uniform(-0.44, 0.44))

            def step(k: int) -> MotorCommand | None:
                return babbler.at(float(k)) if k < BABBLE_STEPS else None

            return gap, offset, touch, step

        self._plan_shares()
        budget = self.ticks + self._play_ticks
        driver = Visits(self.known, self.rng, plan, self._dist_of)
        self.say(
            f"play: babbling at each object in turn for {max(0, budget - self.ticks) * TICK:.0f} s"
        )
        with self.kb.writer(run_id, every=self.every) as writer:
            for _ in self._ticks(driver, budget - self.ticks, writer):
                pass
            self._close(writer, run_id)
        self.summary["play_run"] = run_id
        self.summary["play_visits"] = driver.visits
        recognized = len(self.recognizer.concept) if self.recognizer else 0
        self.summary["play_recognized_trackers"] = recognized
        self.say(
            f"  {driver.visits} visits, {driver.steps} babble steps, {recognized} trackers "
            f"recognised as a concept (run {run_id}, committed)"
        )

    def _plan_shares(self) -> None:
        """Split the minutes left after exploring: play, the experimenter's babbling trials,
        the push trials, the push phase in the world."""
        if hasattr(self, "_play_ticks"):
            return
        left = max(0, self.total - self.ticks)
        kinds = max(1, len(set(self._met_kinds().values())))
        self._play_ticks = round(PLAY_SHARE * left)
        self._world_push_ticks = round(WORLD_PUSH_SHARE * left)
        per_trial = round(PUSH_SECONDS / TICK) + 1
        pushes = min(kinds * PUSH_TRIALS_PER_KIND, round(PUSH_TRIAL_SHARE * left) // per_trial)
        self._push_trials = pushes
        self._trial_ticks = max(
            0, left - self._play_ticks - self._world_push_ticks - pushes * per_trial
        )

    def _met_kinds(self) -> dict[int, str]:
        """The experimenter's notes: the kind of each object the robot inspected (the robot's
        concept -> kind), from the simulator (the experimenter's, never the robot's)."""
        notes = getattr(self, "_truth_kinds", {})
        return {
            int(k.concept): notes[k.tracker]
            for k in self.known
            if k.concept is not None and k.tracker in notes
        }

    def _trial_specs(self, n: int, push: tuple[float, float] | None) -> list[TrialSpec]:
        """``n`` trials with the kinds the robot has met in turn, in the scenario's room; their
        indices go on from the KB's earlier trials (a second learn gets new trials)."""
        kinds = sorted(set(self._met_kinds().values()))
        if not kinds or n <= 0:
            return []
        scenario = self.experience.scenario
        room = (float(scenario.width), float(scenario.height))
        phase = "push-trial" if push is not None else "babble"
        base = sum(
            1 for r in self.kb.runs() if r.params.get("phase") == phase and "trial" in r.params
        )
        offset = PUSH_INDEX if push is not None else 0
        return [
            TrialSpec(
                self.experience.seed,
                offset + base + k,
                PUSH_SECONDS if push is not None else TRIAL_SECONDS,
                kind=kinds[(base + k) % len(kinds)],
                push=push is not None,
                room=room,
                push_command=push,
            )  # fmt: skip
            for k in range(n)
        ]

    def _run_trials(self, specs: list[TrialSpec], what: str) -> list[tuple[int, TrialResult]]:
        """Run ``specs`` over the workers (results in the specs' order whatever their number),
        store each as a run of its own, return (run id, result) per trial."""
        shapes = self._shapes_for_recognition()
        stored: list[tuple[int, TrialResult]] = []
        if not specs or not shapes:
            return stored
        phase = "push-trial" if specs[0].push else "babble"
        work = partial(run_trial, shapes=shapes, record=True)
        self._progress(what, 0, len(specs))

        def keep(result: TrialResult) -> None:
            run_id = self._begin(
                phase,
                {
                    "trial": result.spec.index,
                    "babbling": not result.spec.push,
                    "experimenter": "between trials the experimenter puts an object the robot "
                    "has met in front of it (the robot never reads where)",
                    "tracker_concepts": {str(t): int(c) for t, c in result.tracker_concept.items()},
                    "truth": {"kind": result.kind,
                              "tracker_kinds": {str(t): k for t, k in result.tracker_kind.items()}},
                },
            )  # fmt: skip
            with self.kb.writer(run_id, every=10_000) as writer:
                for trackers, ended, snapshots, percepts, frame in result.ticks:
                    writer.add(
                        frame.t, trackers=trackers, ended=ended, snapshots=snapshots,
                        percepts=percepts, frame=frame,
                    )  # fmt: skip
                writer.close(end_run=True)
            self.ticks += round(result.simulated_s / TICK)
            stored.append((run_id, replace(result, ticks=())))
            self._progress(what, len(stored), len(specs))

        if self.workers <= 1:
            for spec in specs:
                keep(work(spec))
        else:
            with ProcessPoolExecutor(max_workers=self.workers) as pool:
                for result in pool.map(work, specs, chunksize=2):
                    keep(result)
        return stored

    def _progress(self, what: str, done: int, total: int) -> None:
        if self.progress is not None:
            self.progress(what, done, total)

    def trials(self) -> None:
        """Phase 3b: the experimenter's babbling trials (module doc)."""
        self._plan_shares()
        n = self._trial_ticks // (round(TRIAL_SECONDS / TICK) + 1)
        specs = self._trial_specs(n, None)
        self.summary["trial_runs"] = []
        if not specs:
            self.say("trials: no object the robot has a concept of, no trials")
            return
        kinds = Counter(s.kind for s in specs)
        self.say(
            f"trials: {len(specs)} babbling trials of {TRIAL_SECONDS:g} s over {self.workers} "
            f"processes; between trials the experimenter (not the robot) puts an object the robot "
            f"has met in front of it ({', '.join(f'{k} x{n}' for k, n in sorted(kinds.items()))}),"
            f" as the paper's experimenter changed the scene; the robot never reads where"
        )
        clock = time.perf_counter()
        stored = self._run_trials(specs, "babbling trials")
        self._trial_results = stored
        self.summary["trial_runs"] = [r for r, _ in stored]
        recognised = sum(bool(t.tracker_concept) for _, t in stored)
        self.say(
            f"  {len(stored)} trials ({sum(t.simulated_s for _, t in stored):.0f} simulated s, "
            f"{time.perf_counter() - clock:.0f} s wall), the object recognised as a concept in "
            f"{recognised}; each stored as a babbling run (committed)"
        )

    def actions(self) -> None:
        """Phase 4: the actions, from every babbling run of the KB."""
        runs = [
            r.id
            for r in self.kb.runs()
            if r.params.get("phase") == "babble" and r.id is not None and self._has_frames(r.id)
        ]
        self.summary["action_runs"] = runs
        if not runs:
            self.say("actions: no babbling run in the KB to learn from")
            self.summary["actions"] = []
            return
        config = LearningConfig()
        logs = [tick_log_from_kb(self.kb, run) for run in runs]
        steps = steps_from_logs(logs, config.hold)
        # a babble step is one the babbler could have drawn: the pre-wired skills' commands
        # (going to an object, turning to it, creeping into contact) are not babbling
        babbled = np.isin(steps.u[:, 0], DRIVES) & np.isin(steps.u[:, 1], TURNS)
        steps = steps.take(babbled)
        try:
            learning = learn_actions(steps, config)
        except ActionLearningError as failure:
            self.say(f"actions: none learned ({failure})")
            self.summary["actions"] = []
            return
        # the learning's own run: the planner plans with the newest learning's actions alone
        learned_in = self._begin(
            "actions", {"babbling": False, "learned_from": runs, "steps": learning.steps}
        )
        ids = self.kb.assert_actions([a.action for a in learning.actions], run_id=learned_in)
        self.kb.end_run(learned_in)
        self.summary["actions_run"] = learned_in
        self._learning = learning
        self._action_ids = ids
        self.summary["actions"] = [str(a.action) for a in learning.actions]
        self.summary["action_ids"] = list(ids)
        self.summary["dropped"] = [
            f"{d.percept} {d.behaviour}: {d.reason}" for d in learning.dropped
        ]
        self.say(
            f"actions: {len(ids)} learned from {len(runs)} babbling runs ({_runs(runs)}), "
            f"{learning.steps} steps (run {learned_in}, committed; the planner plans with the "
            f"newest learning's actions)"
        )

    def _has_frames(self, run_id: int) -> bool:
        ((n,),) = self.kb.query("SELECT count(*) FROM frames WHERE run_id = :r", {"r": run_id})[1]
        return n > 0

    def pushability(self) -> None:
        """Phase 5: the robot's own pushes, judged by the learned push action, per concept.

        The experimenter's push trials (the object put against the robot's front, the robot
        giving the push action's command: one episode each), then push tries in the world; every
        push episode of this development (play, babbling trials, push trials, push phase) is
        judged (``grounding.actions.pushability``) and counted per the robot's own concept of
        its tracker. Episodes that cannot tell (``judged`` False) or whose tracker the robot
        took for no concept are counted apart, not in the record.
        """
        learning = getattr(self, "_learning", None)
        push = learning.find("loc", Behaviour.DIR) if learning is not None else None
        self.summary["pushability"] = []
        if push is None or not self.known:
            self.say("pushability: no push action learned, nothing to judge")
            return
        law = push.action.control_law
        self._plan_shares()
        specs = self._trial_specs(self._push_trials, (law.drive, law.turn))
        if specs:
            self.say(
                f"push trials: {len(specs)} of {PUSH_SECONDS:g} s (the experimenter puts an "
                f"object the robot has met against its front; the robot gives the push "
                f"action's command, drive {law.drive:g} m/s, turn {law.turn:g} rad/s)"
            )
        pushed = self._run_trials(specs, "push trials")
        run_id = self._push_in_world(push, law)
        # every push episode of this development, keyed by the robot's concept of its tracker
        parts: list[tuple[Steps, list[int | None]]] = []
        for rid in [self.summary.get("play_run"), run_id]:
            if rid is None:
                continue
            steps = steps_from_log(tick_log_from_kb(self.kb, rid))
            parts.append((steps, [self._concept_of(int(t)) for t in steps.tracker.tolist()]))
        tally: dict[int | None, list[int]] = {}
        for steps, keys in parts:
            if len(steps):
                _count(tally, push_episodes(steps, push.action), keys)
        # a trial's one object (the experimenter put it there) keyed by all its views
        keying: Counter[str] = Counter(trials=0, right=0, wrong=0, undecided=0)
        truth: dict[str, list[int]] = {}
        kinds = self._met_kinds()
        for _rid, result in [*getattr(self, "_trial_results", []), *pushed]:
            steps = steps_from_log(result.log)
            if not len(steps):
                continue
            episodes = push_episodes(steps, push.action)
            if not len(episodes):
                continue
            pushed_trackers = sorted({int(steps.tracker[i]) for i in episodes.first.tolist()})
            verdict = decide(pool(result.tracker_views.get(t, {}) for t in pushed_trackers))
            key = None if verdict.concept is None else int(verdict.concept)
            _count(tally, episodes, [key] * len(steps))
            _count(truth, episodes, [result.kind] * len(steps))  # evaluation only
            keying["trials"] += 1
            keying[
                "undecided"
                if key is None
                else "right"
                if kinds.get(key) == result.kind
                else "wrong"
            ] += 1
        records = tuple(
            Pushability(int(c), row[1], row[2], "robot")
            for c, row in sorted((c, r) for c, r in tally.items() if c is not None)
        )
        push_id = self._action_ids[list(learning.actions).index(push)]
        self.kb.assert_pushability(records, run_id=run_id, action_id=push_id)
        # the experimenter's kinds, kept apart (source truth): evaluation only, never planned on
        self.kb.assert_pushability(
            tuple(Pushability(k, row[1], row[2], "truth") for k, row in sorted(truth.items())),
            run_id=run_id,
            action_id=push_id,
        )
        self.summary["push_trial_keying"] = dict(keying)
        if keying["trials"] and self.summary.get("actions_run") is not None:
            self.kb.note_run(
                self.summary["actions_run"],
                {"push_trial_keying": {**keying, "right_wrong_by": "truth (evaluation only)"}},
            )
        unkeyed = tally.get(None, [0, 0, 0])
        self.summary["push_run"] = run_id
        self.summary["push_trial_runs"] = [r for r, _ in pushed]
        self.summary["pushability"] = [
            {"concept": c, "episodes": row[0], "pushes": row[1], "moved": row[2],
             "unjudged": row[0] - row[1]}
            for c, row in sorted((c, r) for c, r in tally.items() if c is not None)
        ]  # fmt: skip
        self.summary["push_episodes_without_concept"] = unkeyed[0]
        self.say(
            "pushability (the robot's own push episodes, per its concept): "
            + (
                ", ".join(
                    f"concept {r['concept']} moved {r['moved']} of {r['pushes']} judged "
                    f"({r['unjudged']} unjudged)"
                    for r in self.summary["pushability"]
                )
                or "no push episode on a tracker the robot took for a concept"
            )
            + f"; {unkeyed[0]} episodes on trackers of no concept or undecided (committed)"
        )
        if keying["trials"]:
            self.say(
                f"  trials with push episodes keyed by all their views: {keying['trials']}, "
                f"{keying['undecided']} undecided (the next concept within x{KEY_MARGIN:g}); "
                f"by the experimenter's notes (evaluation only) {keying['right']} keyed right, "
                f"{keying['wrong']} wrong"
            )

    def _push_in_world(self, push: Any, law: Any) -> int | None:
        """Push tries at each object in the world (a run of its own); its id."""
        left = min(self._world_push_ticks, self.total - self.ticks)
        if left <= 0:
            return None
        command = MotorCommand(law.drive, law.turn)

        def plan(known: Known, rng: np.random.Generator) -> tuple[float, float, bool, Any]:
            def step(k: int) -> MotorCommand | None:
                if k >= 3 * PUSH_TRIES:
                    return None
                return command if k % 3 < 2 else STOP

            return 0.0, 0.0, True, step

        run_id = self._begin("push", {"babbling": False})
        # creep until the push's own context holds (its dist bound), as the planner would
        bounds = [
            c.value for c in push.action.context.constraints if c.percept == "dist" and c.op == "<="
        ]
        touch = min([TOUCH_DIST, *(b - 0.005 for b in bounds)])
        center = self.summary.get("center")
        driver = Visits(self.known, self.rng, plan, self._dist_of, touch_dist=touch, towards=center)
        self.say(f"push: {PUSH_TRIES} tries of the push action per visit, {left * TICK:.0f} s")
        with self.kb.writer(run_id, every=self.every) as writer:
            for _ in self._ticks(driver, left, writer):
                pass
            self._close(writer, run_id)
        return run_id


def _count(tally: dict[Any, list[int]], episodes: Any, keys: list[Any]) -> None:
    """Add the push episodes to ``tally`` (key -> episodes, judged, moved), each under its first
    sample's key."""
    for i, moved, judged in zip(
        episodes.first.tolist(), episodes.moved.tolist(), episodes.judged.tolist(), strict=True
    ):
        row = tally.setdefault(keys[i], [0, 0, 0])
        row[0] += 1
        row[1] += int(judged)
        row[2] += int(judged and moved)


def _runs(ids: list[int]) -> str:
    """Run ids, consecutive ones as a range: ``2, 5-67``."""
    parts: list[str] = []
    for i in sorted(ids):
        if parts and parts[-1][1] == i - 1:
            parts[-1][1] = i
        else:
            parts.append([i, i])  # type: ignore[arg-type]
    return ", ".join(f"{a}" if a == b else f"{a}-{b}" for a, b in parts) or "none"


def print_learned(
    console: Any, kb: KnowledgeBase, learned: dict[str, Any], out: Any, db: str
) -> None:
    """What one development learned, the picture of its new concepts' shapes, and what to do next."""
    from ontogeny.pictures.shapes import save_shapes

    concepts = {c.id: c for c in kb.concepts()}
    stored = {s.id: s for s in kb.shapes()}
    new = learned.get("new_concepts", [])
    console.rule("learned")
    console.print(
        f"{learned.get('simulated_s', 0):.0f} simulated s in {learned.get('wall_s', 0):.0f} s; "
        f"knowledge base {db}"
    )
    if new:
        shapes = {}
        for cid in new:
            prototype = stored[concepts[cid].prototype]  # type: ignore[index]
            shapes[f"concept {cid}"] = [pack(prototype.views).in_object_frame()]
        picture = save_shapes(shapes, out / "learn-concepts.png")
        console.print(
            f"new concepts: {', '.join(str(c) for c in new)} (their shapes: {picture})",
            highlight=False,
        )
    joined = [m for m in learned.get("memberships", []) if not m["new"]]
    for m in joined:
        console.print(f"shape {m['shape']} joined concept {m['concept']} (d = {m['distance']:.2g})")
    if not new and not joined:
        console.print("no concept: no object's shape was made")
    actions = learned.get("actions", [])
    console.print(
        f"actions ({len(actions)}, from babbling runs {_runs(learned.get('action_runs', []))}):"
    )
    for k, text in enumerate(actions, start=1):
        console.print(
            f"  {k}. " + "\n     ".join(str(text).splitlines()), highlight=False, markup=False
        )
    for line in learned.get("dropped", []):
        console.print(f"  [dim]not learned: {line}[/]", highlight=False)
    rows = learned.get("pushability", [])
    if rows:
        console.print("pushability (the robot's own push episodes per concept, this learn):")
        for row in rows:
            record = next(
                (
                    r
                    for r in kb.pushability()
                    if r.subject == row["concept"] and r.source == "robot"
                ),
                None,
            )
            if record is None or record.pushes < MIN_PUSHES:
                said = f"undecided: fewer than {MIN_PUSHES} judged pushes"
            else:
                said = record.refusal() or "pushable"
            console.print(
                f"  concept {row['concept']}: moved {row['moved']} of {row['pushes']} judged "
                f"episodes, {row['unjudged']} unjudged (all learns: {said})",
                highlight=False,
            )
    first = new[0] if new else (joined[0]["concept"] if joined else "ID")
    console.print(
        "next:\n"
        f"  ontogeny label {first} NAME --db {db}      # name a concept (or: ontogeny label "
        f"--from-truth --db {db})\n"
        f'  ontogeny goal "place NAME at center" --db {db} --scenario '
        f"{learned.get('scenario', 'SCENARIO')}",
        highlight=False,
    )


def truth_labels(kb: KnowledgeBase) -> tuple[list[tuple[int, str, str]], list[str]]:
    """The experimenter's names for the KB's shape concepts from the simulator's truth.

    Each concept is named for the true kind of most of its member shapes' tracked objects (the
    notes ``learn`` kept of each inspected tracker, in the scenario its run records); a kind's
    second concept is ``kind-2``, and so on. Returns (concept, name, why) per named concept and
    the reasons the others could not be named.
    """
    kind_of: dict[int, str] = {}
    scenario_of: dict[int, str] = {}
    for run in kb.runs():
        notes = (run.params.get("truth") or {}).get("tracker_kinds") or {}
        if run.id is None:
            continue
        for shape in kb.shapes(run.id):
            if shape.id is None:
                continue
            scenario_of[shape.id] = str(run.params.get("scenario") or run.source)
            if str(shape.tracker) in notes:
                kind_of[shape.id] = str(notes[str(shape.tracker)])
    named: list[tuple[int, str, str]] = []
    missing: list[str] = []
    used: Counter[str] = Counter()
    for concept in sorted((c for c in kb.concepts() if c.percept == "shape"), key=lambda c: c.id):
        members = [
            m.shape if isinstance(m.shape, int) else m.shape.id for m in kb.memberships(concept.id)
        ]
        kinds = Counter(kind_of[s] for s in members if s in kind_of)
        if not kinds:
            where = sorted({scenario_of.get(s, "?") for s in members})
            missing.append(
                f"concept {concept.id}: none of its {len(members)} shapes has a recorded true "
                f"kind (learned in {', '.join(where)}: a recording, or not by `ontogeny learn`)"
            )
            continue
        kind, votes = kinds.most_common(1)[0]
        used[kind] += 1
        name = kind if used[kind] == 1 else f"{kind}-{used[kind]}"
        scenes = ", ".join(sorted({scenario_of[s] for s in members if s in kind_of}))
        named.append(
            (
                int(concept.id),
                name,
                f"{votes} of {len(members)} shapes were of a {kind} in {scenes}",
            )  # type: ignore[arg-type]
        )
    return named, missing


@contextmanager
def console_progress(console: Any) -> Iterator[Callable[[str, int, int], None]]:
    """A ``Development.progress`` that shows a bar per trial batch on ``console``."""
    from ontogeny.demo_stages import progress_bar

    with progress_bar(console) as bar:
        tasks: dict[str, Any] = {}

        def show(what: str, done: int, total: int) -> None:
            if what not in tasks:
                tasks[what] = bar.add_task(what, total=total)
            bar.update(tasks[what], completed=done)

        yield show
