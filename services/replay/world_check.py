"""World check: does a world make the distance-optimal route lose visual tracking, and does a
feature-aware route keep it? Counts what the rendered camera sees, nothing scripted.

The shortest route (replay.route) is driven forward (turning in place at its vertices); the
feature-aware route is the world file's `detour` waypoints (the paper's manoeuvre of backing into
the corner while looking at the feature-rich corridor, then turning through the textured side). Both are rendered with the noisy sensor model and checked with ORB
(1000 features, ratio-test matches between consecutive frames; ORB-SLAM2 loses tracking with fewer
than 30 inliers).

Run: python -m replay.world_check [paper_env1 paper_env2] [--width 640] [--step 0.1] [--turn-deg 5]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time

import numpy as np

from replay.features import track_features
from replay.render import RgbdCamera
from replay.route import robot_route_radius, shortest_route
from replay.trajectory import follow_polyline, waypoint_poses
from replay.world import World, load_world
from runtime.camera import CameraModel

#: the waypoints path of a world file that is its feature-aware drive
DETOUR_PATH = "detour"


def detour_waypoints(world: World) -> list[tuple[float, float, float]]:
    """The world's feature-aware drive: its `detour` waypoints (KeyError naming the world if it has none)."""
    if DETOUR_PATH not in world.waypoints:
        raise KeyError(f"world {world.name} has no waypoints path {DETOUR_PATH!r} (its feature-aware drive)")
    return world.waypoints[DETOUR_PATH]


#: the corner the shortest route turns around (world frame, m)
CORNERS: dict[str, tuple[float, float]] = {"paper_env1": (5.0, 1.6), "paper_env2": (7.3, 1.8)}


def check_world(name: str, width: int = 640, step: float = 0.1, turn_step: float = math.radians(5),
                seed: int = 0, robot=None, world: World | None = None,
                routes: tuple[str, ...] = ("shortest", "feature_aware"), within_m: float | None = None) -> dict:
    """Render the routes of a world and summarise ORB counts. Returns a plain dict (see keys).

    `name` selects the detour and corner; `world` (default: the shipped world `name`) may be a
    modified copy. `within_m` keeps only the poses within that distance of the corner.
    """
    if robot is None:
        from runtime.robot import load_robot

        robot = load_robot()
    world = world if world is not None else load_world(name)
    T_bc = robot.camera.T_base_camera()
    cam = RgbdCamera(world, CameraModel.from_robot(robot.camera, width))
    length, poly = shortest_route(world, robot_route_radius(robot))
    goal_theta = world.goal("goal")[2]
    makers = {
        "shortest": lambda: follow_polyline(poly, world.start[2], step, turn_step),
        "feature_aware": lambda: waypoint_poses(detour_waypoints(world), step, turn_step),
    }
    runs = {k: makers[k]() for k in routes}
    if within_m is not None:
        c = np.array(CORNERS[name])
        runs = {k: [p for p in v if math.hypot(p[0] - c[0], p[1] - c[1]) <= within_m] for k, v in runs.items()}
    out: dict = {"world": name, "width": width, "step_m": step, "turn_step_deg": math.degrees(turn_step),
                 "shortest_length_m": round(length, 4), "goal_theta": goal_theta}
    corner = np.array(CORNERS[name])
    for key, poses in runs.items():
        tr = track_features(cam, T_bc, poses, np.random.default_rng(seed))
        m = tr.matches[1:]
        i = int(np.argmin(m)) + 1
        xy = np.array([p[:2] for p in poses])
        travelled = float(np.sum(np.linalg.norm(np.diff(xy, axis=0), axis=1)))
        out[key] = {
            "frames": len(poses),
            "length_m": round(travelled, 3),
            "min_matches": int(m.min()),
            "min_matches_pose": [round(v, 3) for v in poses[i]],
            "min_matches_corner_dist_m": round(float(np.linalg.norm(xy[i] - corner)), 3),
            "frames_below_30_matches": int((m < 30).sum()),
            "min_keypoints": int(tr.keypoints.min()),
            "median_matches": float(np.median(m)),
            "min_pnp_inliers": int(tr.inliers[1:].min()),
            "frames_below_30_inliers": int((tr.inliers[1:] < 30).sum()),
        }
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("worlds", nargs="*", default=sorted(CORNERS))
    ap.add_argument("--width", type=int, default=640)
    ap.add_argument("--step", type=float, default=0.1)
    ap.add_argument("--turn-deg", type=float, default=5.0)
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args(argv)
    import cv2

    cv2.setNumThreads(1)
    results = []
    for name in a.worlds:
        t0 = time.perf_counter()
        r = check_world(name, a.width, a.step, math.radians(a.turn_deg), a.seed)
        r["seconds"] = round(time.perf_counter() - t0, 1)
        results.append(r)
        for key in ("shortest", "feature_aware"):
            s = r[key]
            print(f"{name:11s} {key:14s} frames {s['frames']:4d}  length {s['length_m']:6.2f} m  "
                  f"min matches {s['min_matches']:4d} at {s['min_matches_pose']} "
                  f"({s['min_matches_corner_dist_m']:.2f} m from corner)  frames<30 {s['frames_below_30_matches']:3d}  "
                  f"min PnP inliers {s['min_pnp_inliers']:4d}")
    print(json.dumps(results))
    return 0


if __name__ == "__main__":
    sys.exit(main())
