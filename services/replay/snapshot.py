"""Snapshot of a world for people: a top-down map and the camera's view from the start pose.

Writes into a folder: `map.png` (walls: dark = textured, pale blue = plain featureless paint, posters
as magenta strips, objects in their colours, hollow ones as outlines, the robot start as a disc with
a heading line, goals as crosses with names, the shortest route in red), `start_rgb.png`,
`start_depth.png` (colourised, black = invalid) and `snapshot.json` (route length, file names).

Run: python -m replay.snapshot WORLD OUT_DIR [--px-per-m PX] [--seed 0]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import cv2
import numpy as np

from replay import textures as tx
from replay.render import RgbdCamera, camera_pose
from replay.route import NoRoute, robot_route_radius, shortest_route
from replay.world import World, load_world
from runtime.camera import CameraModel

TEXTURED_BGR = (40, 60, 90)
PLAIN_BGR = (215, 190, 160)


def colourise_depth(depth: np.ndarray, depth_max: float = 4.5) -> np.ndarray:
    """BGR image of a depth map [m]: turbo colour map over 0..depth_max, black where 0 (invalid)."""
    d8 = np.clip(depth / depth_max * 255.0, 0, 255).astype(np.uint8)
    out = cv2.applyColorMap(d8, cv2.COLORMAP_TURBO)
    out[depth <= 0] = 0
    return out


def draw_map(world: World, route: np.ndarray | None, radius: float, px_per_m: float = 100.0) -> np.ndarray:
    """Top-down BGR map of the world (row 0 at ymax)."""
    xmin, ymin, xmax, ymax = world.bounds
    W = int(math.ceil((xmax - xmin) * px_per_m))
    H = int(math.ceil((ymax - ymin) * px_per_m))
    floor_rgb = tx.texture_for(world.floor_texture, world.textures).image.reshape(-1, 3).mean(0)
    img = np.empty((H, W, 3), np.uint8)
    img[:] = tuple(int(c) for c in floor_rgb[::-1] * 0.6 + 100)
    shift = 4

    def px(p) -> np.ndarray:
        p = np.asarray(p, float).reshape(-1, 2)
        q = np.stack([(p[:, 0] - xmin) * px_per_m, (ymax - p[:, 1]) * px_per_m], axis=1)
        return np.round(q * (1 << shift)).astype(np.int32)

    plain: dict[str, bool] = {}

    def is_plain(name: str) -> bool:
        if name not in plain:
            plain[name] = tx.texture_for(name, world.textures).featureless
        return plain[name]

    for wl in world.walls:
        poly = wl.polygon()
        cv2.fillPoly(img, [px(poly)], PLAIN_BGR if is_plain(wl.texture) else TEXTURED_BGR, cv2.LINE_AA, shift)
        # faces with their own texture: right face = poly[0]-poly[1], left face = poly[2]-poly[3]
        for face, (i, j) in ((wl.texture_right, (0, 1)), (wl.texture_left, (2, 3))):
            if face is not None:
                col = PLAIN_BGR if is_plain(face) else TEXTURED_BGR
                cv2.polylines(img, [px(poly[[i, j]])], False, col, 3, cv2.LINE_AA, shift)
    for ps in world.posters:
        c, s = math.cos(ps.theta), math.sin(ps.theta)
        right = np.array([s, -c])
        ctr = np.array([ps.x, ps.y]) + 0.03 * np.array([c, s])
        a, b = ctr - 0.5 * ps.width * right, ctr + 0.5 * ps.width * right
        cv2.polylines(img, [px(np.stack([a, b]))], False, (200, 0, 200), 4, cv2.LINE_AA, shift)
    for o in world.objects:
        col = tuple(int(v) for v in o.rgb[::-1])
        # objects are a few cm: draw at least 5 px across so they can be seen
        scale = max(1.0, 0.05 * px_per_m / max(o.size * px_per_m, 1e-9))
        outline = (o.footprint() - [o.x, o.y]) * scale + [o.x, o.y]
        if o.hollow:
            cv2.polylines(img, [px(outline)], True, col, 2, cv2.LINE_AA, shift)
        else:
            cv2.fillPoly(img, [px(outline)], col, cv2.LINE_AA, shift)
            cv2.polylines(img, [px(outline)], True, (0, 0, 0), 1, cv2.LINE_AA, shift)
    if route is not None:
        cv2.polylines(img, [px(route)], False, (30, 30, 220), 2, cv2.LINE_AA, shift)
    sx, sy, sth = world.start
    cv2.circle(img, tuple(px((sx, sy))[0]), int(radius * px_per_m * (1 << shift)), (0, 140, 0), 2, cv2.LINE_AA, shift)
    tip = (sx + 0.35 * math.cos(sth), sy + 0.35 * math.sin(sth))
    cv2.line(img, tuple(px((sx, sy))[0]), tuple(px(tip)[0]), (0, 140, 0), 2, cv2.LINE_AA, shift)
    for name, (gx, gy, gth) in world.goals.items():
        p = px((gx, gy))[0] >> shift
        cv2.drawMarker(img, (int(p[0]), int(p[1])), (150, 0, 0), cv2.MARKER_TILTED_CROSS, 18, 2, cv2.LINE_AA)
        if gth is not None:
            tip = (gx + 0.3 * math.cos(gth), gy + 0.3 * math.sin(gth))
            cv2.line(img, tuple(px((gx, gy))[0]), tuple(px(tip)[0]), (150, 0, 0), 2, cv2.LINE_AA, shift)
        cv2.putText(img, name, (int(p[0]) + 8, int(p[1]) - 8), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (150, 0, 0), 1, cv2.LINE_AA)
    # 1 m grid ticks along the border
    for x in range(math.ceil(xmin), math.floor(xmax) + 1):
        u = int((x - xmin) * px_per_m)
        cv2.line(img, (u, H - 1), (u, H - 8), (0, 0, 0), 1)
    for y in range(math.ceil(ymin), math.floor(ymax) + 1):
        v = int((ymax - y) * px_per_m)
        cv2.line(img, (0, v), (7, v), (0, 0, 0), 1)
    return img


def write_snapshot(world: World, out_dir: str | Path, robot=None, px_per_m: float | None = None, seed: int = 0) -> dict:
    """Write map.png, start_rgb.png, start_depth.png and snapshot.json into out_dir; returns the summary.

    px_per_m defaults to a scale that makes the map's longer side about 800 px (at least 100 px/m).
    """
    if px_per_m is None:
        xmin, ymin, xmax, ymax = world.bounds
        px_per_m = max(100.0, 800.0 / max(xmax - xmin, ymax - ymin))
    if robot is None:
        from runtime.robot import load_robot

        robot = load_robot()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    radius = robot_route_radius(robot)
    summary: dict = {"world": world.name, "route_radius_m": round(radius, 4)}
    try:
        length, route = shortest_route(world, radius)
        summary["shortest_route_m"] = round(length, 4)
    except NoRoute as e:
        route = None
        summary["shortest_route_m"] = None
        summary["route_error"] = str(e)
    cv2.imwrite(str(out / "map.png"), draw_map(world, route, radius, px_per_m))
    cam = RgbdCamera(world, CameraModel.from_robot(robot.camera))
    rgb, depth = cam.capture(camera_pose(*world.start, robot.camera.T_base_camera()), np.random.default_rng(seed))
    cv2.imwrite(str(out / "start_rgb.png"), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    cv2.imwrite(str(out / "start_depth.png"), colourise_depth(depth, robot.camera.depth_max))
    summary["files"] = ["map.png", "start_rgb.png", "start_depth.png"]
    summary["start_depth_valid_fraction"] = round(float((depth > 0).mean()), 3)
    (out / "snapshot.json").write_text(json.dumps(summary, indent=2) + "\n")
    return summary


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="Top-down map and start view of a world")
    ap.add_argument("world", help="shipped world name or path to a world file")
    ap.add_argument("out_dir")
    ap.add_argument("--px-per-m", type=float, default=None, help="map scale (default: about 800 px)")
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args(argv)
    s = write_snapshot(load_world(a.world), a.out_dir, px_per_m=a.px_per_m, seed=a.seed)
    print(json.dumps(s))
    return 0


if __name__ == "__main__":
    sys.exit(main())
