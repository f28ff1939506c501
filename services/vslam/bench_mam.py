"""`make bench-mam-validation`: the paper's Fig. 4 on our VSLAM: how well the MAM predicts what it associates.

For each frame k of simulated runs (the `detour` drives of paper_env1 and paper_env2 and the maze `loop`,
320x240 at 20 Hz, as the stack runs; every --stride-th frame), the MAM predicts the count from the map as it
stood before frame k, at the true pose of frame k; the VSLAM then tracks frame k and we compare with the map
points it associated. Mean absolute error per range of actual counts (0-50, 50-100, 100-200, 200+) for
condition 1 (field of view), 1+2 (scale region), 1+2+3 (viewing angle), the full model (1+2+3 weighted by the
association ratios) and the full model plus occlusion (the true walls rasterised at 0.05 m).

"The true pose of frame k in `map`", two ways:
- **local** (the headline figures): the true motion from the last tracked frame k-1 to frame k, applied to the
  VSLAM's pose of frame k-1, i.e. the map as the VSLAM holds it around the robot (no information from frame k).
  The map is expressed in the world through that alignment (world <- camera k-1 true <- map), so a map that
  drifted (the VSLAM's height and roll/pitch drift by up to 0.45 m and 9 deg on the paper_env1 detour) is
  levelled again around the robot before the MAM, which takes planar poses, is asked; the true walls stand
  where the map's points are. This is the model's own error: what the planner, which plans in the VSLAM's map
  from the VSLAM's pose, relies on.
- **global** (`*_global` keys): the true pose through the fixed start alignment (map = base_link at the first
  frame), the map as is. Its error adds the VSLAM's accumulated drift to the model's.
Last line: one JSON object.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import time

import numpy as np

import mam
from replay.tum import tum_to_T
from replay.world import load_world
from runtime.camera import CameraModel
from runtime.robot import REPO_ROOT, load_robot
from vslam.bench import Seq, ensure_sequence
from vslam.config import VslamConfig
from vslam.convert import point_set
from vslam.geometry import inv, planar, to_planar
from vslam.tracker import FrameInput, State, Tracker
from vslam.tum_run import TumFolder

BINS = [(0, 50), (50, 100), (100, 200), (200, 10**9)]
FULL = mam.MamConfig()  # the model's defaults (the planner's but ratio_forget: PlannerSettings.mam_ratio_forget)
CONDITIONS = {
    "fov_only": dataclasses.replace(FULL, scale=False, angle=False, ratio=False),
    "fov_scale": dataclasses.replace(FULL, angle=False, ratio=False),
    "fov_scale_angle": dataclasses.replace(FULL, ratio=False),
    "full": FULL,
    "full_cumulative": dataclasses.replace(FULL, ratio_forget=False),  # the cumulative ratio n_f / (n_v + 1)
    "occlusion": dataclasses.replace(FULL, occlusion=True),
    "paper_code": mam.PAPER_CODE,  # the model before calibration: ORB-SLAM2's scale slack, no border, n_a / n_s
}
GLOBAL = ("full", "occlusion", "paper_code")  # also evaluated at the globally aligned pose


def wall_grid(world, T_map_world: np.ndarray, resolution: float = 0.05) -> mam.OccupancyGrid:
    """The world's walls as an occupancy grid in `map` (cells whose centre lies inside a wall box)."""
    corners = np.array([[world.bounds[0], world.bounds[1]], [world.bounds[2], world.bounds[1]],
                        [world.bounds[2], world.bounds[3]], [world.bounds[0], world.bounds[3]]])
    cm = corners @ T_map_world[:2, :2].T + T_map_world[:2, 3]
    lo, hi = cm.min(0) - resolution, cm.max(0) + resolution
    nx, ny = (np.ceil((hi - lo) / resolution)).astype(int)
    xs = lo[0] + (np.arange(nx) + 0.5) * resolution
    ys = lo[1] + (np.arange(ny) + 0.5) * resolution
    P = np.stack(np.meshgrid(xs, ys), -1).reshape(-1, 2)
    T_wm = inv(T_map_world)
    Pw = P @ T_wm[:2, :2].T + T_wm[:2, 3]
    occ = np.zeros(len(P), bool)
    for w in world.walls:
        a, b = np.array(w.a, float), np.array(w.b, float)
        u = (b - a) / np.linalg.norm(b - a)
        a2, b2 = a - u * w.thickness / 2, b + u * w.thickness / 2
        d = b2 - a2
        t = np.clip((Pw - a2) @ d / (d @ d), 0, 1)
        occ |= np.linalg.norm(Pw - (a2 + t[:, None] * d), axis=1) <= w.thickness / 2
    return mam.OccupancyGrid(occ.reshape(ny, nx), resolution, (float(lo[0]), float(lo[1])))


def local_points(pts: mam.MapPointSet, A: np.ndarray) -> mam.MapPointSet:
    """The map points moved by the rigid transform A (world <- map): positions and mean viewing directions."""
    R = A[:3, :3]
    return mam.MapPointSet(pts.ids, pts.positions @ R.T + A[:3, 3], pts.normals @ R.T, pts.d_min, pts.d_max,
                           pts.n_visible, pts.n_found, pts.visible_decayed, pts.found_decayed)


def run(seq: Seq, cache, stride: int, robot, conditions: dict | None = None,
        global_keys: tuple[str, ...] = GLOBAL) -> dict:
    conditions = CONDITIONS if conditions is None else conditions
    tum = ensure_sequence(seq, cache)
    folder = TumFolder.read(tum)
    world = load_world(seq.world)
    cam = CameraModel.from_robot(robot.camera, seq.width)
    T_bc = robot.camera.T_base_camera()
    T_map_world = inv(planar(*world.start))
    grid_map = wall_grid(world, T_map_world)
    grid_world = wall_grid(world, np.eye(4))
    tr = Tracker(cam, local_ba="inline")
    keys = list(conditions) + [f"{k}_global" for k in global_keys]
    actual, pred = [], {k: [] for k in keys}
    last_i = -1  # the last tracked frame
    for i in range(len(folder.frames)):
        t, rgb, depth = folder.load(i, 5000.0)
        measure = i > 0 and i % stride == 0 and tr.state in (State.OK, State.RELOCALIZED) and last_i >= 0
        if measure:
            pts = point_set(tr.map)[0]
            T_wc = tum_to_T(folder.groundtruth[i, 1:])
            A = tum_to_T(folder.groundtruth[last_i, 1:]) @ tr.last.T_cw  # world <- map, around the robot
            pose_w = np.array([to_planar(T_wc @ inv(T_bc))])
            pts_w = local_points(pts, A)
            p = {k: int(mam.MapPointAssociationModel(pts_w, cam, c, grid_world if c.occlusion else None)
                        .predict(pose_w)[0]) for k, c in conditions.items()}
            pose_m = np.array([to_planar(T_map_world @ T_wc @ inv(T_bc))])
            for k in global_keys:
                c = conditions[k]
                p[f"{k}_global"] = int(mam.MapPointAssociationModel(pts, cam, c, grid_map if c.occlusion else None)
                                       .predict(pose_m)[0])
        r = tr.track(FrameInput(t, rgb, depth))
        if r.state in (State.OK, State.RELOCALIZED):
            last_i = i
        if measure and r.state in (State.OK, State.RELOCALIZED, State.LOST):
            actual.append(r.associated)
            for k in keys:
                pred[k].append(p[k])
    tr.close()
    return {"actual": np.array(actual), **{k: np.array(v) for k, v in pred.items()}}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cache", default=str(REPO_ROOT / "out" / "bench-vslam"))
    ap.add_argument("--stride", type=int, default=2)
    ap.add_argument("--only", nargs="*", default=None, help="sequence names, e.g. paper_env1_detour_320")
    a = ap.parse_args(argv)
    from pathlib import Path

    robot = load_robot()
    seqs = [Seq("paper_env1", "detour", 320), Seq("paper_env2", "detour", 320), Seq("maze", "loop", 320)]
    seqs = [s for s in seqs if a.only is None or s.name in a.only]
    runs = []
    for s in seqs:
        t0 = time.time()
        runs.append(run(s, Path(a.cache), a.stride, robot))
        print(f"{s.name}: {len(runs[-1]['actual'])} frames compared in {time.time() - t0:.0f} s", file=sys.stderr,
              flush=True)
    allr = {k: np.concatenate([r[k] for r in runs]) for k in runs[0]}
    act = allr["actual"]
    print(f"{'condition':22s} " + " ".join(f"{f'{lo}-{hi}' if hi < 10**9 else f'{lo}+':>9s}" for lo, hi in BINS)
          + f" {'all':>9s} {'signed':>9s}")
    counts = " ".join(f"{int(((act >= lo) & (act < hi)).sum()):9d}" for lo, hi in BINS)
    print(f"{'frames':22s} {counts} {len(act):9d}")
    out = {}
    for k in [k for k in allr if k != "actual"]:
        err = np.abs(allr[k] - act)
        per = {}
        for lo, hi in BINS:
            m = (act >= lo) & (act < hi)
            per[f"{lo}-{hi}" if hi < 10**9 else f"{lo}+"] = round(float(err[m].mean()), 2) if m.any() else None
        out[k] = (round(float(err.mean()), 2), per, round(float((allr[k] - act).mean()), 2))
        print(f"{k:22s} " + " ".join(f"{v if v is not None else '-':>9}" for v in per.values())
              + f" {out[k][0]:9.2f} {out[k][2]:9.2f}")
    per_seq = {}
    for s, r in zip(seqs, runs, strict=True):
        ma = float(r["actual"].mean()) if len(r["actual"]) else float("nan")
        per_seq[s.name] = {"mean_actual_count": round(ma, 2), **{
            f"mam_mae_{k}": round(float(np.abs(r[k] - r["actual"]).mean()), 2)
            for k in ("full", "full_cumulative", "full_global")}}
        print(f"{s.name:22s} mean actual {ma:7.1f}  full {per_seq[s.name]['mam_mae_full']:7.1f}"
              f"  cumulative {per_seq[s.name]['mam_mae_full_cumulative']:7.1f}"
              f"  full_global {per_seq[s.name]['mam_mae_full_global']:7.1f}")
    mean_actual = float(act.mean())
    summary = {"mam_mae_full": out["full"][0], "mam_mae_fov_only": out["fov_only"][0],
               "mam_mae_fov_scale": out["fov_scale"][0], "mam_mae_fov_scale_angle": out["fov_scale_angle"][0],
               "mam_mae_occlusion": out["occlusion"][0], "mam_mae_full_cumulative": out["full_cumulative"][0], "mean_actual_count": round(mean_actual, 2),
               "mam_mae_full_fraction_of_mean": round(out["full"][0] / mean_actual, 4),
               "mam_mae_full_global": out["full_global"][0], "mam_mae_occlusion_global": out["occlusion_global"][0],
               "mam_mae_full_global_fraction_of_mean": round(out["full_global"][0] / mean_actual, 4),
               "mam_mae_paper_code": out["paper_code"][0], "mam_mae_paper_code_global": out["paper_code_global"][0],
               "per_range": {k: v[1] for k, v in out.items()}, "mean_signed_error": {k: v[2] for k, v in out.items()},
               "per_sequence": per_seq, "frames": int(len(act)),
               "sequences": [s.name for s in seqs], "stride": a.stride, "pose": "local",
               "alpha_max_deg": round(math.degrees(FULL.alpha_max), 3),
               "scale_slack": [FULL.scale_near, FULL.scale_far],
               "ratio_prior": [FULL.ratio_prior_found, FULL.ratio_prior_visible],
               "ratio_forget": FULL.ratio_forget, "forget_prior": [FULL.forget_prior_found, FULL.forget_prior_visible],
               "vslam_ratio_forget": VslamConfig().ratio_forget,
               "grid_resolution_m": 0.05, "width": 320, "rate_hz": 20}
    print(json.dumps(summary))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
