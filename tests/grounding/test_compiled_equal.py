"""The compiled kernels made faster give the same bits: the whole pipeline, with its inlined
per-point and per-cell helpers and its borrowed arrays, against babbling trials' tick records
pinned on main before them (``test_digest`` pins a longer run's percept series).
"""

from __future__ import annotations

import numpy as np
import pytest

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


EQ14_DIGEST = "970c8749eb6b1d294b56106c7062a5b33500ed2551894d822de0a52882a002a2"
"""One babbling trial's tick record with loc(tau) by Eq 14 (seed 0, trial 0, 6 s, the shapes of
two kinds), and the concept each tracker was followed as, recorded on main before the kernels
borrowed their arrays (813ae15: 5998a9fa...), and pinned again when the recognizer's one-view
match came to search harder (``grounding.shapes.recognition.match_view``; with its former
search the old digest is reproduced, so the kernels did not change)."""


@pytest.mark.slow
def test_borrowed_arrays_keep_an_eq14_trial_bit_identical(monkeypatch: pytest.MonkeyPatch):
    """The scan matchers, the information, the shape search and the covariance made faster
    (``grounding.localization.borrowed``, the 3 x 3 adjugate) give an Eq 14 trial's record bit for bit as
    main did before them: poses, percepts, Eq 14's locs and the trackers' concepts."""
    import hashlib

    from ontogeny.experiments import action_trials
    from ontogeny.experiments.action_trials import TrialSpec, run_trial
    from ontogeny.experiments.occasions import run_occasion
    from planner.binding import centred

    shapes = {}
    for kind in ("box-medium", "crate"):
        occasion = run_occasion(kind, 0, action_trials.SHAPE_SEED, pose_seconds=0.0)
        shapes[kind] = centred(occasion.shape.in_object_frame())
    monkeypatch.setattr(action_trials, "learn_kind_shapes", lambda: shapes)
    result = run_trial(TrialSpec(0, 0, 6.0))
    h = hashlib.sha256()
    for name in ("t", "pose", "obs_angle", "obs_dist", "obs_loc", "obs_tracker", "drive", "turn"):
        h.update(np.asarray(getattr(result.log, name), dtype=np.float64).round(9).tobytes())
    h.update(repr(sorted(result.tracker_concept.items())).encode())
    assert (len(result.log), int(result.log.eq14().sum())) == (61, 5)
    assert result.tracker_concept == {1: "box-medium"}
    assert h.hexdigest() == EQ14_DIGEST


def test_the_stepwise_snapshot_rules_give_the_fused_pass_record(monkeypatch: pytest.MonkeyPatch):
    """``find_snapshots`` on a map without ``clear_view`` takes the rules one kernel call at a
    time, not ``_snapshot_pass``: forced onto that path with the same map, the pinned trial's
    record is the same bit for bit, so the two paths cannot drift apart."""
    import builtins
    import hashlib

    from grounding.objects import snapshots
    from ontogeny.experiments.action_trials import TrialSpec, run_trial

    fused = []
    real_fused = snapshots._fused

    def counted(*args):
        fused.append(1)
        return real_fused(*args)

    def no_clear_view(obj: object, name: str) -> bool:
        return name != "clear_view" and builtins.hasattr(obj, name)

    monkeypatch.setattr(snapshots, "_fused", counted)
    monkeypatch.setattr(snapshots, "hasattr", no_clear_view, raising=False)
    result = run_trial(TrialSpec(3, 1, 4.0, 0.0, "snapshot-centre"))
    assert not fused  # every tick took the stepwise rules
    h = hashlib.sha256()
    for name in ("t", "pose", "obs_angle", "obs_dist", "obs_loc", "obs_tracker", "drive", "turn"):
        h.update(np.asarray(getattr(result.log, name), dtype=np.float64).round(9).tobytes())
    assert h.hexdigest() == TRIAL_DIGEST
