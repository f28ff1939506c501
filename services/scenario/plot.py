"""One picture per trial: the world, the shortest route, the planned paths, the travelled path coloured by the
associated map points VSLAM reported along it, the VSLAM estimate, lost frames and collisions.

Drawn with OpenCV over the simulator's top-down map (replay.snapshot.draw_map), so it needs no plotting
library. Colours of the travelled path: the associated map points of the nearest frame on a turbo scale
from 0 (dark blue) to `points_max` (dark red), with lambda and the proximity floor marked on the bar; the
route in red, planned paths in blue, the VSLAM estimate (brought into the world frame from the start pose)
in grey, LOST frames as black crosses, collisions as red rings.
"""

from __future__ import annotations

import bisect
import math
from pathlib import Path

import cv2
import numpy as np

from replay.route import NoRoute, robot_route_radius, shortest_route
from replay.snapshot import draw_map
from scenario.score import map_to_world


def plot_trial(res, cfg, out: str | Path, px_per_m: float = 100.0, points_max: int = 400) -> Path:
    rec, world = res.record, res.world
    radius = robot_route_radius()
    try:
        _, route = shortest_route(world, radius, goal=world.goal(cfg.goal)[:2])
    except NoRoute:
        route = None
    img = draw_map(world, route, radius, px_per_m)
    xmin, ymin, xmax, ymax = world.bounds
    shift = 4

    def px(p) -> np.ndarray:
        p = np.asarray(p, float).reshape(-1, 2)
        q = np.stack([(p[:, 0] - xmin) * px_per_m, (ymax - p[:, 1]) * px_per_m], axis=1)
        return np.round(q * (1 << shift)).astype(np.int32)

    for path in rec.planned_paths:
        pts = np.array([map_to_world(rec.start_world, p)[:2] for p in path])
        if len(pts) > 1:
            cv2.polylines(img, [px(pts)], False, (200, 120, 40), 1, cv2.LINE_AA, shift)
    if rec.vslam:
        est = np.array([map_to_world(rec.start_world, p)[:2] for _, p in rec.vslam])
        cv2.polylines(img, [px(est)], False, (120, 120, 120), 1, cv2.LINE_AA, shift)
    times = [t for t, _, _ in rec.tracking]
    counts = [n for _, _, n in rec.tracking]
    for (t0, p0), (_, p1) in zip(rec.truth, rec.truth[1:], strict=False):
        if math.hypot(p1[0] - p0[0], p1[1] - p0[1]) < 1e-4 and t0 % 0.5 > 0.02:
            continue
        n = counts[max(0, min(len(counts) - 1, bisect.bisect_left(times, t0) - 1))] if counts else 0
        col = _turbo(n / points_max)
        cv2.line(img, tuple(px(p0[:2])[0]), tuple(px(p1[:2])[0]), col, 3, cv2.LINE_AA, shift)
    truth_t = [t for t, _ in rec.truth]
    for t, st, _ in rec.tracking:
        if st == "lost":
            i = max(0, min(len(rec.truth) - 1, bisect.bisect_left(truth_t, t)))
            q = px(rec.truth[i][1][:2])[0] >> shift
            cv2.drawMarker(img, (int(q[0]), int(q[1])), (0, 0, 0), cv2.MARKER_CROSS, 10, 2)
    for t, _what in rec.collisions:
        i = max(0, min(len(rec.truth) - 1, bisect.bisect_left(truth_t, t)))
        q = px(rec.truth[i][1][:2])[0] >> shift
        cv2.circle(img, (int(q[0]), int(q[1])), 10, (0, 0, 230), 2, cv2.LINE_AA)
    img = _legend(img, res, cfg, points_max)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    if not cv2.imwrite(str(out), img):
        raise OSError(f"cannot write {out}")
    return out


def _turbo(f: float) -> tuple[int, int, int]:
    v = np.uint8(max(0, min(255, round(f * 255))))
    c = cv2.applyColorMap(np.array([[v]], np.uint8), cv2.COLORMAP_TURBO)[0, 0]
    return int(c[0]), int(c[1]), int(c[2])


def _legend(img: np.ndarray, res, cfg, points_max: int) -> np.ndarray:
    f = res.fields
    lines = [
        f"{cfg.world} -> {cfg.goal}, seed {res.seed}, {'naive (no feature constraint)' if cfg.naive else f'lambda {cfg.lam}'}",
        ("SUCCESS" if f["success"] else f"FAILED: {f['failure_cause']}") + f"  {f['path_length_m']:.2f} m, "
        f"{f['time_s']:.1f} s, {f['replans']} replans, {f['proximity_explorations']} proximity explorations, "
        f"{f['frames_lost']} frames lost, max pose error {f['max_pose_error_m']:.3f} m",
        "red: shortest route   blue: planned paths   grey: VSLAM estimate   x: LOST frame   ring: collision",
    ]
    pad = 22 * len(lines) + 50
    h, w = img.shape[:2]
    out = np.full((h + pad, max(w, 760), 3), 255, np.uint8)
    out[:h, :w] = img
    for i, s in enumerate(lines):
        cv2.putText(out, s, (8, h + 18 + 22 * i), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 1, cv2.LINE_AA)
    y = h + 22 * len(lines) + 12
    x0, x1 = 8, min(out.shape[1] - 8, 408)
    for x in range(x0, x1):
        out[y:y + 12, x] = _turbo((x - x0) / (x1 - x0))
    cv2.putText(out, f"associated map points 0 .. {points_max}", (x1 + 8, y + 11), cv2.FONT_HERSHEY_SIMPLEX, 0.4,
                (0, 0, 0), 1, cv2.LINE_AA)
    for val, name in ((cfg.lam, "lambda"), (cfg.proximity_floor, "floor")):
        if 0 < val < points_max:
            xv = x0 + int((x1 - x0) * val / points_max)
            cv2.line(out, (xv, y - 3), (xv, y + 15), (0, 0, 0), 1)
            cv2.putText(out, name, (xv - 12, y + 27), cv2.FONT_HERSHEY_SIMPLEX, 0.35, (0, 0, 0), 1, cv2.LINE_AA)
    return out
