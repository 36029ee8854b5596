"""grounding.jit: the warm-up reaches every kernel a run uses, so timed runs include no compilation."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np

from grounding.jit import loaded_kernels, warm_up, warm_up_frames
from grounding.pipeline import Perception
from grounding.scan import ScanSpec
from sim.sensors import Pose

ROOT = Path(__file__).resolve().parents[2]


def test_warm_up_frames_show_an_object_in_a_clear_room() -> None:
    spec = ScanSpec(768, -np.radians(135), np.radians(270) / 767, 0.05, 11.0)
    frames = warm_up_frames(spec)
    assert all(f.scan.n == 768 and spec.same(f.scan) for f in frames)
    perception = Perception(Pose(0.0, 0.0, 0.0))
    seen = [perception.update(f) for f in frames]
    assert not seen[len(frames) // 2 - 1].trackers  # the room alone: nothing dynamic
    last = seen[-1]
    assert [s.tracker for s in last.snapshots] == [1]  # the object: one tracker, with percepts
    assert {p.name for p in last.percepts if p.subject == 1} == {"supp", "angle", "dist"}
    assert abs(last.of(1)["angle"] - 90.0) < 1e-9  # straight ahead


def test_loaded_kernels_counts_new_specialisations() -> None:
    warm_up()
    before = loaded_kernels()
    assert before > 0
    from grounding.objects.snapshots import min_enclosing_circle

    min_enclosing_circle(np.zeros((3, 2)))  # already loaded by the warm-up
    assert loaded_kernels() == before


def test_a_run_after_the_warm_up_loads_nothing_more() -> None:
    # In a fresh process (this one has loaded everything already): the warm-up loads the
    # kernels, and 20 s of babbling with a wide laser, an object placed, loads none after it.
    script = textwrap.dedent(
        """
        import json, math
        from grounding.jit import loaded_kernels, warm_up
        from grounding.scan import ScanSpec
        from ontogeny.experience import Experience
        from sim.lidar import LidarConfig
        lidar = LidarConfig(n_beams=768, angle_min=-math.radians(135),
                            angle_increment=math.radians(270) / 767, range_max=11.0)
        spec = ScanSpec(768, lidar.angle_min, lidar.angle_increment, lidar.range_min, 11.0)
        loaded = warm_up(spec)
        before = loaded_kernels()
        experience = Experience.in_world("recycle-bin", world_options={"lidar": lidar})
        trackers = set()
        for _frame, percepts, _truth in experience.run(20.0):
            trackers.update(t.id for t in percepts.trackers)
        print(json.dumps({"loaded": loaded, "after": loaded_kernels() - before,
                          "trackers": len(trackers)}))
        """
    )
    done = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, cwd=ROOT, check=True
    )
    result = json.loads(done.stdout)
    assert result["loaded"] >= 10  # every kernel of the pipeline, loaded by the warm-up
    assert result["trackers"] >= 1  # the run reached snapshots, trackers and percepts
    assert result["after"] == 0


def test_the_warm_up_reaches_the_kernels_a_run_meets_late() -> None:
    # a tracker out of view is first met far into a run (its object turned away from or
    # hidden): the warm-up loads its kernel too, so a timed run after it loads none
    script = textwrap.dedent(
        """
        import json
        import numpy as np
        from grounding.jit import loaded_kernels, warm_up
        from grounding.pipeline import Perception
        from grounding.objects.unseen_floor import near_trackers
        from sim.sensors import Pose
        warm_up()
        before = loaded_kernels()
        grid = Perception(Pose(0.0, 0.0, 0.0)).grid
        ranges = np.full(5, 2.0)
        points = np.column_stack((ranges, np.linspace(-0.2, 0.2, 5)))
        near_trackers(points, ranges, 8.0, np.array([[2.0, 0.0, 0.5]]), grid)
        print(json.dumps({"after": loaded_kernels() - before}))
        """
    )
    done = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, cwd=ROOT, check=True
    )
    assert json.loads(done.stdout)["after"] == 0
