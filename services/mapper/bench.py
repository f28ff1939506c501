"""Benchmark: the mapper's whole pipeline per frame, and the quality of its map against the true world.

In the simulator with ground-truth poses (the mapper alone is measured): the robot drives each world's
shortest route (start to goal, turning in place at the corners, 0.3 m/s, 1 rad/s) and the camera
delivers noisy depth at 20 Hz. Per frame, timed: depth check and back-projection, OctoMap insertion,
the swept footprint, the depth slice, the projection and layers (update), frontier clusters and the
publication (the grid delta and the clusters encoded as messages, zstd). Rendering is not timed.

Figures: `integrate_hz_<w>` = frames per second of wall time for the pipeline at w x (3/4 w);
`cpu_share_<w>` = process CPU seconds per second of 20 Hz camera data (1.0 = one core); frame time
median / p95. Map quality in the configuration of `integrate_hz_160`, after each drive, against the
simulator's true grid (`World.occupancy_grid`, 0.05 m, cells aligned with the mapper's):
- `occupied_iou`: true occupied cells the camera saw (a wall cell next to the true free space that rays
  cast through the true world from the true camera poses crossed) within one cell of a mapped occupied
  cell, over those cells plus the mapped occupied cells further than one cell from any true one;
- `coverage`: the share of the true free space the camera saw (those same rays, from where the floor
  enters the view out to the first true obstacle or max_range) that the map holds free;
- `false_free_cells`: cells mapped free that lie inside the true occupied cells eroded by one cell
  (hollow objects, which return no depth, excluded);
- `false_occupied_cells`: cells mapped occupied further than one cell from any true occupied cell.
`--tilt DEG --lift M` give the mapper the poses a drifting VSLAM reports (base_link pitched nose-up and
raised; x, y and heading true); the mapper levels them (level_pose, its default) unless `--no-level`.
Prints a table, then as the very last line one JSON object.

Run: python -m mapper.bench [--worlds maze paper_env1] [--widths 160 320] [--rate 20] [--tilt 2 --lift 0.05 [--no-level]]
"""

from __future__ import annotations

from runtime.threads import single_threaded_math

single_threaded_math()  # before numpy loads

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import os  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402
from scipy import ndimage  # noqa: E402

from mapper import convert  # noqa: E402
from mapper.core import CellState, Mapper, level_camera_pose  # noqa: E402
from mapper.frontiers import apply_blacklist  # noqa: E402
from mapper.laser import SliceConfig, scan, slice_geometry  # noqa: E402
from mapper.node import MapperSettings, mapper_config  # noqa: E402
from runtime.camera import CameraModel  # noqa: E402
from runtime.msgs import common  # noqa: E402
from runtime.robot import load_robot  # noqa: E402


def drive(world, robot, rate: float):
    from replay.route import robot_route_radius, shortest_route
    from replay.trajectory import polyline_waypoints, timed_poses

    _, poly = shortest_route(world, robot_route_radius(robot))
    wps = polyline_waypoints(poly, world.start[2], world.goal("goal")[2])
    return timed_poses(wps, 0.3, rate, 1.0)


def seen_by_truth(world, robot, poses, cam: CameraModel, max_range: float, res: float):
    """Cells of the true grid that rays from the true camera poses crossed (free) and the true occupied cells
    they hit, in the floor plane within the camera's horizontal field of view."""
    truth, (ox, oy) = world.occupancy_grid(res)
    occ = truth > 0
    H, W = occ.shape
    seen_free = np.zeros_like(occ)
    seen_occ = np.zeros_like(occ)
    T_bc = robot.camera.T_base_camera()
    half = math.atan2(cam.width / 2, cam.fx)
    # where the height band's floor layer enters the view (bottom image row), from the lens
    pitch = robot.camera.pose_base.pitch
    near = (T_bc[2, 3] - 0.05) / math.tan(pitch + math.atan2(cam.height / 2, cam.fy))
    angles = np.linspace(-half, half, cam.width)
    steps = np.arange(0.0, max_range, res / 2)
    for x, y, th in poses:
        cx, cy = x + math.cos(th) * T_bc[0, 3], y + math.sin(th) * T_bc[0, 3]
        a = th + angles
        px = cx + np.cos(a)[:, None] * steps[None, :]
        py = cy + np.sin(a)[:, None] * steps[None, :]
        j = np.floor((px - ox) / res).astype(int)
        i = np.floor((py - oy) / res).astype(int)
        inb = (i >= 0) & (i < H) & (j >= 0) & (j < W)
        hit = np.zeros_like(inb)
        hit[inb] = occ[i[inb], j[inb]]
        hit |= ~inb
        first = np.where(hit.any(axis=1), hit.argmax(axis=1), len(steps))
        k = np.arange(len(steps))[None, :]
        free = (k < first[:, None]) & (steps[None, :] >= near) & inb
        seen_free[i[free], j[free]] = True
        rows = np.nonzero(first < len(steps))[0]
        hi, hj = i[rows, first[rows]], j[rows, first[rows]]
        ok = (hi >= 0) & (hi < H) & (hj >= 0) & (hj < W)
        seen_occ[hi[ok], hj[ok]] = True
    return occ, seen_free & ~occ, seen_occ, (ox, oy)


def quality(world, m: Mapper, occ, seen_free, seen_occ, origin) -> dict:
    res = m.res
    ox, oy = origin
    H, W = occ.shape
    # the mapper's states on the true grid's cells (both grids have origins on multiples of res)
    st = np.full((H, W), CellState.UNEXPLORED, np.uint8)
    r0 = int(round(oy / res)) - m.row0
    c0 = int(round(ox / res)) - m.col0
    mh, mw = m.shape
    a0, a1 = max(r0, 0), min(r0 + H, mh)
    b0, b1 = max(c0, 0), min(c0 + W, mw)
    st[a0 - r0:a1 - r0, b0 - c0:b1 - c0] = m.state[a0:a1, b0:b1]
    mocc = st == CellState.OCCUPIED
    mfree = (st == CellState.FREE) | (st == CellState.FRONTIER)
    k8 = np.ones((3, 3), bool)
    occ_tol = ndimage.binary_dilation(occ, k8)
    mocc_tol = ndimage.binary_dilation(mocc, k8)
    truth_seen = seen_occ
    recovered = int((truth_seen & mocc_tol).sum())
    false_occ = int((mocc & ~occ_tol).sum())
    iou = recovered / max(int(truth_seen.sum()) + false_occ, 1)
    # hollow objects return no depth: their cells are left out of the false-free count
    hollow = np.zeros_like(occ)
    if any(o.hollow for o in world.objects):
        import cv2

        for o in world.objects:
            if o.hollow:
                q = (o.footprint() - np.array([ox, oy])) / res - 0.5
                cv2.fillPoly(hollow.view(np.uint8), [np.round(q * 16).astype(np.int32).reshape(-1, 1, 2)], 1,
                             shift=4)
        hollow = ndimage.binary_dilation(hollow, k8)
    eroded = ndimage.binary_erosion(occ, k8) & ~hollow
    sf = seen_free & ~occ_tol
    return {"occupied_iou": iou, "coverage": float((mfree & sf).sum() / max(int(sf.sum()), 1)),
            "false_free_cells": int((mfree & eroded).sum()), "true_seen_occupied": int(truth_seen.sum()),
            "mapped_occupied": int(mocc.sum()), "false_occupied": false_occ, "seen_free": int(sf.sum())}


def drifted(T: np.ndarray, T_bc: np.ndarray, tilt_deg: float, lift: float) -> np.ndarray:
    """The camera pose a drifting VSLAM would report: base_link pitched nose-up by tilt_deg and raised by
    `lift` [m] (docs/vslam.md: the map's height and roll/pitch drift after corners, x, y and yaw do not).
    Nose-up puts the floor ahead higher the further it is: it rises into the height band."""
    if not tilt_deg and not lift:
        return T
    a = -math.radians(tilt_deg)  # nose-up: a negative rotation about base_link's y axis (left)
    D = np.eye(4)
    D[:3, :3] = [[math.cos(a), 0.0, math.sin(a)], [0.0, 1.0, 0.0], [-math.sin(a), 0.0, math.cos(a)]]
    D[2, 3] = lift
    Tb = T @ np.linalg.inv(T_bc)
    return Tb @ D @ T_bc


def run(world_name: str, width: int, rate: float, settings: MapperSettings, robot, seed: int,
        tilt_deg: float = 0.0, lift: float = 0.0) -> dict:
    from replay.render import RgbdCamera, camera_pose
    from replay.world import load_world

    world = load_world(world_name)
    cam = CameraModel.from_robot(robot.camera, width)
    ts, poses = drive(world, robot, rate)
    renderer = RgbdCamera(world, cam)
    rng = np.random.default_rng(seed)
    T_bc = robot.camera.T_base_camera()
    m = Mapper(mapper_config(settings, robot), center=tuple(world.start[:2]))
    slice_cfg = SliceConfig(settings.slice_z_min, settings.slice_z_max, settings.slice_half_width,
                            settings.slice_beam_width, settings.slice_x_far)
    geo = slice_geometry(cam, slice_cfg)
    times, cpus, sizes = [], [], []
    version = 0
    header = common.Header(frame_id="map")
    for k, (x, y, th) in enumerate(poses):
        T = camera_pose(x, y, th, T_bc)
        _, depth = renderer.capture(T, rng)
        w0, c0 = time.perf_counter(), time.process_time()
        Tm = drifted(T, T_bc, tilt_deg, lift)  # the pose the mapper is given (the node's vslam path)
        if settings.level_pose:
            Tm = level_camera_pose(Tm, T_bc)
        sc = m.prepare_depth(depth, cam, Tm)
        m.insert_scan(sc)
        m.sweep_footprint(x, y, th)
        m.integrate_slice(scan(depth, cam, geo, slice_cfg), (x, y, th))
        ch = m.update()
        kept, _ = apply_blacklist(m.frontier_clusters((x, y)), (), 0.0)
        version += 1
        if ch.grown or version == 1:
            msg = convert.snapshot(m, header, "bench", version)
        else:
            msg = convert.delta(m, ch.r0, ch.r1, ch.c0, ch.c1, header, "bench", version)
        n = len(msg.SerializeToString()) + len(convert.clusters_msg(kept, header, "bench", version).SerializeToString())
        times.append(time.perf_counter() - w0)
        cpus.append(time.process_time() - c0)
        sizes.append(n)
        if k % 100 == 0:
            print(f"  {world_name} {width}: frame {k}/{len(poses)}", file=sys.stderr, flush=True)
    out = {"frames": len(poses), "hz": len(times) / sum(times), "cpu_share": sum(cpus) / (len(times) / rate),
           "ms_median": 1e3 * float(np.median(times)), "ms_p95": 1e3 * float(np.percentile(times, 95)),
           "bytes_median": float(np.median(sizes)), "octree_nodes": len(m.octo)}
    occ, seen_free, seen_occ, origin = seen_by_truth(world, robot, poses, cam, settings.max_range, m.res)
    out.update(quality(world, m, occ, seen_free, seen_occ, origin))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--worlds", nargs="+", default=["maze", "paper_env1"])
    ap.add_argument("--widths", nargs="+", type=int, default=[160, 320])
    ap.add_argument("--rate", type=float, default=20.0, help="camera frames per second of the drive")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--tilt", type=float, default=0.0,
                    help="[deg] the poses given to the mapper pitched nose-up by this (a drifting VSLAM's)")
    ap.add_argument("--lift", type=float, default=0.0, help="[m] and raised by this")
    ap.add_argument("--no-level", action="store_true",
                    help="the mapper takes the poses as they are (level_pose off; on by default)")
    a = ap.parse_args(argv)
    robot = load_robot()
    settings = MapperSettings(level_pose=not a.no_level)
    print("mapper benchmark: true poses, noisy simulated depth; per-frame pipeline = check + back-projection, "
          "OctoMap insert, footprint, depth slice, projection + layers, frontier clusters, encoded delta")
    rows = {}
    for w in a.widths:
        for name in a.worlds:
            rows[(w, name)] = run(name, w, a.rate, settings, robot, a.seed, a.tilt, a.lift)
    hdr = f"{'world':<11} {'size':>7} {'frames':>6} {'Hz':>6} {'cpu':>5} {'ms p50':>7} {'ms p95':>7} " \
          f"{'IoU':>5} {'cover':>5} {'falsefree':>9} {'falseocc':>8} {'bytes':>7}"
    print(hdr)
    for (w, name), r in rows.items():
        print(f"{name:<11} {w}x{w * 3 // 4:<3} {r['frames']:>6} {r['hz']:>6.1f} {r['cpu_share']:>5.2f} "
              f"{r['ms_median']:>7.1f} {r['ms_p95']:>7.1f} {r['occupied_iou']:>5.3f} {r['coverage']:>5.3f} "
              f"{r['false_free_cells']:>9} {r['false_occupied']:>8} {r['bytes_median']:>7.0f}")

    def agg(w: int, key: str, fn=np.mean):
        vals = [r[key] for (ww, _), r in rows.items() if ww == w]
        return float(fn(vals)) if vals else None

    w0 = a.widths[0]
    res = {"integrate_hz_160": agg(160, "hz"), "integrate_hz_320": agg(320, "hz"),
           "cpu_share_160": agg(160, "cpu_share"), "cpu_share_320": agg(320, "cpu_share"),
           "frame_ms_median_160": agg(160, "ms_median"), "frame_ms_p95_160": agg(160, "ms_p95", np.max),
           "frame_ms_median_320": agg(320, "ms_median"), "frame_ms_p95_320": agg(320, "ms_p95", np.max),
           "occupied_iou": agg(w0, "occupied_iou", np.min), "coverage": agg(w0, "coverage", np.min),
           "false_free_cells": int(agg(w0, "false_free_cells", np.sum) or 0),
           "false_occupied_cells": int(agg(w0, "false_occupied", np.sum) or 0),
           "per_world": {f"{name}_{w}": {k: (round(v, 4) if isinstance(v, float) else v) for k, v in r.items()}
                         for (w, name), r in rows.items()},
           "quality_width": w0, "worlds": a.worlds, "camera_rate_hz": a.rate, "resolution_m": settings.resolution,
           "band_m": [settings.band_min, mapper_config(settings, robot).band_max], "max_range_m": settings.max_range,
           "pose_drift": {"tilt_deg": a.tilt, "lift_m": a.lift}, "level_pose": settings.level_pose,
           "ray_budget": settings.ray_budget, "free_rule": "any", "thick": [settings.thick_radius, settings.thick_threshold],
           "cost": [settings.cost_model, settings.cost_radius, settings.cost_exponent],
           "load_average_1min": os.getloadavg()[0]}
    print(json.dumps({k: (round(v, 4) if isinstance(v, float) else v) for k, v in res.items()}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
