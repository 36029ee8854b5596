"""The dynamic-reading rules' settings (``MotionConfig``); the rules are ``grounding.objects.motion``'s.

Its own module, below the rules (``grounding.objects.motion``) and the went-through test
(``grounding.objects.through``), which both read it.
"""

from __future__ import annotations

from dataclasses import dataclass

from kb.errors import ConfigurationError

__all__ = ["MotionConfig"]


@dataclass(frozen=True)
class MotionConfig:
    """How moving readings are found.

    Args:
        scans: how many earlier scans are kept and asked (0 turns the test off).
        margin: m; an endpoint must lie this far in front of the earlier readings, plus
            ``range_margin`` per metre of its range from the earlier pose.
        range_margin: see ``margin``.
        neighbours: beams on each side of the bracketing pair whose readings count too.
        no_return_range: m; an earlier no-return saw the space clear up to this (0: it says
            nothing).
        margin_cells: an endpoint with an occupied map cell within this many cells is static.
        max_reflection: an endpoint in a 3 x 3 of map cells one of which recently reflected
            more than this share of the beams that observed it is static (1 turns it off).
        hold_margin: m; a reading within a live tracker's last circle grown by this is held
            dynamic (``held_readings``; a negative value turns it off).
        hold_untracked: hold the last tick's snapshots that started no tracker too (off: in
            clutter, a stray reading's neighbourhood grew into phantom trackers).
        hold_surface: m; a held reading by an occupied map cell is held all the same when it
            lies more than this off the map's surface there (the cell's patch: a tracked object
            pushed against a wall, its readings beside the wall's cells, stays its tracker's);
            a negative value holds none by an occupied cell (any occupied cell within
            ``margin_cells`` makes a reading static).
        recede_reach: m; a reading is receding when its beam crossed a lately vacated map cell
            less than this short of its endpoint (0 turns the test off) ...
        recede_margin: m; ... and more than this short of it;
        recede_ticks: ... vacated within this many map updates;
        recede_unseen_ticks: ... or this many (a tracker's ``out_of_view_ticks``; 0: off), within
            ``recede_unseen_reach`` (m), where the map held nothing by the endpoint then;
        recede_hold: but never when its endpoint's cell has been held occupied for more than
            this many map updates (a wall behind the place a pushed object left: the object's
            face recedes into cells its own readings made occupied a moment ago), and the map
            lets go of no such cell (``OccupancyGrid.release``).
        recede_gap: m; the readings next to a receding one in scan order, each within this of
            the last and within ``recede_reach`` of it, are receding too (the rest of the face
            of the object that moved), up to the first on a long-held cell.
        recede_least: a beam past a vacated cell recedes only when at least this many of the
            five beams around it (itself included) do (a lone one is noise, or a wall's edge).
        keep_tracked_out: readings within a live tracker's circle (grown by ``hold_margin``)
            are never integrated into the map as hits (``within_circles``).
        other_side_least: readings on floor the map knows nothing of within the reach of a live
            tracker out of view, in runs of at least this many beams, are dynamic: its object
            seen from another side (``grounding.objects.unseen_floor.other_side``; 0 turns it off).
        through_margin: m; a reading went through a surface the map held when its beam
            crossed a cell the map held occupied and has lost since, more than this short of
            its endpoint (the cell's centre) ...
        through_reach: m; ... and less than this (0 turns the test off; ``through_readings``),
        through_offset: m; ... and more than this in front of the surface this scan sees at the
            endpoint (the line through the neighbouring endpoints);
        through_range: m; only readings up to this range are asked (farther, a heading error
            moves a surface by more than the margins);
        through_least: ... in runs of at least this many consecutive beams (a face);
        through_sigma: m; ... and only while the pose estimate's position deviation (the root
            of its covariance's trace) is at most this (``find_snapshots``' ``pose_sigma``): a
            robot pushing into a wall, its wheels slipping, sees the wall a few centimetres off.
        through_held: ... a cell made occupied at least this many map updates ago, with the
            endpoint's cell made occupied at least this many updates after it (or not at all);
        through_reflection: ... that recently reflected at most this share of the beams that
            observed it (a thin leg keeps reflecting) ...
        through_reflected: ... and whose (forgetting) count of reflected beams is still at
            least this (a surface stood there, not a stray reading; ``GridConfig``).
        through_fresh: a reading may go through a long-held surface the map still holds
            when its endpoint's cell is new to the map: made occupied at most this many updates
            ago, or holding under a quarter of the endpoints the crossed cell holds (a few
            stray hits behind a face); the crossed cell's endpoints' mean must then lie on the
            beam (within half a cell) more than ``through_offset`` in front of the reading
            (0 turns this off: only surfaces the map has lost count).
    """

    scans: int = 10
    margin: float = 0.15
    range_margin: float = 0.02
    neighbours: int = 1
    no_return_range: float = 7.0
    margin_cells: int = 1
    max_reflection: float = 0.1
    hold_margin: float = 0.25
    hold_untracked: bool = False
    hold_surface: float = 0.03
    recede_reach: float = 0.4
    recede_margin: float = 0.1
    recede_ticks: int = 30
    recede_unseen_ticks: int = 600
    recede_unseen_reach: float = 0.3
    recede_hold: int = 100
    recede_gap: float = 0.06
    recede_least: int = 3
    keep_tracked_out: bool = True
    other_side_least: int = 2
    through_margin: float = 0.06
    through_reach: float = 0.3
    through_offset: float = 0.03
    through_range: float = 2.0
    through_least: int = 5
    through_sigma: float = 0.015
    through_held: int = 60
    through_reflection: float = 0.5
    through_reflected: float = 3.0
    through_fresh: int = 10

    def __post_init__(self) -> None:
        if self.scans < 0:
            raise ConfigurationError(f"scans must be >= 0, actual value: {self.scans}")
        if not (self.margin >= 0 and self.range_margin >= 0 and self.no_return_range >= 0):
            raise ConfigurationError(
                "margin, range_margin and no_return_range must be >= 0, actual values: "
                f"{self.margin}, {self.range_margin}, {self.no_return_range}"
            )
        if not (
            self.recede_reach >= 0
            and self.recede_margin >= 0
            and self.recede_ticks >= 0
            and self.recede_hold >= 0
            and self.recede_unseen_ticks >= 0
            and self.recede_unseen_reach >= 0
        ):
            raise ConfigurationError(
                "recede_reach, recede_margin, recede_ticks, recede_hold, recede_unseen_ticks and "
                f"recede_unseen_reach must be >= 0, actual values: {self.recede_reach}, "
                f"{self.recede_margin}, {self.recede_ticks}, {self.recede_hold}, "
                f"{self.recede_unseen_ticks}, {self.recede_unseen_reach}"
            )
        through = (self.through_margin, self.through_reach, self.through_offset,
                   self.through_range, self.through_held, self.through_sigma)  # fmt: skip
        if not all(v >= 0 for v in through):
            raise ConfigurationError(
                "through_margin, through_reach, through_offset, through_range, through_held and "
                f"through_sigma must be >= 0, actual values: {through}"
            )
        if not (0.0 <= self.through_reflection <= 1.0 and self.through_reflected >= 0):
            raise ConfigurationError(
                "through_reflection must be in [0, 1] and through_reflected >= 0, actual values: "
                f"{self.through_reflection}, {self.through_reflected}"
            )
        if self.through_fresh < 0:
            raise ConfigurationError(
                f"through_fresh must be >= 0, actual value: {self.through_fresh}"
            )
        if self.neighbours < 0 or self.margin_cells < 0:
            raise ConfigurationError(
                "neighbours and margin_cells must be >= 0, actual values: "
                f"{self.neighbours}, {self.margin_cells}"
            )
