"""Benchmark: complete noisy RGB-D frames per second on one core (render + sensor model).

Frames are rendered at distinct poses along each world's shortest route (start to goal, heading
along the route) at 640x480 and 320x240. Scene construction (texture baking) is done once per world
and excluded; everything from the pose to the noisy (rgb uint8, depth float32) pair is included.
Prints a table, then as the very last line one JSON object: `rgbd_fps_<width>` (wall clock),
`rgbd_fps_<width>_cpu` (per second of process CPU time: the one-core cost when the machine is shared),
frame time median / p95, the 1-minute load average, and the parameters.

Run: python -m replay.bench_sim [--frames 120] [--worlds paper_env1 maze] [--seed 0]
"""

from __future__ import annotations

from runtime.threads import single_threaded_math

single_threaded_math()  # before numpy loads

import argparse  # noqa: E402
import json  # noqa: E402
import os  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import cv2  # noqa: E402
import numpy as np  # noqa: E402

from replay.render import RgbdCamera, Scene, camera_pose  # noqa: E402
from replay.route import resample_polyline, robot_route_radius, shortest_route  # noqa: E402
from replay.world import load_world  # noqa: E402
from runtime.camera import CameraModel  # noqa: E402


def route_poses(world, radius: float, n: int) -> list[tuple[float, float, float]]:
    """n distinct (x, y, theta) poses along the shortest route, heading along it."""
    _, poly = shortest_route(world, radius)
    total = float(np.sum(np.linalg.norm(np.diff(poly, axis=0), axis=1)))
    pts = resample_polyline(poly, total / max(n, 1))[:n + 1]
    poses = []
    for a, b in zip(pts[:-1], pts[1:], strict=True):
        poses.append((float(a[0]), float(a[1]), float(np.arctan2(b[1] - a[1], b[0] - a[0]))))
    return poses[:n]


def bench(worlds: list[str], frames: int, seed: int, widths=(640, 320)) -> dict:
    from runtime.robot import load_robot

    robot = load_robot()
    T_bc = robot.camera.T_base_camera()
    radius = robot_route_radius(robot)
    rows = []
    totals: dict[int, list[float]] = {w: [] for w in widths}
    cpu: dict[int, float] = {w: 0.0 for w in widths}
    for name in worlds:
        world = load_world(name)
        t0 = time.perf_counter()
        scene = Scene(world)
        build_s = time.perf_counter() - t0
        poses = route_poses(world, radius, frames)
        for width in widths:
            cam = RgbdCamera(scene, CameraModel.from_robot(robot.camera, width))
            rng = np.random.default_rng(seed)
            cam.capture(camera_pose(*poses[0], T_bc), rng)  # warm-up (noise bank, caches)
            dts = []
            c0 = time.process_time()
            for p in poses:
                T = camera_pose(*p, T_bc)
                t1 = time.perf_counter()
                rgb, depth = cam.capture(T, rng)
                dts.append(time.perf_counter() - t1)
            cpu_s = time.process_time() - c0
            cpu[width] += cpu_s
            assert rgb.shape[1] == width and depth.dtype == np.float32
            dts_ms = np.array(dts) * 1e3
            totals[width].extend(dts)
            rows.append({"world": name, "width": width, "height": rgb.shape[0], "frames": len(dts),
                         "fps": len(dts) / float(np.sum(dts)), "fps_cpu": len(dts) / cpu_s, "frame_ms_median": float(np.median(dts_ms)),
                         "frame_ms_p95": float(np.percentile(dts_ms, 95)), "scene_build_s": build_s,
                         "faces": len(scene.faces)})
    out = {f"rgbd_fps_{w}": len(totals[w]) / float(np.sum(totals[w])) for w in widths}
    # frames per second of process CPU time: the one-core cost, less sensitive to a shared machine
    out.update({f"rgbd_fps_{w}_cpu": len(totals[w]) / cpu[w] for w in widths})
    out["load_average_1min"] = os.getloadavg()[0]
    for w in widths:
        ms = np.array(totals[w]) * 1e3
        out[f"rgbd_frame_ms_{w}_median"] = float(np.median(ms))
        out[f"rgbd_frame_ms_{w}_p95"] = float(np.percentile(ms, 95))
    out["per_world"] = rows
    out["params"] = {"worlds": worlds, "frames_per_world": frames, "seed": seed, "threads": 1,
                     "sensor_model": "Kinect v1 noise + quantisation + dropouts, colour noise",
                     "poses": "distinct, along the shortest route", "opencv": cv2.__version__}
    return out


def physics_rate(world_name: str, duration: float, seed: int) -> dict:
    """Physics step rate at dt = 1 ms with IR and IMU read at 50 Hz (replay.bench_physics has the full table)."""
    from replay.bench_physics import run
    from replay.physics import Physics, PhysicsParams
    from replay.world import load_world
    from runtime.robot import load_robot

    w = load_world(world_name)
    ph = Physics(load_robot(), w.wall_polygons(), w.objects, rng=np.random.default_rng(seed), start=tuple(w.start),
                 params=PhysicsParams())
    return run(ph, 0.001, duration, 20, 20, seed)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="RGB-D simulator frame rate on one core")
    ap.add_argument("--frames", type=int, default=120)
    ap.add_argument("--worlds", nargs="+", default=["paper_env1", "maze"])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--physics-duration", type=float, default=10.0, help="simulated seconds of physics to time")
    a = ap.parse_args(argv)
    cv2.setNumThreads(1)
    r = bench(a.worlds, a.frames, a.seed)
    print(f"{'world':12s} {'size':>9s} {'frames':>6s} {'fps':>7s} {'cpu fps':>8s} {'median ms':>10s} {'p95 ms':>7s} {'faces':>6s}")
    for row in r["per_world"]:
        print(f"{row['world']:12s} {row['width']:>4d}x{row['height']:<4d} {row['frames']:6d} {row['fps']:7.1f} {row['fps_cpu']:8.1f} "
              f"{row['frame_ms_median']:10.2f} {row['frame_ms_p95']:7.2f} {row['faces']:6d}")
    phys = physics_rate(a.worlds[0], a.physics_duration, a.seed)
    print(f"\nphysics {a.worlds[0]}: dt 1 ms, IR and IMU at 50 Hz: {phys['steps_per_s']:.0f} steps/s "
          f"({phys['steps_per_cpu_s']:.0f} per CPU second, {phys['realtime_factor']:.0f}x real time)")
    summary = {k: (round(v, 2) if isinstance(v, float) else v) for k, v in r.items() if k != "per_world"}
    summary["physics_steps_per_s"] = round(phys["steps_per_s"])
    summary["physics_steps_per_cpu_s"] = round(phys["steps_per_cpu_s"])
    summary["per_world"] = [{k: (round(v, 3) if isinstance(v, float) else v) for k, v in row.items()} for row in r["per_world"]]
    print(json.dumps(summary))
    return 0


if __name__ == "__main__":
    sys.exit(main())
