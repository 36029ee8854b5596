"""Perception against the simulator's ground truth: detection, identity, percepts (issue 3).

Default noise and seeds. The runs are shared by module-scoped fixtures so that each scenario is
simulated once.
"""

from __future__ import annotations

import math

import pytest

from grounding.pipeline import PerceptionConfig
from grounding.scan import ScanSpec
from kb.ontology import EndReason
from ontogeny.experiments.perception import MIN_BEAMS, run_perception
from sim.lidar import LidarConfig
from sim.scenario import scenario_from_dict

# The experimenter at work: objects placed, removed and moved around the robot while it babbles.
EXPERIMENTER = {
    "description": "objects placed, removed and moved near the babbling robot",
    "room": {"width": 6.0, "height": 4.0},
    "robot": {"x": 1.5, "y": 2.0, "theta": 0.0},
    "objects": [
        {"name": "bin", "kind": "recycle-bin", "x": 3.0, "y": 2.0, "theta": 0.0, "present": False},
        {"name": "can", "kind": "trash-can", "x": 2.7, "y": 3.1, "theta": 0.0, "present": False},
        {"name": "box", "kind": "box-small", "x": 2.8, "y": 0.9, "theta": 0.5, "present": False},
        {"name": "tri", "kind": "triangle", "x": 0.5, "y": 1.0, "theta": 0.0, "present": False},
    ],
    "events": [
        {"t": 6.0, "action": "place", "object": "bin"},
        {"t": 9.0, "action": "place", "object": "can"},
        {"t": 12.0, "action": "place", "object": "box"},
        {"t": 20.0, "action": "remove", "object": "bin"},
        {"t": 24.0, "action": "move", "object": "can", "x": 3.3, "y": 2.2, "theta": 0.0},
        {"t": 30.0, "action": "place", "object": "bin", "x": 2.4, "y": 1.5, "theta": 1.0},
        {"t": 36.0, "action": "remove", "object": "box"},
        {"t": 40.0, "action": "place", "object": "tri"},
        {"t": 46.0, "action": "remove", "object": "can"},
    ],
}


@pytest.fixture(scope="module")
def recycle_bin():
    return run_perception("recycle-bin", 120.0)


@pytest.fixture(scope="module")
def experimenter():
    truths: list[tuple[dict[str, bool], dict[str, int]]] = []

    def on_tick(k, percepts, truth):
        counts: dict[str, int] = {}
        for name in truth.beam_object:
            if name is not None:
                counts[name] = counts.get(name, 0) + 1
        truths.append(({n: o.present for n, o in truth.objects.items()}, counts))

    scenario = scenario_from_dict(EXPERIMENTER, "experimenter")
    run = run_perception(scenario, 60.0, keep_frames=True, on_tick=on_tick)
    return run, truths


def test_recycle_bin_detection_identity_and_percepts(recycle_bin) -> None:
    score = recycle_bin.score
    assert score.placements == 1
    assert score.placement_latency_max_ticks <= 2
    assert score.detection_pairs > 100  # the bin is in view for many ticks: not vacuous
    assert score.detection_recall >= 0.99
    assert score.id_switches == 0
    assert score.spurious_trackers == 0
    assert score.angle_within_1deg_share >= 0.95
    assert score.dist_within_2cm_share >= 0.95


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 2, 3, 4, 5, 6])
def test_one_bin_one_tracker_per_view_over_ten_minutes(seed: int) -> None:
    # Ten minutes of babbling around the bin, the robot often touching it and turning beside it
    # at the edge of its view (seed 5 at 533 s: the part in view jumped along the bin).
    run = run_perception("recycle-bin", 600.0, seed=seed)
    score = run.score
    assert score.detection_pairs > 1000
    assert score.detection_recall >= 0.99
    assert score.placements == 0 or score.placement_latency_max_ticks <= 2
    assert score.spurious_trackers == 0
    assert score.id_switches == 0
    # One object: a tracker of it never ends in a split or a merge.
    reasons = {t.end_reason for t in run.trackers}
    assert reasons <= {EndReason.NO_SUCCESSOR, EndReason.END_OF_RUN}, reasons


def test_experimenter_placements_are_found_within_two_ticks(experimenter) -> None:
    run, _ = experimenter
    score = run.score
    assert score.placements >= 3, "the scenario must place objects in view to test anything"
    assert run.scorer.missed_placements == []
    assert max(run.scorer.latencies) <= 2
    assert score.detection_recall >= 0.99
    assert score.spurious_trackers == 0
    assert score.id_switches == 0
    assert score.angle_within_1deg_share >= 0.95
    assert score.dist_within_2cm_share >= 0.95


def test_trackers_end_when_their_object_leaves_view_or_is_removed(experimenter) -> None:
    run, truths = experimenter
    owner = {t: name for name, ts in run.scorer.object_trackers.items() for t in ts}
    moved = {
        (e["object"], round(e["t"] / 0.1) + d)
        for e in EXPERIMENTER["events"]
        if e["action"] == "move"
        for d in range(3)
    }
    ended = 0
    for k, percepts in enumerate(run.frames):
        for tracker in percepts.ended:
            name = owner.get(tracker.id)
            if name is None:
                continue
            ended += 1
            assert tracker.end_reason is EndReason.NO_SUCCESSOR, tracker
            if (name, k) in moved:
                continue  # the experimenter moved it elsewhere: its old circle has no successor
            # Its object is gone from view now, and was at the tick before (the grace).
            for j in (k - 1, k):
                present, counts = truths[j]
                assert not present[name] or counts.get(name, 0) < MIN_BEAMS, (tracker, j)
    assert ended >= 3
    # Each removal of a tracked object ended its tracker within the grace (two ticks).
    removals = [e for e in EXPERIMENTER["events"] if e["action"] in ("remove", "move")]
    checked = 0
    for event in removals:
        k = round(event["t"] / 0.1)
        name = event["object"]
        before = run.frames[k - 1]
        mine = [s.tracker for s in before.snapshots if owner.get(s.tracker) == name]
        if not mine:
            continue  # not in view when removed
        ends = {t.id for p in run.frames[k : k + 3] for t in p.ended}
        assert set(mine) <= ends, event
        checked += 1
    assert checked >= 2


def test_empty_room_has_no_spurious_trackers() -> None:
    run = run_perception("empty-room", 1000.0)
    assert run.score.ticks >= 10_000
    # Under 1 per 10,000 scans: over 10,000 scans that is none at all.
    assert run.score.trackers_total == 0
    assert run.dynamic_readings == 0


def test_same_seed_same_run_bit_for_bit() -> None:
    a = run_perception("recycle-bin", 15.0, seed=4, keep_frames=True)
    b = run_perception("recycle-bin", 15.0, seed=4, keep_frames=True)
    assert a.estimated.tobytes() == b.estimated.tobytes()
    assert a.trackers == b.trackers and len(a.trackers) >= 1
    assert [p.percepts for p in a.frames] == [p.percepts for p in b.frames]
    c = run_perception("recycle-bin", 15.0, seed=5)
    assert c.estimated.tobytes() != a.estimated.tobytes()


def test_percepts_are_scored_along_the_scans_own_bearings() -> None:
    # Another laser layout than the default 181 one-degree beams: 241 beams, 0.75 degrees apart.
    # The true dist is cast along the frame's bearings; an assumed layout would cast past the bin.
    n, step = 241, math.radians(0.75)
    layout = {"n_beams": n, "angle_min": -step * (n - 1) / 2, "angle_increment": step}
    run = run_perception(
        "recycle-bin",
        30.0,
        config=PerceptionConfig(scan=ScanSpec(**layout)),
        world_options={"lidar": LidarConfig(**layout)},
    )
    score = run.score
    assert score.detection_pairs > 100
    assert score.detection_recall >= 0.99
    assert score.dist_within_2cm_share >= 0.95
    assert score.angle_within_1deg_share >= 0.95


def test_a_wide_laser_works_with_its_layout_from_the_first_scan() -> None:
    # 768 beams over 270 degrees, 11 m: no config names the layout; the first scan gives it.
    n = 768
    wide = LidarConfig(
        n_beams=n,
        angle_min=-math.radians(135),
        angle_increment=math.radians(270) / (n - 1),
        range_min=0.05,
        range_max=11.0,
    )
    run = run_perception("recycle-bin", 30.0, world_options={"lidar": wide}, keep_frames=True)
    spec = run.perception.spec
    assert (spec.n_beams, spec.range_max) == (n, 11.0)
    assert spec.angle_degrees(0) == pytest.approx(-45.0)
    score = run.score
    assert score.detection_pairs > 100
    assert score.detection_recall >= 0.99
    assert score.dist_within_2cm_share >= 0.95
    # angle is the bearing in degrees (90 ahead), not a beam index: checked against truth
    assert score.angle_within_1deg_share >= 0.95
    angles = [p.value for f in run.frames for p in f.percepts if p.name == "angle"]
    supports = [p.value for f in run.frames for p in f.percepts if p.name == "supp"]
    assert angles and max(max(s) for s in supports) < n
    for angle, support in zip(angles, supports, strict=True):
        assert angle == pytest.approx(spec.angle_degrees(sum(support) / len(support)))
