"""Camera and robot pose sequences for driving a simulated robot along routes (pure helpers).

Poses are planar robot poses (x, y [m], theta [rad]) of base_link in the world frame; combine with
the robot's T_base_camera (render.camera_pose) for optical-frame poses.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np


def wrap(a: float) -> float:
    """Angle wrapped to (-pi, pi]."""
    return math.atan2(math.sin(a), math.cos(a))


def _turn(poses: list, theta_to: float, turn_step: float, direction: str = "short") -> None:
    x, y, th = poses[-1]
    d = wrap(theta_to - th)
    if direction == "ccw" and d < 0:
        d += 2 * math.pi
    elif direction == "cw" and d > 0:
        d -= 2 * math.pi
    n = int(math.ceil(abs(d) / turn_step - 1e-9))
    for k in range(1, n + 1):
        poses.append((x, y, wrap(th + d * k / n)))


def _line(poses: list, x1: float, y1: float, step: float, turn_step: float, backward: bool) -> None:
    x0, y0, _ = poses[-1]
    L = math.hypot(x1 - x0, y1 - y0)
    if L < 1e-9:
        return
    h = math.atan2(y1 - y0, x1 - x0) + (math.pi if backward else 0.0)
    _turn(poses, h, turn_step)
    th = poses[-1][2]
    n = int(math.ceil(L / step - 1e-9))
    for k in range(1, n + 1):
        poses.append((x0 + (x1 - x0) * k / n, y0 + (y1 - y0) * k / n, th))


def follow_polyline(poly: np.ndarray, theta0: float, step: float = 0.05, turn_step: float = math.radians(3),
                    theta_end: float | None = None) -> list[tuple[float, float, float]]:
    """Drive forward along a polyline (K, 2): turn in place at vertices (<= turn_step), move <= step [m]."""
    poses = [(float(poly[0][0]), float(poly[0][1]), float(theta0))]
    for p in poly[1:]:
        _line(poses, float(p[0]), float(p[1]), step, turn_step, backward=False)
    if theta_end is not None:
        _turn(poses, theta_end, turn_step)
    return poses


def drive(start: tuple[float, float, float], legs: Sequence[tuple], step: float = 0.05,
          turn_step: float = math.radians(3)) -> list[tuple[float, float, float]]:
    """Poses of a scripted drive. Legs: ("forward", x, y), ("backward", x, y) (straight, after turning in
    place to face along / against the motion), ("turn", theta, "cw" | "ccw" | "short")."""
    poses = [tuple(float(v) for v in start)]
    for leg in legs:
        kind = leg[0]
        if kind in ("forward", "backward"):
            _line(poses, float(leg[1]), float(leg[2]), step, turn_step, backward=kind == "backward")
        elif kind == "turn":
            _turn(poses, float(leg[1]), turn_step, leg[2] if len(leg) > 2 else "short")
        else:
            raise ValueError(f"unknown leg {kind!r}")
    return poses  # type: ignore[return-value]


def waypoint_poses(waypoints: Sequence[tuple[float, float, float]], step: float = 0.05,
                   turn_step: float = math.radians(3)) -> list[tuple[float, float, float]]:
    """Poses along (x, y, theta) waypoints, as `timed_poses` drives them but spaced by distance: a waypoint
    at the previous position turns in place (the short way, <= turn_step), else position and heading move
    together (<= step [m] apart)."""
    w = [tuple(float(v) for v in p) for p in waypoints]
    poses = [w[0]]
    for x1, y1, th1 in w[1:]:
        x0, y0, th0 = poses[-1]
        L = math.hypot(x1 - x0, y1 - y0)
        if L < 1e-9:
            _turn(poses, th1, turn_step)
            continue
        d = wrap(th1 - th0)
        n = max(int(math.ceil(L / step - 1e-9)), int(math.ceil(abs(d) / turn_step - 1e-9)), 1)
        for k in range(1, n + 1):
            poses.append((x0 + (x1 - x0) * k / n, y0 + (y1 - y0) * k / n, wrap(th0 + d * k / n)))
    return poses


def timed_poses(waypoints: Sequence[tuple[float, float, float]], speed: float, rate: float,
                angular_speed: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Sample (x, y, theta) waypoints at `rate` [Hz] moving at `speed` [m/s] / `angular_speed` [rad/s].

    Between consecutive waypoints position and heading are interpolated linearly; the time of a leg is
    the longer of its translation and rotation times. Returns (t (N,) [s], poses (N, 3)).
    """
    if speed <= 0 or rate <= 0 or angular_speed <= 0:
        raise ValueError("speed, rate and angular_speed must be > 0")
    w = np.asarray(waypoints, float)
    times = [0.0]
    for a, b in zip(w[:-1], w[1:], strict=True):
        dt = max(math.hypot(b[0] - a[0], b[1] - a[1]) / speed, abs(wrap(b[2] - a[2])) / angular_speed)
        times.append(times[-1] + dt)
    T = times[-1]
    ts = np.arange(0.0, T + 1e-9, 1.0 / rate)
    out = np.empty((len(ts), 3))
    seg = np.clip(np.searchsorted(times, ts, side="right") - 1, 0, len(w) - 2) if len(w) > 1 else np.zeros(len(ts), int)
    for i, (t, s) in enumerate(zip(ts, seg, strict=True)):
        if len(w) == 1:
            out[i] = w[0]
            continue
        t0, t1 = times[s], times[s + 1]
        f = 0.0 if t1 <= t0 else min(max((t - t0) / (t1 - t0), 0.0), 1.0)
        a, b = w[s], w[s + 1]
        out[i] = (a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1]), wrap(a[2] + f * wrap(b[2] - a[2])))
    return ts, out


def polyline_waypoints(poly: np.ndarray, theta0: float, theta_end: float | None = None) -> list[tuple[float, float, float]]:
    """(x, y, theta) waypoints that drive a polyline forward: turn in place at each vertex, then go straight."""
    wps = [(float(poly[0][0]), float(poly[0][1]), float(theta0))]
    for p in poly[1:]:
        x0, y0, th = wps[-1]
        x1, y1 = float(p[0]), float(p[1])
        if math.hypot(x1 - x0, y1 - y0) < 1e-9:
            continue
        h = math.atan2(y1 - y0, x1 - x0)
        if abs(wrap(h - th)) > 1e-9:
            wps.append((x0, y0, h))
        wps.append((x1, y1, h))
    if theta_end is not None and abs(wrap(theta_end - wps[-1][2])) > 1e-9:
        wps.append((wps[-1][0], wps[-1][1], float(theta_end)))
    return wps
