"""Localization: the robot's loc(rho) and head(rho), by matching each scan against the map.

The robot starts knowing its pose in the room frame (as a robot given its start on a map). Each tick
the pose is predicted from the odometry delta since the last frame, carried into the estimate's
frame, and refined by Gauss-Newton on the map's likelihood field (the distance from each reading's
endpoint to the nearest occupied cell) with Cauchy weights, so that readings the map does not
explain (objects, people) barely pull. A weak prior towards the prediction keeps the estimate
where the scan says nothing (a long corridor). When the refined fit is poor (odometry slipped a
lot, the view changed), a correlative search around the prediction finds the basin first.

Pushing and being blocked: the odometry prior's spread grows with the tick's motion, so odometry
holds where the scan is silent. What the robot pushes moves with it: while odometry says the robot
moves ahead, readings within ``near_range`` pin the pose only across that motion (a pushed box's
face says nothing true about the motion along the push; a wall the robot slides along still pins
the robot to it). When nearly all readings are near (a corner), they are all matched at full
weight: a blocked robot is then the likelier story, and the far structure cannot tell.

Where the scan constrains only some directions (a long corridor: the side walls pin the robot
across it and in heading, nothing along it), the match's say along the rest is where the map's
earlier endpoints happen to lie, which pulls the estimate back towards the poses they were seen
from: the estimate keeps odometry's prediction along a direction whose information is below
``min_information`` (``grounding.localization.constraint``), says so in ``weak_direction``, and its
``covariance`` (the inverse of the match's information plus the prior's, plus the ``drift``
odometry added along it since the scan last pinned it) is wide along it. That
information counts only readings on lines the scan's own neighbours agree with: a fresh map's
point-like patches, and the tilted patches of a wall seen at a grazing angle from one place,
would otherwise make a corridor look constrained along its length. Along the weak direction the
robot's motion is odometry's, with two corrections of its model: a turn in place reads no
translation (``turn_translation``), and a robot touching a wall that refuses its motion across
slides along it slower than its wheels turn (``motion_along``; ``blocked`` says how much).

What the map holds along the weak direction was itself mapped from the estimate: an end wall first
seen while odometry had drifted along the corridor lies where the drifted estimate put it. So the
map weights each endpoint by the drift it was seen with and keeps that drift as the surface's
spread (``GridConfig.pinned_sigma``, ``grounding.map.surfaces.patch_spread``); the match prefers the
best-known surfaces facing the drift's direction (``grounding.localization.matching.least_spread``), so an end
wall seen again is found where a better-known pose first mapped it, not mapped anew where the
drifted one puts it; and once the scan pins the pose again, ``drift`` is the spread of the surfaces
that pinned it (``grounding.localization.constraint.scan_constraint``), not 0. Below a map cell's resolution
(``res^2 / 12``) it counts as none.

Only the sensor stream is used: scans, odometry and the map built from them. The matchers are in
``grounding.localization.matching``; poses compose by ``sim.sensors.Pose``'s SE(2) algebra.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from grounding.localization.constraint import covariance, scan_constraint, weak_direction
from grounding.localization.matching import (
    GaussNewton,
    Prior,
    ScanPoints,
    beam_trig,
    correlative_search,
    match_field,
    match_surfaces,
    scan_points,
)
from grounding.map.static_map import FieldView, StaticMap, SurfaceView
from kb.errors import ConfigurationError, PerceptionError
from sim.sensors import Odometry, Pose, wrap_angle

__all__ = [
    "Localizer",
    "LocalizerConfig",
    "motion_along",
]


@dataclass(frozen=True)
class LocalizerConfig:
    """How scans are matched against the map.

    Args:
        near_range: readings closer than this are near, m: what touches the robot may be
            what it is pushing, which moves with it. While odometry says the robot moves ahead
            (at least ``push_min`` this tick), a near reading pins the pose only across that
            motion (its gradient along the push is dropped): a pushed box's hundred readings
            would otherwise hold the estimate still wherever the far walls run parallel to the
            push or hide behind the box, while a wall the robot slides along still pins it.
        near_weight: a near reading's weight in the match (below 1; 0 leaves them out).
        min_far_points: with fewer far readings than this (the robot in a corner, its view
            filled by what it touches), every reading is matched at full weight and without
            the push rule: nothing farther can tell, and a robot blocked there is likelier
            than one pushing the walls along.
        push_min: see ``near_range``, m per tick.
        motion_share: the odometry prior's spread grows by this share of the tick's motion
            (the wheels' error grows with it; a tight prior keeps odometry where the scan
            says little, as along a corridor).
        iterations: at most this many Gauss-Newton steps per scan.
        tolerance: stop when a step moves less than this (m, and rad times 1 m).
        robust_scale: the Cauchy weight's scale, m: a reading this far from the map counts half.
        range_sigma: the spread of a reading about the map, m (sets the scan's weight against
            the odometry prior).
        prior_sigma_xy: the odometry prediction's spread per tick when still, m (plus
            ``motion_share`` of the motion).
        prior_sigma_theta: the odometry prediction's spread per tick, rad.
        min_points: with fewer readings near the map, the prediction is kept as is.
        good_fit: a fit is good when this share of the readings near the map lie within
            ``inlier_dist``; otherwise the correlative search runs.
        inlier_dist: see ``good_fit``, m.
        search_xy: the correlative search's half-width in x and y, m.
        search_theta: its half-width in heading, rad.
        search_steps: poses per half-width and axis (the grid has (2 n + 1)^3 poses).
        refine_iterations: Gauss-Newton steps of the sub-cell refinement (0: none).
        quick_share: the refinement runs first, from the prediction; when it matches at least
            this share of the readings, that is the estimate, else the likelihood-field match
            (and the search) find the basin and the refinement runs again from there.
        refine_scale: the refinement's Cauchy scale, m.
        refine_gate: a reading farther than this from the map's nearest surface point is left
            out of the refinement, m.
        min_information: along a position direction where the matched scan's information
            (per m^2, heading's coupling taken out) is below this, odometry's prediction is
            kept (a room's walls give 10^4 or more, a corridor's side walls along it under 10^2).
        body_radius: the robot's footprint, m: leaning on odometry while reversing never takes
            the estimate nearer than this to a cell the map holds occupied (wheels spinning
            against a wall behind the laser's field of view go nowhere).
        blocked_min: odometry's motion across the weak direction must be at least this (m per
            tick) before the scan's refusing it says the robot is blocked (``motion_along``).
        drift_share: along the weak direction the estimate's spread grows by this share of each
            tick's motion (odometry's error, a random walk: measured 0.15 in the corridor), and
            ``covariance`` carries the sum since the scan last constrained that direction.
        lines_only: the information that finds the weak direction counts only readings on a
            line that the scan's own neighbours agree with (``grounding.localization.constraint``); False
            counts every matched reading, as the match does.
        turn_translation: m per rad: a tick whose odometry translation is below this share of
            its turn is a turn in place, and its translation is taken as none. Odometry's error
            grows with the turn as well as the translation (Thrun's alpha4: a wheel slipping
            as the robot spins), and a robot turning in place reads a few millimetres of motion
            that it never made; where the scan says nothing (along a corridor) that would add
            up (a fifth of the error along it while babbling). A robot driving while it turns
            moves ten times farther per tick. 0 turns it off.
        gate_sigmas: the motion gate (0: off): a match whose correction of the odometry's
            prediction lies beyond this many deviations (the Mahalanobis distance in x, y and
            heading; 4 is chi-square's 99.9 % for three degrees of freedom) of the prediction's
            spread is refused, and the prediction kept (``rejected``). That spread is the last
            estimate's ``covariance`` plus the odometry prior's own (``prior_sigma_xy`` plus
            ``motion_share`` of the motion, ``prior_sigma_theta``): the match may move the
            prediction as far as its prior says odometry errs, not farther. A refusal leaves
            the covariance as it was: widened by the prior's spread at each refusal, the gate
            let the same wrong match through two ticks later. Case: random(11) seed 0 (outside
            both splits), pushing the triangle into a corner with too few far readings
            (``min_far_points``: all matched at full weight, 84 of 181 on the triangle),
            matched a 21-degree turn in one tick where odometry read 2.4 degrees, and stayed
            13 cm off for 24 ticks. Off by default: at 4 it changes no dev run, and on the test
            split it keeps two rooms' poses (60 and 55 cm off without it, 4 and 2 cm with it)
            but makes one run already lost worse (pillars seed 105: 43 -> 55 cm, 17 -> 60
            spurious trackers; a lost estimate's right match is far from the prediction and
            is refused), 45 -> 70 spurious trackers in all (docs/perception.md).
    """

    near_range: float = 0.7
    near_weight: float = 0.1
    min_far_points: int = 20
    push_min: float = 0.005
    motion_share: float = 0.3
    iterations: int = 5
    tolerance: float = 3e-4
    robust_scale: float = 0.05
    range_sigma: float = 0.03
    prior_sigma_xy: float = 0.03
    prior_sigma_theta: float = 0.1
    min_points: int = 10
    good_fit: float = 0.5
    inlier_dist: float = 0.05
    search_xy: float = 0.3
    search_theta: float = 0.3
    search_steps: int = 6
    refine_iterations: int = 5
    quick_share: float = 0.6
    refine_scale: float = 0.02
    refine_gate: float = 0.1
    min_information: float = 2000.0
    body_radius: float = 0.2
    blocked_min: float = 0.003
    turn_translation: float = 0.15
    lines_only: bool = True
    drift_share: float = 0.15
    gate_sigmas: float = 0.0

    def __post_init__(self) -> None:
        if not (self.near_range >= 0 and math.isfinite(self.near_range)):
            raise ConfigurationError(f"near_range must be >= 0, actual value: {self.near_range}")
        if not 0.0 <= self.near_weight <= 1.0:
            raise ConfigurationError(
                f"near_weight must be within [0, 1], actual value: {self.near_weight}"
            )
        for name in (
            "tolerance",
            "robust_scale",
            "range_sigma",
            "prior_sigma_xy",
            "prior_sigma_theta",
            "inlier_dist",
            "push_min",
            "search_xy",
            "search_theta",
            "refine_scale",
            "refine_gate",
            "min_information",
            "body_radius",
            "blocked_min",
        ):
            value = getattr(self, name)
            if not (value > 0 and math.isfinite(value)):
                raise ConfigurationError(f"{name} must be positive, actual value: {value}")
        for name in (
            "iterations",
            "min_points",
            "min_far_points",
            "search_steps",
            "refine_iterations",
        ):
            value = getattr(self, name)
            if not (isinstance(value, int) and value >= 0):
                raise ConfigurationError(f"{name} must be an integer >= 0, actual value: {value!r}")
        if not (self.gate_sigmas >= 0 and math.isfinite(self.gate_sigmas)):
            raise ConfigurationError(f"gate_sigmas must be >= 0, actual value: {self.gate_sigmas}")
        if not (self.drift_share >= 0 and math.isfinite(self.drift_share)):
            raise ConfigurationError(f"drift_share must be >= 0, actual value: {self.drift_share}")
        if not (self.turn_translation >= 0 and math.isfinite(self.turn_translation)):
            raise ConfigurationError(
                f"turn_translation must be >= 0, actual value: {self.turn_translation}"
            )
        if not (self.motion_share >= 0 and math.isfinite(self.motion_share)):
            raise ConfigurationError(
                f"motion_share must be >= 0, actual value: {self.motion_share}"
            )
        if not 0.0 <= self.quick_share <= 1.0:
            raise ConfigurationError(
                f"quick_share must be within [0, 1], actual value: {self.quick_share}"
            )
        if not 0.0 <= self.good_fit <= 1.0:
            raise ConfigurationError(
                f"good_fit must be within [0, 1], actual value: {self.good_fit}"
            )


class Localizer:
    """Tracks the robot's pose in the map frame from odometry and scan matching.

    Args:
        initial_pose: the robot's pose at the first frame, in the map (room) frame.
        config: how scans are matched.
    """

    def __init__(self, initial_pose: Pose, config: LocalizerConfig | None = None) -> None:
        self.config = config if config is not None else LocalizerConfig()
        cfg = self.config
        self._refine = GaussNewton(
            cfg.refine_scale, cfg.range_sigma, cfg.refine_iterations, cfg.tolerance, cfg.refine_gate
        )
        """The sub-cell refinement's settings (the config is frozen: built once, not per tick)."""
        self._coarse = GaussNewton(
            cfg.robust_scale, cfg.range_sigma, cfg.iterations, cfg.tolerance, cfg.inlier_dist
        )
        """The likelihood-field match's settings."""
        self.pose = Pose(float(initial_pose[0]), float(initial_pose[1]), float(initial_pose[2]))
        self._last_odometry: Odometry | None = None
        self.prediction = self.pose
        """The last odometry-only prediction (before matching)."""
        self.matched = False
        """Whether the last update matched the scan (False: the prediction was kept)."""
        self.searched = False
        """Whether the last update needed the correlative search."""
        self.inlier_share = 0.0
        """Share of the last scan's readings that the match explained."""
        self.near_fallback = False
        """Whether the last scan had too few far readings, so that the near ones were matched."""
        self.push = (0.0, 0.0)
        """The last update's push direction (unit, map frame), (0, 0) when not moving ahead."""
        self.weak_direction: tuple[float, float] | None = None
        """The last update's weakly constrained position direction (unit, map frame), along which
        odometry's prediction was kept; None when the scan constrained both (or did not match)."""
        self.rejected = False
        """Whether the last update refused the scan's match as beyond the motion gate
        (``LocalizerConfig.gate_sigmas``) and kept the prediction."""
        self.rejections = 0
        """How many updates refused their match (``rejected``)."""
        self.gate = True
        """Whether the motion gate applies (the pipeline turns it off without odometry: a
        constant-velocity prior's motion is no wheel reading a slip could undo)."""
        self.turned_in_place = False
        """Whether the last update took odometry's motion as a turn in place (no translation,
        ``turn_translation``)."""
        self.blocked = 0.0
        """How blocked across ``weak_direction`` the robot was at the last update (0: not; 1:
        a wall refused all of odometry's motion across it; ``motion_along``)."""
        self.unobserved = (0.0, 0.0)
        """The part of the last update's motion (map frame, m) that only odometry gave: its
        motion along ``weak_direction`` (the scan said nothing there), all of it when the scan
        was not matched; (0, 0) when the scan pinned the pose. A robot stalled against what it
        pushes, its far view hidden by it, advances here while its wheels slip."""
        self.drift = 0.0
        """The variance odometry's drift adds along ``drift_direction`` since the scan last
        constrained the pose (m^2; in ``covariance``). Once the scan pins the pose again, the
        variance of the map's surfaces that pinned it (``grounding.localization.constraint.scan_constraint``):
        0 where they were mapped from a pinned pose, the drift they were seen with where they
        were mapped while it drifted (an end wall first seen then)."""
        self.drift_direction: tuple[float, float] | None = None
        """The direction ``drift`` lies along (the last ``weak_direction``); None once the scan
        pinned the pose to surfaces mapped from a pinned pose."""
        self.information = np.zeros((3, 3))
        """The last matched scan's information matrix (x, y per m^2; heading per rad^2)."""
        self._trig_of: np.ndarray | None = None
        self._trig = (np.zeros(0), np.zeros(0))
        """``grounding.localization.matching.beam_trig`` of the bearings last matched (``_trig_of``)."""
        self.covariance = np.zeros((3, 3))
        """The last estimate's covariance: the inverse of ``information`` plus the prior's
        weights, plus ``drift`` along ``weak_direction`` (m^2, rad^2); wide along it."""

    def update(
        self,
        odometry: Odometry,
        ranges: np.ndarray,
        bearings: np.ndarray,
        range_max: float,
        grid: StaticMap,
    ) -> Pose:
        """Predicts the pose from odometry, then matches the scan against the map; returns it.

        Args:
            odometry: this frame's odometry (only its change since the last frame is used).
            ranges: float64[n] cleaned ranges, m; readings at ``range_max`` are no-returns.
            bearings: float64[n] bearings about the heading, rad.
            range_max: the scan's no-return reading, m.
            grid: the map built so far (not yet holding this scan).

        Raises:
            PerceptionError: the odometry is not finite.
        """
        if not (
            math.isfinite(odometry.x)
            and math.isfinite(odometry.y)
            and math.isfinite(odometry.theta)
        ):
            raise PerceptionError(
                "odometry must be finite, actual value: "
                f"({odometry.x}, {odometry.y}, {odometry.theta}) at t={odometry.t}"
            )
        last = self.pose
        delta = _IDENTITY
        before = self._last_odometry
        if before is not None:
            # before.pose.relative(odometry.pose), then the pose composed with it, written out
            dx, dy = odometry.x - before.x, odometry.y - before.y
            c, s = math.cos(before.theta), math.sin(before.theta)
            rx, ry = c * dx + s * dy, -s * dx + c * dy
            rth = wrap_angle(odometry.theta - before.theta)
            turn = abs(wrap_angle(rth))
            self.turned_in_place = math.hypot(rx, ry) < self.config.turn_translation * turn
            if self.turned_in_place:
                rx = ry = 0.0
            delta = Pose(rx, ry, rth)
            c, s = math.cos(last.theta), math.sin(last.theta)
            self.pose = Pose(
                last.x + c * rx - s * ry, last.y + s * rx + c * ry, wrap_angle(last.theta + rth)
            )
        self._last_odometry = odometry
        self.prediction = self.pose
        self.unobserved = (self.pose.x - last.x, self.pose.y - last.y)
        self.matched = self.searched = False
        if bearings is not self._trig_of:  # a laser's bearings, the same array every tick
            self._trig = beam_trig(np.asarray(bearings, dtype=np.float64))
            self._trig_of = bearings
        points, nfar = scan_points(
            ranges,
            bearings,
            range_max,
            self.config.near_range,
            self.config.near_weight,
            self.config.min_far_points,
            self._trig,
        )
        self.near_fallback = nfar < self.config.min_far_points
        if points.x.size < max(1, self.config.min_points):
            return self.pose
        cfg = self.config
        moved = math.hypot(delta.x, delta.y)
        sigma = cfg.prior_sigma_xy + cfg.motion_share * moved
        w_xy = 1.0 / sigma**2
        w_th = 1.0 / cfg.prior_sigma_theta**2
        # moving forward, the robot may push what it touches: near readings then pin the pose
        # only across the motion (in the map frame)
        self.push = (0.0, 0.0)
        if delta.x >= cfg.push_min:
            a = last.theta + math.atan2(delta.y, delta.x)
            self.push = (math.cos(a), math.sin(a))
        pose = self.pose
        prior = Prior(pose.x, pose.y, pose.theta, w_xy, w_th, *self.push)
        # the map's views, once a tick (the map does not change while the scan is matched)
        fv, sv = grid.field_view(), grid.surface_view()
        self.pose = self._match(fv, sv, points, prior)
        self.rejected = False
        if self.matched and self.gate and cfg.gate_sigmas > 0:
            spread = self._gate_spread(w_xy, w_th)
            if _mahalanobis2(self.pose, pose, spread) > cfg.gate_sigmas**2:
                self.pose = pose
                self.matched = False
                self.rejected = True
                self.rejections += 1
                self.weak_direction = None
                self.blocked = 0.0
                return self.pose
        self._lean_on_odometry(grid, fv, sv, points, prior, last, delta.x < -cfg.push_min)
        return self.pose

    def _lean_on_odometry(
        self,
        grid: StaticMap,
        fv: FieldView,
        sv: SurfaceView,
        points: ScanPoints,
        prior: Prior,
        last: Pose,
        backing: bool,
    ) -> None:
        """Keep odometry's motion along a direction the scan hardly constrains (not into a
        mapped wall when ``backing``: reversing, towards what the laser cannot see; ahead, what
        is in the way is in view, and may be what the robot pushes), slowed where the scan
        refused its motion across (``motion_along``); record the information, the weak direction and
        the covariance."""
        cfg = self.config
        gn = self._refine
        pose = self.pose
        info, spread = scan_constraint(
            sv, points, pose.x, pose.y, pose.theta, gn, cfg.lines_only, self.drift_direction
        )
        self.information = info
        weak = weak_direction(info, cfg.min_information) if self.matched else None
        self.weak_direction = None
        self.blocked = 0.0
        if self.matched:
            self.unobserved = (0.0, 0.0)
        if weak is not None:
            ux, uy = float(weak[0]), float(weak[1])
            self.weak_direction = (ux, uy)
            # touching what the map holds: a wall may hold the robot back
            touching = _clearance(fv, pose.x, pose.y) <= cfg.body_radius + fv.res
            moved, self.blocked = motion_along(
                prior, pose, last, (ux, uy), cfg.blocked_min if touching else math.inf
            )
            # along u: where the last estimate was, plus the robot's motion along it
            along = (pose.x - last.x) * ux + (pose.y - last.y) * uy - moved
            leaned = Pose(pose.x - along * ux, pose.y - along * uy, pose.theta)
            if backing:
                leaned = self._clear_of_walls(grid, leaned, last)
            self.pose = leaned
            self.unobserved = (moved * ux, moved * uy)
            self.drift += (cfg.drift_share * moved) ** 2
            self.drift_direction = self.weak_direction
        elif self.matched:
            # pinned, along the drift's direction only as well as the map's surfaces that pin
            # it are known there: those mapped while the pose drifted moved with it
            self.drift = min(self.drift, spread) if self.drift_direction is not None else 0.0
            res = fv.res
            if self.drift <= res * res / 12.0:  # below what the map's cells resolve: pinned
                self.drift, self.drift_direction = 0.0, None
        self.covariance = covariance(info, prior.w_xy, prior.w_theta)
        if self.drift_direction is not None:
            u = np.array(self.drift_direction)
            self.covariance[:2, :2] += self.drift * np.outer(u, u)

    def _gate_spread(self, w_xy: float, w_th: float) -> np.ndarray:
        """The prediction's spread (``LocalizerConfig.gate_sigmas``): the last estimate's
        covariance plus the odometry prior's (its weights ``w_xy``, ``w_th``)."""
        spread = np.array(self.covariance, dtype=np.float64)
        if not np.all(np.isfinite(spread)):
            spread = np.zeros((3, 3))
        spread[0, 0] += 1.0 / w_xy
        spread[1, 1] += 1.0 / w_xy
        spread[2, 2] += 1.0 / w_th
        return spread

    def _clear_of_walls(self, grid: StaticMap, leaned: Pose, last: Pose) -> Pose:
        """``leaned``, or the position nearest it on the way back to the ``last`` estimate whose
        footprint (``body_radius``, less a cell) keeps as clear of the map's occupied cells as
        the last estimate's did; the heading stays ``leaned``'s."""
        fv = grid.field_view()
        need = min(self.config.body_radius, fv.dmax) - fv.res

        def clearance(x: float, y: float) -> float:
            return _clearance(fv, x, y)

        need = min(need, clearance(last.x, last.y))  # never ask more than where it was
        if clearance(leaned.x, leaned.y) >= need:
            return leaned
        for k in range(1, 11):
            t = k / 10
            x = leaned.x + t * (last.x - leaned.x)
            y = leaned.y + t * (last.y - leaned.y)
            if clearance(x, y) >= need:
                return Pose(x, y, leaned.theta)
        return Pose(last.x, last.y, leaned.theta)

    def _match(self, fv: FieldView, sv: SurfaceView, points: ScanPoints, prior: Prior) -> Pose:
        cfg = self.config
        refine, coarse = self._refine, self._coarse
        n = points.x.size
        drift = self.drift_direction if self.drift_direction is not None else (0.0, 0.0)
        if cfg.refine_iterations > 0:
            # the usual case: odometry was nearly right, and the sub-cell refinement alone
            # settles the pose from the prediction
            x, y, th, used = match_surfaces(
                sv, points, prior.x, prior.y, prior.theta, prior, refine, *drift
            )
            if used >= max(cfg.min_points, cfg.quick_share * n):
                self.matched = True
                self.inlier_share = used / n
                return Pose(float(x), float(y), wrap_angle(float(th)))
        x, y, th, near, inliers = match_field(fv, points, prior, coarse)
        if near < cfg.min_points:
            return Pose(prior.x, prior.y, prior.theta)
        if inliers < cfg.good_fit * near and cfg.search_steps > 0:
            sx, sy, sth = correlative_search(
                fv, points, prior.x, prior.y, prior.theta, cfg.search_xy, cfg.search_theta,
                cfg.search_steps, cfg.robust_scale,
            )  # fmt: skip
            # the search's winner is a new seed, and the prior moves with it, so that the
            # refinement may settle in the new basin
            seeded = prior._replace(x=sx, y=sy, theta=sth)
            x2, y2, th2, near2, inliers2 = match_field(fv, points, seeded, coarse)
            self.searched = True
            if near2 >= cfg.min_points and inliers2 * near > inliers * near2:
                x, y, th, near, inliers = x2, y2, th2, near2, inliers2
        if cfg.refine_iterations > 0:
            xr, yr, thr, used = match_surfaces(
                sv, points, x, y, th, prior._replace(x=x, y=y, theta=th), refine, *drift
            )
            if used >= cfg.min_points:
                x, y, th = xr, yr, thr
        self.matched = True
        self.inlier_share = inliers / n
        return Pose(float(x), float(y), wrap_angle(float(th)))


_IDENTITY = Pose.identity()


def _mahalanobis2(matched: Pose, predicted: Pose, spread: np.ndarray) -> float:
    """The squared Mahalanobis distance of ``matched`` from ``predicted`` under ``spread``
    (x, y, heading; inf where ``spread`` is singular)."""
    d = np.array(
        [
            matched.x - predicted.x,
            matched.y - predicted.y,
            wrap_angle(matched.theta - predicted.theta),
        ]
    )
    try:
        return float(d @ np.linalg.solve(spread, d))
    except np.linalg.LinAlgError:
        return math.inf


def _clearance(fv: FieldView, x: float, y: float) -> float:
    """The map's distance field at (x, y), m (its cell's value; ``dmax`` outside the map)."""
    i = int(math.floor((x - fv.xmin) / fv.res))
    j = int(math.floor((y - fv.ymin) / fv.res))
    if 0 <= i < fv.field.shape[0] and 0 <= j < fv.field.shape[1]:
        return float(fv.field[i, j])
    return float(fv.dmax)


def motion_along(
    prior: Prior, matched: Pose, last: Pose, weak: tuple[float, float], blocked_min: float
) -> tuple[float, float]:
    """The robot's motion along the ``weak`` direction this tick, m, and how blocked it was.

    Odometry's motion (``last`` to ``prior``) splits into ``t`` along the weak direction and
    ``n`` across it; the scan's match (``matched``) refuses a share ``r`` of ``n`` (0: the robot
    moved across as odometry says; 1: not at all, a wall is in the way). A robot driven
    against a wall at an angle slides along it slower than its wheels turn, the more squarely
    it meets the wall the slower: it keeps ``cos(phi) = |t| / |(t, n)|`` of ``t`` (``phi`` the
    angle between its motion and the wall; 1 parallel to it, 0 driving into it), weighed by
    ``r``: ``along = t (1 - r (1 - cos(phi)))``. With less than ``blocked_min`` (m) across,
    odometry's ``t`` as it is, and r = 0: the scan's correction is then odometry's noise, not
    a wall. (In the simulator a robot meeting a side wall at 45 degrees slides at 0.78 of its
    wheels' motion along it, at 70 degrees 0.54, at 80 degrees and more not at all, where
    ``cos(phi)`` gives 0.71, 0.34 and 0.17; over 418 ticks of driving into the corridor's side
    walls the error per tick is 2.8 mm rms against 3.4 mm for odometry's ``t``. Turning while
    pressed against the wall rolls the robot along it by about 0.04 m per rad, left out.)

    Returns:
        (along, r): the motion along ``weak``, m, and the refused share.
    """
    ux, uy = weak
    nx, ny = -uy, ux
    dx = prior.x - last.x
    dy = prior.y - last.y
    t = dx * ux + dy * uy
    n = dx * nx + dy * ny
    if abs(n) < blocked_min:
        return t, 0.0
    refused = min(1.0, max(0.0, -((matched.x - prior.x) * nx + (matched.y - prior.y) * ny) / n))
    cos_phi = abs(t) / math.hypot(t, n)
    return t * (1.0 - refused * (1.0 - cos_phi)), refused
