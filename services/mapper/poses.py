"""Poses for the mapper: a time-indexed buffer (frames meet the pose of their own instant) and a jump gate.

Pure. A pose sample is (t [s], T_map_camera 4x4, trusted: bool). `PoseBuffer.at(t)` finds the pose of a
frame stamped t: interpolated between the samples around t when they are at most `max_gap` apart,
else the nearest sample within `tolerance`; `None` while a later sample may still come, `NoPose` when
none will. `JumpGate` refuses a pose that moved further than the robot can move since the last
accepted one (a VSLAM relocalisation glitch, a bad odometry sample): the frame is skipped and the new
pose becomes the reference, so a real jump (relocalisation) costs one frame.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass

import numpy as np


class NoPose(LookupError):
    """No pose for this instant (reason: 'no_pose' or 'tracking_lost')."""

    def __init__(self, reason: str, message: str):
        super().__init__(message)
        self.reason = reason


def _interp(Ta: np.ndarray, Tb: np.ndarray, f: float) -> np.ndarray:
    """Rigid interpolation: translation linear, rotation along the geodesic (Rodrigues)."""
    R = Ta[:3, :3].T @ Tb[:3, :3]
    c = max(-1.0, min(1.0, (np.trace(R) - 1.0) / 2.0))
    ang = math.acos(c)
    if ang < 1e-9:
        Rf = np.eye(3)
    else:
        w = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]]) / (2.0 * math.sin(ang))
        K = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
        a = f * ang
        Rf = np.eye(3) + math.sin(a) * K + (1 - math.cos(a)) * (K @ K)
    T = np.eye(4)
    T[:3, :3] = Ta[:3, :3] @ Rf
    T[:3, 3] = (1 - f) * Ta[:3, 3] + f * Tb[:3, 3]
    return T


class PoseBuffer:
    """The last `horizon` seconds of poses, in time order."""

    def __init__(self, horizon: float = 5.0, tolerance: float = 0.03, max_gap: float = 0.2):
        self.horizon, self.tolerance, self.max_gap = horizon, tolerance, max_gap
        self._t: list[float] = []
        self._T: list[np.ndarray] = []
        self._ok: list[bool] = []

    def __len__(self) -> int:
        return len(self._t)

    @property
    def latest(self) -> float:
        return self._t[-1] if self._t else -math.inf

    def add(self, t: float, T_map_camera: np.ndarray, trusted: bool) -> None:
        if self._t and t < self._t[-1]:  # out of order: insert in place
            i = bisect.bisect_right(self._t, t)
            self._t.insert(i, t)
            self._T.insert(i, T_map_camera)
            self._ok.insert(i, trusted)
        else:
            self._t.append(t)
            self._T.append(T_map_camera)
            self._ok.append(trusted)
        cut = bisect.bisect_left(self._t, self._t[-1] - self.horizon)
        if cut:
            del self._t[:cut], self._T[:cut], self._ok[:cut]

    def clear(self) -> None:
        self._t.clear()
        self._T.clear()
        self._ok.clear()

    def at(self, t: float) -> np.ndarray | None:
        """The pose at t, None if it may still arrive; NoPose if there is none or tracking was lost."""
        if not self._t:
            return None
        i = bisect.bisect_left(self._t, t)
        if i < len(self._t) and abs(self._t[i] - t) < 1e-6:  # the pose of this very frame
            if not self._ok[i]:
                raise NoPose("tracking_lost", f"tracking lost at t={t:.3f}")
            return self._T[i]
        # exact or nearest within tolerance
        best = None
        for j in (i - 1, i):
            if 0 <= j < len(self._t) and abs(self._t[j] - t) <= self.tolerance:
                if best is None or abs(self._t[j] - t) < abs(self._t[best] - t):
                    best = j
        if 0 < i < len(self._t) and self._t[i] - self._t[i - 1] <= self.max_gap:
            a, b = i - 1, i
            if not (self._ok[a] and self._ok[b]):
                raise NoPose("tracking_lost", f"tracking lost around t={t:.3f}")
            ta, tb = self._t[a], self._t[b]
            f = 0.0 if tb <= ta else (t - ta) / (tb - ta)
            return _interp(self._T[a], self._T[b], f)
        if best is not None:
            if not self._ok[best]:
                raise NoPose("tracking_lost", f"tracking lost at t={t:.3f}")
            return self._T[best]
        if t > self._t[-1]:
            return None  # the pose of this instant has not arrived yet
        raise NoPose("no_pose", f"no pose within {self.tolerance} s of t={t:.3f}")


@dataclass
class JumpGate:
    """Refuses poses that moved more than max_speed * dt + slack (or turned more than max_turn_rate * dt +
    turn_slack) since the last accepted pose [m/s, m, rad/s, rad]."""

    max_speed: float = 1.0
    slack: float = 0.10
    max_turn_rate: float = 3.0
    turn_slack: float = 0.30
    _t: float | None = None
    _T: np.ndarray | None = None

    def check(self, t: float, T: np.ndarray) -> bool:
        """True to accept; either way T becomes the reference."""
        ok = True
        if self._T is not None and self._t is not None:
            dt = abs(t - self._t)
            dist = float(np.linalg.norm(T[:3, 3] - self._T[:3, 3]))
            R = self._T[:3, :3].T @ T[:3, :3]
            ang = math.acos(max(-1.0, min(1.0, (np.trace(R) - 1.0) / 2.0)))
            ok = dist <= self.max_speed * dt + self.slack and ang <= self.max_turn_rate * dt + self.turn_slack
        self._t, self._T = t, T
        return ok

    def reset(self) -> None:
        self._t, self._T = None, None
