"""Path following of the planner's motion: turn in place, straight forward or backward, final turn.

Pure. The planner checks the feature constraint along exactly this motion (planning.proto `Motion`), so
the follower drives it and nothing smoother: a turn goes the way the path says (not the short way round,
which might face a featureless wall), a straight segment keeps the line and the heading it was checked
with. Speeds follow a trapezoid within the robot description's limits: accelerate at the limit, brake so
as to stop on the segment's end (v = sqrt(2 a d)). Inputs are the executive's pose estimate in `map`
(VSLAM + odometry, never ground truth) and the control period.

A straight segment steers toward a carrot `lookahead` ahead on the line (pure pursuit), in reverse for a
backward segment. A robot further than `max_cross_track` from the line, or turned more than
`max_heading_error` off it, is off the path: the follower stops and says so, and the navigator replans.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from enum import StrEnum

from executive.pose import Pose2, wrap


class Motion(StrEnum):
    START = "start"
    TURN = "turn"
    FORWARD = "forward"
    BACKWARD = "backward"


@dataclass(frozen=True)
class Waypoint:
    """A state of a planned path (planning.proto PathState) in `map`."""

    x: float
    y: float
    theta: float
    motion: Motion = Motion.FORWARD
    turn: float = 0.0  # TURN: signed rotation [rad], ccw positive
    map_points: int = -1  # predicted associated map points (MAM), -1 unknown


@dataclass(frozen=True)
class Segment:
    motion: Motion  # TURN, FORWARD or BACKWARD
    start: Pose2
    end: Pose2
    turn: float = 0.0  # TURN: signed rotation [rad]

    @property
    def length(self) -> float:
        return math.hypot(self.end[0] - self.start[0], self.end[1] - self.start[1])


def segments(path: Sequence[Waypoint], min_length: float = 1e-4, min_turn: float = 1e-4) -> list[Segment]:
    """The motions between consecutive states. States without a motion (a grid route, or an older planner)
    are reached by the same turn, forward, turn that the planner uses; degenerate motions are dropped."""
    out: list[Segment] = []
    for a, b in zip(path, path[1:], strict=False):
        pa, pb = (a.x, a.y, a.theta), (b.x, b.y, b.theta)
        if b.motion is Motion.TURN:
            turn = b.turn if b.turn != 0.0 else wrap(b.theta - a.theta)
            if abs(turn) > min_turn:
                out.append(Segment(Motion.TURN, (a.x, a.y, a.theta), (a.x, a.y, b.theta), turn))
        elif b.motion in (Motion.FORWARD, Motion.BACKWARD):
            if math.hypot(b.x - a.x, b.y - a.y) > min_length:
                out.append(Segment(b.motion, pa, pb))
        else:  # START in the middle, or unspecified: turn toward b, drive, turn to b's heading
            d = math.hypot(b.x - a.x, b.y - a.y)
            heading = math.atan2(b.y - a.y, b.x - a.x) if d > min_length else a.theta
            if abs(wrap(heading - a.theta)) > min_turn:
                out.append(Segment(Motion.TURN, pa, (a.x, a.y, heading), wrap(heading - a.theta)))
            if d > min_length:
                out.append(Segment(Motion.FORWARD, (a.x, a.y, heading), (b.x, b.y, heading)))
            if abs(wrap(b.theta - heading)) > min_turn:
                out.append(Segment(Motion.TURN, (b.x, b.y, heading), pb, wrap(b.theta - heading)))
    return out


@dataclass(frozen=True)
class FollowerConfig:
    max_linear: float = 0.3  # [m/s]  (robot description limits)
    max_angular: float = 1.0  # [rad/s]
    linear_accel: float = 0.5  # [m/s^2]
    angular_accel: float = 2.0  # [rad/s^2]
    turn_speed: float = 0.6  # [rad/s] cruising rate of a turn in place (camera-friendly)
    lookahead: float = 0.25  # [m] carrot distance on straight segments
    heading_gain: float = 2.5  # [1/s] yaw rate per rad of heading error
    position_tolerance: float = 0.02  # [m] a straight segment is done this close to its end
    angle_tolerance: float = 0.03  # [rad] a turn is done this close to its final heading
    min_linear: float = 0.03  # [m/s] below this the wheels stall (dead-band): crawl instead
    min_angular: float = 0.12  # [rad/s]
    max_cross_track: float = 0.25  # [m] further from the line: off the path
    max_heading_error: float = 1.2  # [rad] on a straight segment: off the path
    # A motion that has not advanced by stall_distance / stall_angle for this long [s] while commanded is stalled
    # (the robot pushed against an obstacle, a wheel blocked): the follower stops and says so (off the path), the
    # navigator replans. In paper_env2 seed 4 an exploring turn beside the corridor wall met it and pushed on for
    # 175 s, to the time limit. 0: off.
    stall_timeout: float = 3.0
    stall_distance: float = 0.02  # [m]
    stall_angle: float = 0.05  # [rad]

    @classmethod
    def from_robot(cls, robot, **kw) -> FollowerConfig:
        lim = robot.limits
        base = dict(max_linear=lim.linear_velocity, max_angular=lim.angular_velocity,
                    linear_accel=lim.linear_acceleration, angular_accel=lim.angular_acceleration)
        base.update(kw)
        cfg = cls(**base)
        return cfg if cfg.turn_speed <= cfg.max_angular else cls(**{**base, "turn_speed": cfg.max_angular})


@dataclass(frozen=True)
class Command:
    linear: float  # [m/s]
    angular: float  # [rad/s]
    done: bool = False  # the whole path is driven
    off_path: str = ""  # why the follower stopped off the path (empty: it did not)
    segment: int = 0  # index of the segment being driven


STOP = Command(0.0, 0.0)


def _profile(remaining: float, accel: float, vmax: float, vmin: float) -> float:
    """Speed magnitude to stop on `remaining` (>= 0) with deceleration `accel`, at most vmax, at least vmin."""
    return max(vmin, min(vmax, math.sqrt(2.0 * accel * max(0.0, remaining))))


class PathFollower:
    def __init__(self, path: Sequence[Waypoint], cfg: FollowerConfig | None = None):
        self.cfg = cfg or FollowerConfig()
        self.segments = segments(path)
        self.index = 0
        self._rotated = 0.0  # unwrapped rotation so far in the current turn [rad]
        self._required = 0.0
        self._last_theta: float | None = None
        self._v = 0.0
        self._w = 0.0
        self._entered = False
        self._stall_ref: Pose2 | None = None  # the pose the stall watch measures progress from
        self._stall_for = 0.0  # [s] commanded without advancing from it

    @property
    def done(self) -> bool:
        return self.index >= len(self.segments)

    @property
    def current(self) -> Segment | None:
        return None if self.done else self.segments[self.index]

    def remaining_path(self) -> list[Segment]:
        return self.segments[self.index:]

    def step(self, pose: Pose2, dt: float) -> Command:
        """The command for the next `dt` seconds from the pose estimate now."""
        while not self.done:
            seg = self.segments[self.index]
            if not self._entered:
                self._enter(seg, pose)
            cmd = self._turn(seg, pose) if seg.motion is Motion.TURN else self._straight(seg, pose)
            if cmd is None:  # segment finished: the next one starts from this pose, this tick
                self.index += 1
                self._entered = False
                continue
            if not cmd.off_path:
                cmd = self._stalled(cmd, pose, dt)
            if cmd.off_path:
                self._v = self._w = 0.0
                return cmd
            return self._limit(cmd, dt)
        self._v = self._w = 0.0
        return Command(0.0, 0.0, done=True, segment=self.index)

    # ---- segments -----------------------------------------------------------------------------------
    def _stalled(self, cmd: Command, pose: Pose2, dt: float) -> Command:
        """`cmd`, or an off-path stop when the motion has not advanced for stall_timeout while commanded."""
        c = self.cfg
        ref = self._stall_ref
        if c.stall_timeout <= 0 or (cmd.linear == 0.0 and cmd.angular == 0.0):
            return cmd
        if ref is None or math.hypot(pose[0] - ref[0], pose[1] - ref[1]) >= c.stall_distance \
                or abs(wrap(pose[2] - ref[2])) >= c.stall_angle:
            self._stall_ref, self._stall_for = pose, 0.0
            return cmd
        self._stall_for += dt
        if self._stall_for < c.stall_timeout:
            return cmd
        what = "turn" if self.segments[self.index].motion is Motion.TURN else "straight motion"
        return Command(0.0, 0.0, off_path=f"stalled: the {what} of segment {self.index} has not moved the robot "
                       f"for {self._stall_for:.1f} s (blocked?)", segment=self.index)

    def _enter(self, seg: Segment, pose: Pose2) -> None:
        self._entered = True
        self._stall_ref, self._stall_for = pose, 0.0
        self._last_theta = pose[2]
        self._rotated = 0.0
        if seg.motion is Motion.TURN:
            # the planned rotation, corrected by where the robot really points now (it may be a bit off the
            # planned start heading): the turn ends on the planned heading, going the planned way
            self._required = seg.turn + wrap(seg.start[2] - pose[2])

    def _turn(self, seg: Segment, pose: Pose2) -> Command | None:
        c = self.cfg
        self._rotated += wrap(pose[2] - self._last_theta)
        self._last_theta = pose[2]
        remaining = self._required - self._rotated
        if abs(remaining) <= c.angle_tolerance:
            return None
        w = math.copysign(_profile(abs(remaining), c.angular_accel, c.turn_speed, c.min_angular), remaining)
        return Command(0.0, w, segment=self.index)

    def _straight(self, seg: Segment, pose: Pose2) -> Command | None:
        c = self.cfg
        length = seg.length
        ux, uy = (seg.end[0] - seg.start[0]) / length, (seg.end[1] - seg.start[1]) / length
        dx, dy = pose[0] - seg.start[0], pose[1] - seg.start[1]
        along = dx * ux + dy * uy
        cross = ux * dy - uy * dx  # > 0: left of the line
        remaining = length - along
        if remaining <= c.position_tolerance:
            return None
        backward = seg.motion is Motion.BACKWARD
        line_heading = math.atan2(uy, ux) + (math.pi if backward else 0.0)
        heading_err = wrap(line_heading - pose[2])
        if abs(cross) > c.max_cross_track:
            return Command(0.0, 0.0, off_path=f"{abs(cross):.2f} m off the line of segment {self.index}",
                           segment=self.index)
        if abs(heading_err) > c.max_heading_error:
            return Command(0.0, 0.0, off_path=f"heading {heading_err:+.2f} rad off segment {self.index}",
                           segment=self.index)
        la = min(c.lookahead, remaining)
        tx, ty = seg.start[0] + ux * (along + la), seg.start[1] + uy * (along + la)
        to_carrot = math.atan2(ty - pose[1], tx - pose[0]) + (math.pi if backward else 0.0)
        err = wrap(to_carrot - pose[2])
        w = max(-c.max_angular, min(c.max_angular, c.heading_gain * err))
        v = _profile(remaining, c.linear_accel, c.max_linear, c.min_linear) * max(0.0, math.cos(err))
        return Command(-v if backward else v, w, segment=self.index)

    def _limit(self, cmd: Command, dt: float) -> Command:
        """Speed-ups at the acceleration limits (braking is already in the profile)."""
        c = self.cfg
        v = _ramp(self._v, cmd.linear, c.linear_accel * dt)
        w = _ramp(self._w, cmd.angular, c.angular_accel * dt)
        self._v, self._w = v, w
        return Command(v, w, segment=cmd.segment)


def _ramp(current: float, target: float, step: float) -> float:
    if current * target < 0:
        current = 0.0
    if abs(target) <= abs(current):
        return target
    return current + math.copysign(min(step, abs(target) - abs(current)), target)
