"""The executive's pose of base_link in `map`: the last trusted VSLAM pose, carried forward by wheel odometry.

Pure. VSLAM gives the pose of a camera frame some time after it was taken (and not at all while it is
lost); the wheels give a smooth, drifting pose in `odom` at 50 Hz. The estimate is the VSLAM pose at its
frame time composed with the odometry increment from that time to now (odometry interpolated in its
history), so control never waits for a frame and never uses ground truth. While VSLAM is lost, the
estimate is odometry alone from the last trusted frame (`dead_reckoning` True): good enough to turn back
toward a well-tracked heading or retrace the way it came.
"""

from __future__ import annotations

import bisect
import math
from collections import deque
from dataclasses import dataclass

Pose2 = tuple[float, float, float]  # x [m], y [m], theta [rad]


def wrap(a: float) -> float:
    """Angle in [-pi, pi]."""
    return math.remainder(a, 2.0 * math.pi)


def compose(a: Pose2, b: Pose2) -> Pose2:
    """a (+) b: b expressed in a's frame, as a pose in a's parent frame."""
    c, s = math.cos(a[2]), math.sin(a[2])
    return a[0] + c * b[0] - s * b[1], a[1] + s * b[0] + c * b[1], wrap(a[2] + b[2])


def inverse(a: Pose2) -> Pose2:
    c, s = math.cos(a[2]), math.sin(a[2])
    return -c * a[0] - s * a[1], s * a[0] - c * a[1], wrap(-a[2])


def between(a: Pose2, b: Pose2) -> Pose2:
    """The motion from a to b, in a's frame (a^-1 (+) b)."""
    return compose(inverse(a), b)


def interpolate(a: Pose2, b: Pose2, f: float) -> Pose2:
    return a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1]), wrap(a[2] + f * wrap(b[2] - a[2]))


@dataclass
class PoseEstimate:
    pose: Pose2  # base_link in map
    stamp: float  # robot time of the newest input it uses [s]
    vslam_stamp: float  # time of the VSLAM frame it is anchored on [s]
    dead_reckoning: bool  # True: VSLAM is not tracking, odometry alone since vslam_stamp


class PoseEstimator:
    def __init__(self, history: float = 5.0):
        self.history = history  # seconds of odometry kept to reach back to a frame's time
        self._odom: deque[tuple[float, Pose2]] = deque()
        self._t: list[float] = []
        self._anchor: tuple[Pose2, Pose2, float] | None = None  # (map pose, odom pose at that time, stamp)
        self.tracking = False

    def add_odom(self, t: float, pose_odom: Pose2) -> None:
        if self._odom and t <= self._odom[-1][0]:
            return  # a late or repeated sample
        if self._odom and _jumped(self._odom[-1][1], pose_odom):
            # odometry started over (the bridge reconnected and rebased): carry the estimate across
            est = self.estimate()
            self._odom.clear()
            if est is not None:
                self._anchor = (est.pose, pose_odom, t)
        self._odom.append((t, pose_odom))
        while self._odom and self._odom[0][0] < t - self.history:
            self._odom.popleft()
        self._t = [s for s, _ in self._odom]

    def odom_at(self, t: float) -> Pose2 | None:
        """Odometry at time t, interpolated; the nearest end when t is outside the history (None if empty)."""
        if not self._odom:
            return None
        i = bisect.bisect_left(self._t, t)
        if i <= 0:
            return self._odom[0][1]
        if i >= len(self._odom):
            return self._odom[-1][1]
        (t0, p0), (t1, p1) = self._odom[i - 1], self._odom[i]
        return interpolate(p0, p1, (t - t0) / (t1 - t0) if t1 > t0 else 1.0)

    def add_vslam(self, t: float, pose_map: Pose2, trusted: bool) -> None:
        """A VSLAM pose of the frame taken at t; untrusted (lost) poses only switch to dead reckoning."""
        self.tracking = trusted
        if not trusted:
            return
        odom = self.odom_at(t)
        self._anchor = (pose_map, odom if odom is not None else (0.0, 0.0, 0.0), t)

    def estimate(self) -> PoseEstimate | None:
        if self._anchor is None:
            return None
        pose_map, odom_then, t_anchor = self._anchor
        if not self._odom:
            return PoseEstimate(pose_map, t_anchor, t_anchor, not self.tracking)
        t_now, odom_now = self._odom[-1]
        return PoseEstimate(compose(pose_map, between(odom_then, odom_now)), max(t_now, t_anchor), t_anchor,
                            not self.tracking)


def _jumped(a: Pose2, b: Pose2, limit: float = 0.5) -> bool:
    """Odometry moved further between two samples (20 ms apart) than a robot can: it was reset."""
    return math.hypot(b[0] - a[0], b[1] - a[1]) > limit
