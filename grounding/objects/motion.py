"""Moving readings: endpoints in space that one of the last few scans saw clear along its beams.

The map's ever-clear mark finds an object that moves into space the map has seen clear with high
confidence. Space it has not seen so yet (a robot driving into new ground, a person walking where
the robot has not looked) needs another witness: the last few scans themselves. A reading is
*moving* when, seen from where an earlier scan (one of the last ``scans``) was taken, its endpoint
lies inside that scan's field of view and at least ``margin + range_margin * r`` in front of the
shortest of that scan's readings around its bearing (the two beams that bracket the bearing and
``neighbours`` more on each side): the earlier beams passed through the spot, so something is
there now that was not then. A static wall is never in front of an earlier reading of itself,
and the neighbours keep an edge that an earlier beam grazed past from counting.

An earlier no-return saw the space clear up to ``no_return_range`` (as a costmap's
``raytrace_range`` with ``inf_is_valid``, and as the map's ``GridConfig.no_return_range``; 0: it
says nothing).
Readings with an occupied map cell within ``margin_cells`` cells are never moving (an object
standing against a wall is left to the map's test), nor those in a 3 x 3 of cells one of which
recently reflected more than ``max_reflection`` of the beams that observed it: a chair
leg thinner than the gap between two beams is missed by one scan and hit by the next, although
it never moved, while the floor a person walks onto reflects nothing.

A reading is *receding* when its beam, within ``recede_reach`` short of its endpoint (but more than
``recede_margin`` short), crossed a cell the map held occupied and has lately (within
``recede_ticks`` updates) seen clear with high confidence (``OccupancyGrid.vacated``): what the map
held there has moved away from the laser, and the reading just behind the place it left is on it.
A box present from the start, pushed by the robot, is the case: its near face recedes into cells
of its own that were never seen clear, so it never moves into space seen clear; without this its
readings stay static and the map keeps it, pushed along cell by cell. Receding readings are dynamic
whatever the map holds around them (but a reading on a cell the map has held occupied for long,
``recede_hold``, is never receding: the wall the object was pushed against; nor one on a cell the
map held occupied already while it held the place left, ``GridConfig.vacated_after`` updates before
that was vacated: a surface that stood behind it all along, which early in a run, before any cell
is held for ``recede_hold``, let the wall behind a round bin's worn edge cell recede in
``random(4)``), and the map lets go of their cells (``OccupancyGrid.release``),
so the object stays dynamic once it stops. The rest of the object's face (its neighbours in the
scan, on the same surface, within ``recede_reach``, not on long-held cells) recedes with it.
An object moved while out of view left its place long before it is seen again (a place no beam
crossed since is vacated by the robot's body standing in it: ``grounding.map.footprint``, an object
the robot backed into): past a place
vacated within ``recede_unseen_ticks`` updates and ``recede_unseen_reach`` short of the endpoint,
a reading recedes when the map held nothing around its endpoint then
(``grounding.objects.unseen_floor.unmapped_since``).

A push shorter than the map's clearing margin (a static beam clears its ray only up to
``hit_margin`` plus a grazing term short of its endpoint: 12.5 cm at normal incidence) is not seen
by that: the beams that watch the push at close range wear the object's old face below occupied,
but the new face a cell or two behind keeps reflecting, so the old cells never pass the vacated
mark's quiet 3 x 3, and once the face stands still the beams stop short of them. A reading *went
through* a surface the map held (``through_readings``) when its beam crossed, more than
``through_margin`` (the cell's centre; well above the sensor's noise and a pose error) and less
than ``through_reach`` short of its endpoint, and more than ``through_offset`` in front of the
surface this scan sees there (the line through the neighbouring endpoints: a beam grazing a wall
seen a few centimetres off, as a long corridor's localization leaves it, runs through the wall's
old cells far short of its endpoint; 3 cm, as the bin's face that its 0.1 m push moved 4 cm
along its normal), its range at most ``through_range``, a cell that was made occupied at least
``through_held`` updates ago and is not occupied now, that reflected many beams once
(``through_reflected``: a surface stood there, not a stray reading) and now lets most of them pass
(``through_reflection``: a thin leg keeps reflecting), and its endpoint's cell was made occupied at
least ``through_held`` updates after the crossed one, or not at all (not the back of a thick
wall). What the map held there moved away from the laser, by a few centimetres or more. Only
runs of ``through_least`` consecutive such beams count (a face; three readings on a filing
cabinet behind where a pushed can had stood did, in ``random(4)``), and only while the pose is
certain (``through_sigma``: pushing into a wall with its wheels slipping, ``random(3)``'s robot
saw the wall 5 cm off, its covariance twice the usual). The map lets go of the crossed cells and
of the cells around the endpoint made occupied after them. (Crossing the line of a cell still occupied, the same rule made 0.55 % of
loop5's readings dynamic, against 0.21 %.)

A push of a few centimetres leaves the old face's cells occupied for good: the beams on the new
face stop within their clearing margin of them, so nothing wears them down, and the rule above
never fires (a box pushed 4.6 or 6.6 cm was never tracked). So a still-occupied cell counts too
when the face behind it is new to the map (``through_fresh``: its cell made occupied within the
last second, or holding under a quarter of the crossed cell's endpoints: the stray hits of noise
behind a face), measured not by the cell's centre but by where its endpoints lay (their mean, on
the beam within half a cell, more than ``through_offset`` in front of the reading). The crossed
cell's age is what ties it to time: held at least ``through_held`` updates, with a face behind it
that the map has only just seen. loop5's dynamic share stays 0.21 %.

What is tracked stays dynamic: ``held_readings`` holds the readings within a live tracker's last
circle (grown by ``hold_margin``) dynamic, unless they lie on the map: by an occupied cell,
within ``hold_surface`` of the map's surface there (its patch's line, or the nearest occupied
cell's endpoints' mean), or, by none, by a cell that keeps reflecting (as above). A tracked
object pushed against a wall has readings beside the wall's cells; the tracker predicts its
object there, and those readings stay its tracker's unless they lie on the wall itself
(``corridor``, seed 1: the bin pushed against the north wall was untracked for 32 s, its face
absorbed beside the wall). An object the recent scans caught arriving where the map has not yet
seen clear with high confidence (far off, beyond the map's dense range) would otherwise join the
static map once it stands still: its readings would be static from the next second on, and its
tracker would end.

Nor does what is tracked enter the map (``keep_tracked_out``, applied by the pipeline): the readings
within a live tracker's circle that are not dynamic (by an occupied cell, or in cells never seen
clear: the far side of an object) are not integrated as hits either. Otherwise those hits made
cells occupied, the readings beside them then failed the margin test and were integrated too, and
an object watched for long from a few metres was absorbed into the static map cell by cell.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from grounding.map.surfaces import surface_of
from grounding.objects.motion_config import MotionConfig
from grounding.objects.through import ray_arguments, through_readings  # noqa: F401  (re-exported)
from grounding.objects.unseen_floor import unmapped_since
from sim.sensors import Pose


@numba.njit(cache=True, inline="always")
def _near_the_map(x, y, log_odds, reflect, max_reflection, threshold, xmin, ymin, res,
                  margin_cells):  # fmt: skip
    """Whether the point (x, y) lies by an occupied cell of the map (within ``margin_cells``), or
    by a cell that keeps reflecting some of the beams that cross it (a thin leg that falls between
    beams is not free space that something moved into)."""
    nx, ny = log_odds.shape
    i = int(math.floor((x - xmin) / res))
    j = int(math.floor((y - ymin) / res))
    for ii in range(max(0, i - margin_cells), min(nx, i + margin_cells + 1)):
        for jj in range(max(0, j - margin_cells), min(ny, j + margin_cells + 1)):
            if log_odds[ii, jj] > threshold:
                return True
    for ii in range(max(0, i - 1), min(nx, i + 2)):
        for jj in range(max(0, j - 1), min(ny, j + 2)):
            if reflect[ii, jj, 0] > max_reflection * reflect[ii, jj, 1]:
                return True
    return False


@numba.njit(cache=True)
def _moving(
    points,
    ranges,
    range_max,
    skip,
    past_poses,
    past_ranges,
    count,
    angle_min,
    increment,
    margin,
    range_margin,
    neighbours,
    no_return_range,
    log_odds,
    reflect,
    max_reflection,
    threshold,
    xmin,
    ymin,
    res,
    margin_cells,
):
    n = ranges.shape[0]
    m = past_ranges.shape[1]
    out = np.zeros(n, dtype=np.bool_)
    for b in range(n):
        if skip[b] or not (0.0 < ranges[b] < range_max):
            continue
        if _near_the_map(points[b, 0], points[b, 1], log_odds, reflect, max_reflection,
                         threshold, xmin, ymin, res, margin_cells):  # fmt: skip
            continue
        for k in range(count):
            px = past_poses[k, 0]
            py = past_poses[k, 1]
            dx = points[b, 0] - px
            dy = points[b, 1] - py
            r = math.hypot(dx, dy)
            if r <= 0.0:
                continue
            bearing = math.atan2(dy, dx) - past_poses[k, 2]
            bearing = (bearing + math.pi) % (2.0 * math.pi) - math.pi
            f = (bearing - angle_min) / increment
            if f < 0.0 or f > m - 1:
                continue
            lo = int(math.floor(f)) - neighbours
            hi = int(math.floor(f)) + 1 + neighbours
            shortest = 1e300
            for q in range(max(lo, 0), min(hi, m - 1) + 1):
                seen = past_ranges[k, q]
                if not (0.0 < seen < range_max):
                    seen = no_return_range  # a no-return: clear up to this, or nothing
                if seen < shortest:
                    shortest = seen
            if r < shortest - margin - range_margin * r:
                out[b] = True
                break
    return out


@numba.njit(cache=True)
def _off_the_surface(x, y, view, reflect, max_reflection, margin_cells, tol):
    """Whether the point (x, y), by an occupied cell of the map, lies more than ``tol`` off the
    map's surface there (the patch of its cell, ``grounding.map.surfaces``: along its normal; or,
    where the patch is no line, from the mean of each occupied cell's endpoints); a point by no
    occupied cell must also lie by no cell that keeps reflecting (a thin leg, as
    ``_near_the_map``)."""
    log_odds = view.log_odds
    nx, ny = log_odds.shape
    i = int(math.floor((x - view.xmin) / view.res))
    j = int(math.floor((y - view.ymin) / view.res))
    if i < 0 or j < 0 or i >= nx or j >= ny:
        return True
    near = False
    for ii in range(max(0, i - margin_cells), min(nx, i + margin_cells + 1)):
        for jj in range(max(0, j - margin_cells), min(ny, j + margin_cells + 1)):
            if log_odds[ii, jj] > view.occ_thr:
                near = True
    if not near:
        for ii in range(max(0, i - 1), min(nx, i + 2)):
            for jj in range(max(0, j - 1), min(ny, j + 2)):
                if reflect[ii, jj, 0] > max_reflection * reflect[ii, jj, 1]:
                    return False
        return True
    mu, mv, nxx, nyy = surface_of(view, i, j)
    if math.isnan(mu):
        return False  # occupied cells around, but not of its cell's patch: the map's
    if nxx != 0.0 or nyy != 0.0:  # a line: how far off it, along its normal
        dx = x - (view.xmin + i * view.res + mu)
        dy = y - (view.ymin + j * view.res + mv)
        return abs(dx * nxx + dy * nyy) > tol
    # no line (a corner, a curved face): how far from the nearest occupied cell's endpoints
    moments = view.moments
    for ii in range(max(0, i - 1), min(nx, i + 2)):
        for jj in range(max(0, j - 1), min(ny, j + 2)):
            c = moments[ii, jj, 0]
            if c > 0.0 and log_odds[ii, jj] > view.occ_thr:
                dx = x - (view.xmin + ii * view.res + moments[ii, jj, 1] / c)
                dy = y - (view.ymin + jj * view.res + moments[ii, jj, 2] / c)
                if dx * dx + dy * dy <= tol * tol:
                    return False
    return True


@numba.njit(cache=True)
def _held(points, ranges, range_max, circles, view, reflect, max_reflection, margin_cells, tol):
    n = ranges.shape[0]
    out = np.zeros(n, dtype=np.bool_)
    for b in range(n):
        if not (0.0 < ranges[b] < range_max):
            continue
        inside = False
        for c in range(circles.shape[0]):
            dx = points[b, 0] - circles[c, 0]
            dy = points[b, 1] - circles[c, 1]
            if dx * dx + dy * dy <= circles[c, 2] * circles[c, 2]:
                inside = True
                break
        if not inside:
            continue
        if tol < 0.0:
            out[b] = not _near_the_map(points[b, 0], points[b, 1], view.log_odds, reflect,
                                       max_reflection, view.occ_thr, view.xmin, view.ymin,
                                       view.res, margin_cells)  # fmt: skip
        else:
            out[b] = _off_the_surface(points[b, 0], points[b, 1], view, reflect, max_reflection,
                                      margin_cells, tol)  # fmt: skip
    return out


def held_readings(
    points: np.ndarray,
    ranges: np.ndarray,
    range_max: float,
    circles: np.ndarray,
    grid: object,
    config: MotionConfig | None = None,
) -> np.ndarray:
    """Which readings lie where a live tracker's object was a tick ago: bool[n].

    Args:
        points: the readings' endpoints in the map frame, (n, 2), m.
        ranges: float64[n], m.
        range_max: the no-return reading, m.
        circles: (k, 3) ``cx, cy, r`` of the live trackers' last snapshots, m (the radius
            already grown by ``config.hold_margin``).
        grid: the map; readings near an occupied or reflecting cell are not held.
        config: the settings (``margin_cells``, ``max_reflection``).
    """
    c = config if config is not None else MotionConfig()
    n = ranges.shape[0]
    if len(circles) == 0:
        return np.zeros(n, dtype=np.bool_)
    return _held(
        np.ascontiguousarray(points, dtype=np.float64),
        np.ascontiguousarray(ranges, dtype=np.float64),
        float(range_max),
        np.ascontiguousarray(circles, dtype=np.float64).reshape(-1, 3),
        grid.surface_view(),  # type: ignore[attr-defined]
        grid.reflections,  # type: ignore[attr-defined]
        float(c.max_reflection),
        int(c.margin_cells),
        float(c.hold_surface),
    )


@numba.njit(cache=True)
def _receding(x, y, points, ranges, range_max, skip, vacated, since, now, ticks, hold, xmin,
              ymin, res, near, far, gap, least, log_odds, occ_thr, unseen_ticks,
              unseen_far, held_before):  # fmt: skip
    n = ranges.shape[0]
    nx, ny = vacated.shape
    out = np.zeros(n, dtype=np.bool_)
    step = 0.5 * res
    for b in range(n):
        r = ranges[b]
        if skip[b] or not (0.0 < r < range_max) or r <= near:
            continue
        ie = int(math.floor((points[b, 0] - xmin) / res))
        je = int(math.floor((points[b, 1] - ymin) / res))
        end_since = 0
        if 0 <= ie < nx and 0 <= je < ny:
            end_since = since[ie, je]
        if end_since > 0 and now - end_since > hold:
            continue  # held occupied for long: a wall behind the place the object left
        ux = (points[b, 0] - x) / r
        uy = (points[b, 1] - y) / r
        s = max(r - far, 0.0)
        while s <= r - near:
            i = int(math.floor((x + s * ux - xmin) / res))
            j = int(math.floor((y + s * uy - ymin) / res))
            if not (0 <= i < nx and 0 <= j < ny) or vacated[i, j] <= 0:
                s += step
                continue
            if 0 < end_since <= vacated[i, j] - held_before:
                # held while the place left was: a surface behind it all along (early in a
                # run no cell is held for ``hold`` yet: random(4)'s wall behind a worn bin edge)
                s += step
                continue
            age = now - vacated[i, j]
            if age < ticks or (
                age < unseen_ticks
                and r - s <= unseen_far
                and unmapped_since(ie, je, log_odds, since, occ_thr, vacated[i, j])
            ):  # lately; or long ago, near, with the map knowing nothing where the reading ends
                # the place left must lie clear of this scan's surface around the beam: a wall
                # seen a cell off (a pose error) leaves a vacated row right beside itself
                cx = xmin + (i + 0.5) * res
                cy = ymin + (j + 0.5) * res
                apart = True
                for q in range(max(b - 3, 0), min(b + 4, n)):
                    if 0.0 < ranges[q] < range_max and (
                        math.hypot(points[q, 0] - cx, points[q, 1] - cy) < near
                    ):
                        apart = False
                        break
                if apart:
                    out[b] = True
                    break
            s += step
    # a lone beam past a vacated cell is no face (noise, a cell at the edge of a wall): at least
    # ``least`` of the beams within two of it must recede too
    found = out.copy()
    for b in range(n):
        if found[b]:
            count = 0
            for q in range(max(b - 2, 0), min(b + 3, n)):
                count += found[q]
            out[b] = count >= least
    # the rest of the object's face: neighbouring readings on the same surface (endpoints within
    # ``gap`` of the next, within ``far`` of the receding one) not on long-held map cells
    seeds = np.flatnonzero(out)
    for q in range(seeds.shape[0]):
        b0 = seeds[q]
        for direction in (-1, 1):
            prev = b0
            b = b0 + direction
            while 0 <= b < n:
                if skip[b] or not (0.0 < ranges[b] < range_max):
                    break
                if math.hypot(points[b, 0] - points[prev, 0], points[b, 1] - points[prev, 1]) > gap:
                    break
                if math.hypot(points[b, 0] - points[b0, 0], points[b, 1] - points[b0, 1]) > far:
                    break
                ie = int(math.floor((points[b, 0] - xmin) / res))
                je = int(math.floor((points[b, 1] - ymin) / res))
                if (
                    0 <= ie < nx
                    and 0 <= je < ny
                    and since[ie, je] > 0
                    and now - since[ie, je] > hold
                ):
                    break
                out[b] = True
                prev = b
                b += direction
    return out


def receding_readings(
    pose: Pose,
    points: np.ndarray,
    ranges: np.ndarray,
    range_max: float,
    grid: object,
    config: MotionConfig | None = None,
    skip: np.ndarray | None = None,
    ask_young: bool = False,
) -> np.ndarray:
    """Which readings lie just behind a place the map held occupied and lately saw clear: bool[n].

    Args:
        pose: the laser's pose in the map frame.
        points: the readings' endpoints in the map frame, (n, 2), m.
        ranges: float64[n], m.
        range_max: the no-return reading, m.
        grid: the map (``OccupancyGrid``: its ``vacated`` stamps and ``n_updates``; its log-odds
            and ever-clear mark tell floor never seen).
        config: ``recede_reach``, ``recede_margin``, ``recede_ticks``, ``recede_unseen_ticks``.
        skip: readings already known dynamic, not asked again.
        ask_young: run the kernel even while no cell can be vacated yet (the answer is the
            same; ``grounding.jit.warm_up`` loads the kernel so).
    """
    c = config if config is not None else MotionConfig()
    n = ranges.shape[0]
    if c.recede_reach <= c.recede_margin or c.recede_ticks <= 0:
        return np.zeros(n, dtype=np.bool_)
    if not (ask_young or grid.may_be_vacated):  # type: ignore[attr-defined]
        return np.zeros(n, dtype=np.bool_)  # no cell vacated yet: nothing recedes
    xmin, ymin = grid.origin  # type: ignore[attr-defined]
    return _receding(
        *ray_arguments(pose, points, ranges, range_max, skip),
        grid.vacated,  # type: ignore[attr-defined]
        grid.occupied_since,  # type: ignore[attr-defined]
        int(grid.n_updates),  # type: ignore[attr-defined]
        int(c.recede_ticks),
        int(c.recede_hold),
        float(xmin),
        float(ymin),
        float(grid.resolution),  # type: ignore[attr-defined]
        float(c.recede_margin),
        float(c.recede_reach),
        float(c.recede_gap),
        int(c.recede_least),
        grid.log_odds,  # type: ignore[attr-defined]
        float(grid.config.occupied_threshold),  # type: ignore[attr-defined]
        int(c.recede_unseen_ticks),
        float(c.recede_unseen_reach),
        int(grid.config.vacated_after),  # type: ignore[attr-defined]
    )


def within_circles(points: np.ndarray, circles: np.ndarray) -> np.ndarray:
    """Which points (n, 2) lie within one of the circles ((k, 3) ``cx, cy, r``): bool[n]."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    c = np.asarray(circles, dtype=np.float64).reshape(-1, 3)
    if len(c) == 0 or len(pts) == 0:
        return np.zeros(len(pts), dtype=np.bool_)
    return _within(np.ascontiguousarray(pts), np.ascontiguousarray(c))


@numba.njit(cache=True)
def _within(points, circles):
    """``within_circles``' loop: dx^2 + dy^2 <= r^2, the same arithmetic as numpy's."""
    n = points.shape[0]
    out = np.zeros(n, dtype=np.bool_)
    for b in range(n):
        for c in range(circles.shape[0]):
            dx = points[b, 0] - circles[c, 0]
            dy = points[b, 1] - circles[c, 1]
            if dx * dx + dy * dy <= circles[c, 2] * circles[c, 2]:
                out[b] = True
                break
    return out


def _map_test(grid: object, c: object) -> tuple:
    """The arguments of ``_near_the_map`` for this grid and these settings, in its order."""
    xmin, ymin = grid.origin  # type: ignore[attr-defined]
    return (
        grid.log_odds,  # type: ignore[attr-defined]
        grid.reflections,  # type: ignore[attr-defined]
        float(c.max_reflection),  # type: ignore[attr-defined]
        float(grid.config.occupied_threshold),  # type: ignore[attr-defined]
        float(xmin),
        float(ymin),
        float(grid.resolution),  # type: ignore[attr-defined]
        int(c.margin_cells),  # type: ignore[attr-defined]
    )


class RecentScans:
    """The last few scans, in the map frame, to find readings that moved into space they saw clear.

    Args:
        config: how many scans are kept and how far in front an endpoint must lie.

    ``moving`` asks the kept scans about a new one; ``push`` keeps the new one (after the map has
    taken it), dropping the oldest.
    """

    def __init__(self, config: MotionConfig | None = None) -> None:
        self.config = config if config is not None else MotionConfig()
        self._poses = np.zeros((self.config.scans, 3))
        self._ranges: np.ndarray | None = None
        self._range_max = math.inf
        self._count = 0
        self._next = 0
        self.last_moving = np.zeros(0, dtype=np.bool_)
        """The readings the last ``moving`` call found moving."""
        self.last_receding = np.zeros(0, dtype=np.bool_)
        """The readings the last scan found receding (``receding_readings``; set by
        ``grounding.objects.snapshots.find_snapshots``)."""
        self.last_through: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        """What ``through_readings`` found in the last scan (set by ``find_snapshots``)."""
        self.pass_constants: tuple[tuple[object, object], tuple] | None = None
        """``find_snapshots``' compiled pass's settings, with the snapshot and map settings
        they were read from (``grounding.objects.snapshots._pass_constants``)."""

    def moving(
        self,
        points: np.ndarray,
        ranges: np.ndarray,
        bearings: np.ndarray,
        range_max: float,
        grid: object,
        skip: np.ndarray | None = None,
    ) -> np.ndarray:
        """Which readings lie in space one of the kept scans saw clear: bool[n].

        Args:
            points: the readings' endpoints in the map frame, (n, 2), m.
            ranges: float64[n], m (no-returns read ``range_max`` or more).
            bearings: float64[n], rad about the heading, evenly spaced (as the kept scans').
            range_max: the scan's no-return reading, m.
            grid: the map (a ``grounding.map.occupancy.OccupancyGrid``): endpoints near an occupied
                or a reflecting cell are not moving.
            skip: readings already known dynamic, not asked again.
        """
        n = ranges.shape[0]
        if self._count == 0 or self._ranges is None or self._ranges.shape[1] != n or n < 2:
            self.last_moving = np.zeros(n, dtype=np.bool_)
            return self.last_moving
        c = self.config
        self.last_moving = _moving(
            np.ascontiguousarray(points, dtype=np.float64),
            np.ascontiguousarray(ranges, dtype=np.float64),
            float(min(range_max, self._range_max)),
            np.zeros(n, dtype=np.bool_) if skip is None else np.ascontiguousarray(skip),
            self._poses,
            self._ranges,
            self._count,
            float(bearings[0]),
            float(bearings[1] - bearings[0]),
            float(c.margin),
            float(c.range_margin),
            int(c.neighbours),
            float(c.no_return_range),
            *_map_test(grid, c),
        )
        return self.last_moving

    def moving_arguments(
        self, n: int, bearings: np.ndarray, range_max: float
    ) -> tuple[float, np.ndarray, np.ndarray, int, float, float] | None:
        """What ``moving``'s kernel takes of the kept scans for a scan of ``n`` readings (its
        range_max, the kept poses and ranges, their count, the first bearing and the
        increment), or None when ``moving`` would find none (no scan kept, another layout)."""
        if self._count == 0 or self._ranges is None or self._ranges.shape[1] != n or n < 2:
            return None
        return (
            float(min(range_max, self._range_max)),
            self._poses,
            self._ranges,
            self._count,
            float(bearings[0]),
            float(bearings[1] - bearings[0]),
        )

    def push(self, pose: Pose, ranges: np.ndarray, range_max: float) -> None:
        """Keep one scan taken at ``pose`` (the oldest kept one is dropped)."""
        size = self.config.scans
        if size == 0:
            return
        ranges = np.asarray(ranges, dtype=np.float64)
        if self._ranges is None or self._ranges.shape[1] != ranges.shape[0]:
            self._ranges = np.zeros((size, ranges.shape[0]))
            self._count = self._next = 0
        k = self._next
        self._poses[k] = (float(pose[0]), float(pose[1]), float(pose[2]))
        self._ranges[k] = ranges
        self._range_max = float(range_max)
        self._next = (k + 1) % size
        self._count = min(self._count + 1, size)
