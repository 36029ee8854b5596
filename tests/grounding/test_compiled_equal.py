"""The compiled kernels made faster give the same bits: the whole pipeline, with its inlined
per-point and per-cell helpers, against a babbling trial's tick record pinned on main before
them (``test_digest`` pins a longer run's percept series).
"""

from __future__ import annotations

import numpy as np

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
