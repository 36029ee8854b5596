"""A recorded laser-and-odometry log played back as a ``Body`` (DP-SLAM and CARMEN formats).

Two text formats are read, one record a line:

- DP-SLAM (``../shared/data/loop5.log``): ``Odometry x y theta`` then ``Laser n r0 ... r(n-1)``,
  in pairs; one frame per pair. The format has no times: frame ``k`` is at ``t = k * TICK``.
- CARMEN: ``FLASER n r0 ... r(n-1) x y theta odom_x odom_y odom_theta timestamp host
  logger_timestamp``, one frame per ``FLASER`` line with the odometry it carries (the wheels' pose
  at the scan's time) and ``t = timestamp`` minus the first frame's. ``ODOM x y theta tv rv accel
  timestamp host logger_timestamp`` lines are checked and otherwise unused; other CARMEN records
  (upper-case names: ``PARAM``, ``SYNC``, ``TRUEPOS``...) are skipped. ``ROBOTLASER1`` records
  carry their laser's layout (start_angle, angular_resolution, maximum_range) and the laser's
  pose: a log that has them is read from them (one frame each; a ``FLASER`` beside them is the
  same scan), with the laser's pose as the odometry.

In both, blank lines and lines starting with ``#`` are ignored. DP-SLAM and ``FLASER`` say
nothing of the laser's layout beyond the beam count, so it is given (``LogLayout``): the field of view ``fov``, centred
on the heading (default 180 degrees: beam ``i`` of ``n`` has bearing ``-fov/2 + i * fov / (n -
1)``, 1 degree apart for 181 beams), and the reading of a beam with no return, ``range_max``
(default 8.183 m, the SICK logs'). One log holds one laser: every scan must have the first
one's beam count. Ranges are kept exactly as logged, NaN and readings past ``range_max``
included: cleaning them is the perceiver's job. Any other line is a ``LogFormatError`` naming
the file, the line and what was wrong; a layout that breaks its rule is a ``LayoutError``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from os import PathLike
from pathlib import Path

import numpy as np

from sim.errors import LayoutError, LogFormatError
from sim.sensors import RANGE_MIN, STOP, TICK, LaserScan, MotorCommand, Odometry, SensorFrame

LOG_RANGE_MAX = 8.183
"""The reading of a beam with no return in the SICK logs we know (loop5 saturates at 8.183 m)."""
LOG_FOV = 180.0
"""The field of view of the logs' lasers when nobody says, degrees (SICK LMS, 181 beams)."""


@dataclass(frozen=True)
class LogLayout:
    """What a text log does not say about its laser: the field of view and the range limits.

    Args:
        fov: degrees from the first beam to the last, centred on the heading (0 < fov <= 360).
        range_max: the reading of a beam with no return, m.
        range_min: the least reading that is a return, m.

    Raises:
        LayoutError: a value breaks its rule.
    """

    fov: float = LOG_FOV
    range_max: float = LOG_RANGE_MAX
    range_min: float = RANGE_MIN

    def __post_init__(self) -> None:
        if not (math.isfinite(self.fov) and 0 < self.fov <= 360):
            raise LayoutError(
                f"a log's field of view must be more than 0 and at most 360 degrees, "
                f"actual value: {self.fov:g}"
            )
        if not (math.isfinite(self.range_max) and self.range_max > self.range_min >= 0):
            raise LayoutError(
                f"a log's range_max must be a finite number of metres above range_min "
                f"({self.range_min:g}), actual value: {self.range_max:g}"
            )

    def scan(self, t: float, ranges: np.ndarray) -> LaserScan:
        """A scan of this layout (``ranges`` as logged, n >= 2)."""
        fov = math.radians(self.fov)
        return LaserScan(
            t,
            ranges.astype(np.float32),
            angle_min=-fov / 2,
            angle_increment=fov / (ranges.size - 1),
            range_min=self.range_min,
            range_max=self.range_max,
        )


_FLASER_TAIL = "x y theta odom_x odom_y odom_theta timestamp host logger_timestamp"
_ODOM_FIELDS = "x y theta tv rv accel timestamp host logger_timestamp"


@dataclass
class _Reader:
    """The state of one pass over a log file: where we are, for the error messages."""

    path: Path
    lineno: int = 0
    beams: tuple[int, int] | None = None  # the first scan's beam count and line
    robot_beams: tuple[int, int] | None = None  # the same for ROBOTLASER1 records

    def fail(self, what: str, lineno: int | None = None) -> LogFormatError:
        return LogFormatError(f"{self.path}: line {lineno or self.lineno}: {what}")

    def number(self, token: str, what: str) -> float:
        try:
            return float(token)
        except ValueError:
            raise self.fail(f"{what} is not a number: {token!r}") from None

    def finite(self, token: str, what: str) -> float:
        value = self.number(token, what)
        if not math.isfinite(value):
            raise self.fail(f"{what} must be finite, actual value: {token!r}")
        return value

    def count(self, tokens: list[str]) -> int:
        n = self._count(tokens)
        if self.beams is None:
            self.beams = (n, self.lineno)
        elif n != self.beams[0]:
            raise self.fail(
                f"a scan of {n} beams in a log whose first scan (line {self.beams[1]}) has "
                f"{self.beams[0]}: one log holds one laser's layout"
            )
        return n

    def robot_count(self, token: str) -> int:
        """A ROBOTLASER1 record's num_readings (>= 2), the same in every such record."""
        n = self._count(["ROBOTLASER1", token])
        if self.robot_beams is None:
            self.robot_beams = (n, self.lineno)
        elif n != self.robot_beams[0]:
            raise self.fail(
                f"a scan of {n} beams in a log whose first ROBOTLASER1 (line "
                f"{self.robot_beams[1]}) has {self.robot_beams[0]}: one log holds one laser's layout"
            )
        return n

    def _count(self, tokens: list[str]) -> int:
        keyword = tokens[0]
        if len(tokens) < 2:
            raise self.fail(f"expected a beam count after {keyword!r}, found nothing")
        try:
            n = int(tokens[1])
        except ValueError:
            n = 0
        if n < 2:
            raise self.fail(
                f"the beam count after {keyword!r} must be an integer >= 2, found {tokens[1]!r}"
            )
        return n

    def ranges(self, tokens: list[str]) -> np.ndarray:
        # NaN and inf parse: a log may hold them, and the perceiver cleans them. numpy parses
        # a whole line at once; only a line it refuses is parsed token by token, to name the bad one.
        try:
            return np.array(tokens, dtype=np.float64)
        except ValueError:
            return np.array([self.number(tok, f"range {i}") for i, tok in enumerate(tokens)])


def read_log(
    path: str | PathLike[str],
    *,
    range_max: float | None = None,
    fov: float | None = None,
) -> list[SensorFrame]:
    """Reads a DP-SLAM or CARMEN log (see the module's docstring) into frames.

    Args:
        path: the log file.
        range_max: the range a beam with no return reads in this log, m (None: 8.183, or
            what ROBOTLASER1 records say).
        fov: the laser's field of view, first beam to last, centred on the heading, degrees
            (None: 180; ROBOTLASER1 records say theirs, and a given one must agree).

    Raises:
        LayoutError: ``fov`` or ``range_max`` breaks its rule, or a ROBOTLASER1 record's
            layout contradicts its beams or the ``fov`` given.
        LogFormatError: the file cannot be read, holds no frame, has a malformed line, or a
            scan of another beam count than the first.
    """
    layout = LogLayout(
        fov=LOG_FOV if fov is None else fov,
        range_max=LOG_RANGE_MAX if range_max is None else range_max,
    )
    reader = _Reader(Path(path))
    robot: list[SensorFrame] = []  # from ROBOTLASER1 records, which carry their own layout
    robot_t0: float | None = None
    try:
        text = reader.path.read_text(encoding="utf-8", errors="replace")
    except OSError as error:
        raise LogFormatError(f"cannot read the log {reader.path}: {error.strerror}") from None
    frames: list[SensorFrame] = []
    log_format: tuple[str, int] | None = None  # ("dpslam" | "carmen", line of the first record)
    pending: tuple[Odometry, int] | None = None  # a DP-SLAM Odometry waiting for its Laser
    t0: float | None = None
    for reader.lineno, line in enumerate(text.splitlines(), start=1):
        tokens = line.split()
        if not tokens or tokens[0].startswith("#"):
            continue
        keyword = tokens[0]
        if keyword in ("Odometry", "Laser"):
            kind = "dpslam"
        elif keyword.isupper():
            kind = "carmen"
        else:
            raise reader.fail(
                f"unknown record {keyword!r} (expected DP-SLAM 'Odometry' or 'Laser', or a "
                f"CARMEN record such as 'FLASER' or 'ODOM')"
            )
        if log_format is None:
            log_format = (kind, reader.lineno)
        elif kind != log_format[0]:
            names = {"dpslam": "DP-SLAM", "carmen": "CARMEN"}
            raise reader.fail(
                f"a {names[kind]} record {keyword!r} in a {names[log_format[0]]} log "
                f"(its first record is on line {log_format[1]})"
            )

        if keyword == "Odometry":
            if pending is not None:
                raise reader.fail(
                    f"'Odometry' follows the 'Odometry' of line {pending[1]} without a 'Laser' "
                    f"between them"
                )
            if len(tokens) != 4:
                raise reader.fail(
                    f"expected 3 numbers after 'Odometry' (x y theta), found {len(tokens) - 1}"
                )
            x, y, theta = (
                reader.finite(tok, name)
                for tok, name in zip(tokens[1:], ("x", "y", "theta"), strict=True)
            )
            pending = (Odometry(len(frames) * TICK, x, y, theta), reader.lineno)
        elif keyword == "Laser":
            n = reader.count(tokens)
            if len(tokens) - 2 != n:
                raise reader.fail(
                    f"expected {n} ranges after 'Laser {tokens[1]}', found {len(tokens) - 2}"
                )
            if pending is None:
                raise reader.fail("'Laser' without an 'Odometry' line before it")
            t = len(frames) * TICK
            frames.append(SensorFrame(t, layout.scan(t, reader.ranges(tokens[2:])), pending[0]))
            pending = None
        elif keyword == "FLASER":
            n = reader.count(tokens)
            if len(tokens) - 2 != n + 9:
                raise reader.fail(
                    f"expected {n} ranges and 9 fields ({_FLASER_TAIL}) after 'FLASER {tokens[1]}', "
                    f"that is {n + 9} values, found {len(tokens) - 2}"
                )
            ranges = reader.ranges(tokens[2 : 2 + n])
            tail = tokens[2 + n :]
            for tok, name in zip(tail[:6], _FLASER_TAIL.split()[:6], strict=True):
                reader.finite(tok, name)
            odom_x, odom_y, odom_theta = (float(tok) for tok in tail[3:6])
            stamp = reader.finite(tail[6], "timestamp")
            reader.finite(tail[8], "logger_timestamp")
            if t0 is None:
                t0 = stamp
            t = stamp - t0
            frames.append(
                SensorFrame(t, layout.scan(t, ranges), Odometry(t, odom_x, odom_y, odom_theta))
            )
        elif keyword == "ROBOTLASER1":
            scan_t, scan, odometry = _robotlaser(reader, tokens, fov, range_max)
            if robot_t0 is None:
                robot_t0 = scan_t
            t = scan_t - robot_t0
            robot.append(
                SensorFrame(
                    t,
                    LaserScan(
                        t,
                        scan.ranges,
                        scan.angle_min,
                        scan.angle_increment,
                        scan.range_min,
                        scan.range_max,
                    ),
                    Odometry(t, *odometry),
                )
            )
        elif keyword == "ODOM":
            if len(tokens) != 10:
                raise reader.fail(
                    f"expected 9 fields after 'ODOM' ({_ODOM_FIELDS}), found {len(tokens) - 1}"
                )
            for i, (tok, name) in enumerate(zip(tokens[1:], _ODOM_FIELDS.split(), strict=True)):
                if i != 7:  # the host is a name
                    reader.finite(tok, name)
        # any other CARMEN record is skipped
    if pending is not None:
        raise reader.fail("'Odometry' has no 'Laser' after it (the file ends)", pending[1])
    if robot:  # a log with both records holds each scan twice: the one that says its layout
        return robot
    if not frames:
        raise LogFormatError(
            f"{reader.path}: no frames (expected DP-SLAM 'Odometry'/'Laser' pairs or CARMEN "
            f"'FLASER' or 'ROBOTLASER1' lines)"
        )
    return frames


_ROBOTLASER_HEAD = "laser_type start_angle field_of_view angular_resolution maximum_range accuracy remission_mode num_readings"
_ROBOTLASER_TAIL = (
    "laser_pose_x laser_pose_y laser_pose_theta robot_pose_x robot_pose_y robot_pose_theta "
    "laser_tv laser_rv forward_safety_dist side_safety_dist turn_axis timestamp host "
    "logger_timestamp"
)


def _robotlaser(
    reader: _Reader, tokens: list[str], fov: float | None, range_max: float | None
) -> tuple[float, LaserScan, tuple[float, float, float]]:
    """One CARMEN ROBOTLASER1 record: its time, its scan (in its own layout), the laser's pose."""
    if len(tokens) < 10:
        raise reader.fail(
            f"expected {_ROBOTLASER_HEAD}, the ranges, num_remissions, the remissions and "
            f"14 fields after 'ROBOTLASER1', found {len(tokens) - 1} values"
        )
    names = _ROBOTLASER_HEAD.split()
    start, span, step, most = (
        reader.finite(tok, name) for tok, name in zip(tokens[2:6], names[1:5], strict=True)
    )
    n = reader.robot_count(tokens[8])
    if len(tokens) < 10 + n:
        raise reader.fail(f"expected {n} ranges and num_remissions, found {len(tokens) - 9} values")
    ranges = reader.ranges(tokens[9 : 9 + n])
    try:
        m = int(tokens[9 + n])
    except ValueError:
        m = -1
    if m < 0:
        raise reader.fail(f"num_remissions must be an integer >= 0, found {tokens[9 + n]!r}")
    tail = tokens[10 + n + m :]
    if len(tail) != 14:
        raise reader.fail(
            f"expected {m} remissions and 14 fields ({_ROBOTLASER_TAIL}) after the ranges, "
            f"found {len(tokens) - 10 - n} values"
        )
    fields = _ROBOTLASER_TAIL.split()
    pose = tuple(reader.finite(tok, name) for tok, name in zip(tail[:3], fields[:3], strict=True))
    stamp = reader.finite(tail[11], "timestamp")
    reader.finite(tail[13], "logger_timestamp")
    where = f"{reader.path}: line {reader.lineno}"
    if not (step > 0 and abs((n - 1) * step - span) <= 2 * step):
        raise LayoutError(
            f"{where}: the layout contradicts the data: {n} beams {math.degrees(step):g} degree(s) "
            f"apart span {math.degrees((n - 1) * step):g} degrees, the field of view says "
            f"{math.degrees(span):g}"
        )
    if fov is not None and abs(fov - math.degrees(span)) > max(1e-3, math.degrees(step)):
        raise LayoutError(
            f"{where}: the field of view given ({fov:g} degrees) contradicts the log's "
            f"ROBOTLASER1 record ({math.degrees(span):g} degrees)"
        )
    try:
        scan = LaserScan(
            stamp,
            ranges.astype(np.float32),
            angle_min=start,
            angle_increment=step,
            range_max=most if range_max is None else range_max,
        )
    except ValueError as error:
        raise LayoutError(f"{where}: {error}") from None
    return stamp, scan, pose  # type: ignore[return-value]


class Replay:
    """A ``Body`` that plays a recorded log back, one frame a step; commands are ignored.

    Every frame carries ``STOP`` as its command: the log does not say what the robot was told.

    Args:
        path: a DP-SLAM or CARMEN log (see the module's docstring).
        range_max: the range a beam with no return reads in this log, m.
        fov: the laser's field of view, first beam to last, centred on the heading, degrees.

    Raises:
        LayoutError: ``fov`` or ``range_max`` breaks its rule.
        LogFormatError: the file cannot be read, holds no frame, or has a malformed line.
    """

    def __init__(
        self,
        path: str | PathLike[str],
        *,
        range_max: float | None = None,
        fov: float | None = None,
    ) -> None:
        self.path = Path(path)
        self.frames: tuple[SensorFrame, ...] = tuple(
            read_log(self.path, range_max=range_max, fov=fov)
        )
        self._next = 0

    def __len__(self) -> int:
        return len(self.frames)

    def reset(self, *, seed: int | None = None) -> SensorFrame:
        """Rewinds to the start and returns frame 0 (a log has no randomness: ``seed`` is unused)."""
        self._next = 1
        return self.frames[0]

    def step(self, command: MotorCommand = STOP) -> SensorFrame:
        """Returns the next frame; ``command`` is ignored.

        Raises:
            RuntimeError: ``reset`` was never called.
            EOFError: the log has no more frames.
        """
        if self._next == 0:
            raise RuntimeError("call reset() before step() on a Replay")
        if self._next >= len(self.frames):
            raise EOFError(f"{self.path}: the log ends after {len(self.frames)} frames")
        frame = self.frames[self._next]
        self._next += 1
        return frame
