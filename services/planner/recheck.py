"""Independent re-check of a returned path along the motion model (tests and the benchmark).

Written apart from the planner on purpose: plain loops generate the poses the robot passes through
(turns in place at `angle_step`, straight parts at `step`, as `planner.motion` defines the motion),
the footprint test is brute force over every masked cell (point-to-box distance), and the MAM is
whatever function the caller gives (`mam.reference.predict_reference` on small maps, the library's
exact kernel on large ones). Returns the violations found, as readable strings; none means the path
keeps every constraint at that resolution.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from planner.grid import PlanningGrid
from planner.motion import Motion, PathState


def _boxes(mask: np.ndarray, grid: PlanningGrid) -> tuple[np.ndarray, ...]:
    rows, cols = np.nonzero(mask)
    ox, oy = grid.origin
    res = grid.resolution
    return ox + cols * res, ox + (cols + 1) * res, oy + rows * res, oy + (rows + 1) * res


def _min_box_distance(x: float, y: float, boxes) -> float:
    x0, x1, y0, y1 = boxes
    if x0.size == 0:
        return math.inf
    dx = np.maximum(np.maximum(x0 - x, 0.0), x - x1)
    dy = np.maximum(np.maximum(y0 - y, 0.0), y - y1)
    return float(np.sqrt(np.min(dx * dx + dy * dy)))


def motion_poses(states: list[PathState], step: float, angle_step: float) -> list[tuple[float, float, float, int]]:
    """Every pose the robot passes through (x, y, theta, index of the state its motion ends at)."""
    out = [(states[0].x, states[0].y, states[0].theta, 0)]
    for i in range(1, len(states)):
        a, b = states[i - 1], states[i]
        if b.motion == Motion.TURN:
            n = max(1, math.ceil(abs(b.turn) / angle_step))
            for k in range(n + 1):
                out.append((a.x, a.y, a.theta + b.turn * (k / n), i))
        else:
            n = max(1, math.ceil(math.hypot(b.x - a.x, b.y - a.y) / step))
            for k in range(n + 1):
                t = k / n
                out.append((a.x + (b.x - a.x) * t, a.y + (b.y - a.y) * t, a.theta, i))
        out.append((b.x, b.y, b.theta, i))
    return out


def recheck(
    states: list[PathState],
    grid: PlanningGrid,
    occupied_radius: float,
    min_map_points: int,
    mam_fn: Callable[[np.ndarray], np.ndarray] | None,
    unknown_blocked: bool = True,
    unknown_radius: float = 0.0,
    step: float = 0.01,
    angle_step: float = math.radians(1.0),
) -> list[str]:
    """Violations of the path: motion model, footprint + clearance, unexplored space, MAM >= lambda."""
    bad: list[str] = []
    if not states:
        return ["empty path"]
    if states[0].motion != Motion.START:
        bad.append(f"state 0 is {states[0].motion.name}, not START")
    for i in range(1, len(states)):
        a, b = states[i - 1], states[i]
        if b.motion == Motion.TURN:
            if (b.x, b.y) != (a.x, a.y):
                bad.append(f"state {i}: a turn moves the robot")
            if abs(b.turn) > math.pi + 1e-12 or abs(math.remainder(a.theta + b.turn - b.theta, 2 * math.pi)) > 1e-9:
                bad.append(f"state {i}: turn {b.turn} from {a.theta} does not end at {b.theta}")
        elif b.motion in (Motion.FORWARD, Motion.BACKWARD):
            if b.theta != a.theta:
                bad.append(f"state {i}: heading changes on a straight part")
            d = math.hypot(b.x - a.x, b.y - a.y)
            if d > 1e-9:
                along = math.atan2(b.y - a.y, b.x - a.x) + (math.pi if b.motion == Motion.BACKWARD else 0.0)
                if abs(math.remainder(along - a.theta, 2 * math.pi)) > 1e-6:
                    bad.append(f"state {i}: {b.motion.name} but heading {a.theta:.6f} vs direction {along:.6f}")
        else:
            bad.append(f"state {i}: motion {b.motion!r}")
    poses = motion_poses(states, step, angle_step)
    occ = _boxes(grid.occupied, grid)
    unk = _boxes(grid.unknown, grid) if unknown_blocked else None
    x0, y0, x1, y1 = grid.extent
    for x, y, th, i in poses:
        d = _min_box_distance(x, y, occ)
        if d < occupied_radius:
            bad.append(f"state {i}: pose ({x:.4f}, {y:.4f}, {th:.4f}) is {d:.4f} m from an occupied cell")
            continue
        if unk is not None:
            r, c = math.floor((y - y0) / grid.resolution), math.floor((x - x0) / grid.resolution)
            rows, cols = grid.shape
            if not (0 <= r < rows and 0 <= c < cols) or grid.unknown[r, c]:
                bad.append(f"state {i}: pose ({x:.4f}, {y:.4f}) is in unexplored space")
                continue
            if unknown_radius > 0 and (min(x - x0, x1 - x, y - y0, y1 - y) < unknown_radius
                                       or _min_box_distance(x, y, unk) < unknown_radius):
                bad.append(f"state {i}: pose ({x:.4f}, {y:.4f}) is within {unknown_radius} m of unexplored space")
    if min_map_points > 0 and mam_fn is not None:
        arr = np.array([p[:3] for p in poses], dtype=np.float64)
        uniq, inv = np.unique(arr, axis=0, return_inverse=True)
        vals = np.asarray(mam_fn(uniq))[inv.reshape(-1)]
        for (x, y, th, i), v in zip(poses, vals.tolist(), strict=True):
            if v < min_map_points:
                bad.append(f"state {i}: pose ({x:.4f}, {y:.4f}, {th:.4f}) predicts {v} < {min_map_points} map points")
        own = np.asarray(mam_fn(np.array([s.pose for s in states], dtype=np.float64)))
        for i, (s, v) in enumerate(zip(states, own.tolist(), strict=True)):
            if s.mam != v:
                bad.append(f"state {i}: reports {s.mam} map points, the MAM says {v}")
    return bad
