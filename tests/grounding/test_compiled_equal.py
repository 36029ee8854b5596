"""The compiled kernels made faster give the same bits as the rules they compute.

``within_circles`` against its numpy reference on many random point sets (edges included: a
point on a circle's rim, empty sets); and the whole pipeline, with its inlined per-point and
per-cell helpers, against a babbling trial's tick record pinned on main before them
(``test_digest`` pins a longer run's percept series).
"""

from __future__ import annotations

import numpy as np

from grounding.motion import within_circles, within_circles_reference


def test_within_circles_equals_its_reference():
    rng = np.random.default_rng(5)
    for _ in range(300):
        n = int(rng.integers(0, 60))
        k = int(rng.integers(0, 5))
        points = rng.uniform(-2.0, 2.0, (n, 2)).round(int(rng.integers(1, 4)))
        circles = np.column_stack(
            (rng.uniform(-2.0, 2.0, (k, 2)).round(1), rng.uniform(0.0, 1.0, k).round(1))
        )
        got = within_circles(points, circles)
        assert got.dtype == np.bool_
        assert got.tolist() == within_circles_reference(points, circles).tolist()


def test_within_circles_rim_and_nan():
    points = np.array([[0.3, 0.4], [np.nan, 0.0], [0.30000001, 0.4]])
    circles = np.array([[0.0, 0.0, 0.5]])
    assert within_circles(points, circles).tolist() == [True, False, False]
    assert (
        within_circles(points, circles).tolist()
        == within_circles_reference(points, circles).tolist()
    )


TRIAL_DIGEST = "13618f132fd1e3031480ac47462399c01d24da93d668ab0c6ea3e3229e363910"
"""One babbling trial's tick record (seed 3, trial 1, 4 s, loc(tau) from the snapshot circle),
recorded on main before the kernels' helpers were inlined (174c274)."""


def test_inlined_helpers_keep_a_trial_bit_identical():
    """A babbling trial's tick record is the one main recorded before the per-point and per-cell
    helpers were inlined into the map's, the matcher's and the shape search's kernels, and
    before the map stage shared its endpoints: poses, angles, dists, locs, commands."""
    import hashlib

    from ontogeny.experiments.action_trials import TrialSpec, run_trial

    result = run_trial(TrialSpec(3, 1, 4.0, 0.0, "snapshot-centre"))
    h = hashlib.sha256()
    for name in ("t", "pose", "obs_angle", "obs_dist", "obs_loc", "obs_tracker", "drive", "turn"):
        h.update(np.asarray(getattr(result.log, name), dtype=np.float64).round(9).tobytes())
    assert (len(result.log), len(result.log.obs_tick)) == (41, 31)
    assert h.hexdigest() == TRIAL_DIGEST
