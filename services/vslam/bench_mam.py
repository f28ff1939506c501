"""`make bench-mam-validation`: the paper's Fig. 4 on our VSLAM: how well the MAM predicts what it associates.

For each frame k of simulated runs (the `detour` drives of paper_env1 and paper_env2 and the maze `loop`,
320x240 at 20 Hz, as the stack runs; every --stride-th frame), the MAM predicts the count from the map as it
stood before frame k, at the true pose of frame k expressed in `map`; the VSLAM then tracks frame k and we
compare with the map points it associated. Mean absolute error per range of actual counts (0-50, 50-100,
100-200, 200+) for condition 1 (field of view), 1+2 (scale region), 1+2+3 (viewing angle), the full model
(1+2+3 weighted by the association ratios) and the full model plus occlusion (the true walls rasterised at
0.05 m in `map`). Last line: one JSON object.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np

import mam
from replay.tum import tum_to_T
from replay.world import load_world
from runtime.camera import CameraModel
from runtime.robot import REPO_ROOT, load_robot
from vslam.bench import Seq, ensure_sequence
from vslam.convert import point_set
from vslam.geometry import inv, planar, to_planar
from vslam.tracker import FrameInput, State, Tracker
from vslam.tum_run import TumFolder

BINS = [(0, 50), (50, 100), (100, 200), (200, 10**9)]
CONDITIONS = {
    "fov_only": mam.MamConfig(scale=False, angle=False, ratio=False),
    "fov_scale": mam.MamConfig(angle=False, ratio=False),
    "fov_scale_angle": mam.MamConfig(ratio=False),
    "full": mam.MamConfig(),
    "occlusion": mam.MamConfig(occlusion=True),
}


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


def run(seq: Seq, cache, stride: int, robot) -> dict:
    tum = ensure_sequence(seq, cache)
    folder = TumFolder.read(tum)
    world = load_world(seq.world)
    cam = CameraModel.from_robot(robot.camera, seq.width)
    T_bc = robot.camera.T_base_camera()
    T_map_world = inv(planar(*world.start))
    grid = wall_grid(world, T_map_world)
    tr = Tracker(cam, local_ba="inline")
    actual, pred = [], {k: [] for k in CONDITIONS}
    for i in range(len(folder.frames)):
        t, rgb, depth = folder.load(i, 5000.0)
        measure = i > 0 and i % stride == 0 and tr.state in (State.OK, State.RELOCALIZED)
        if measure:
            pts = point_set(tr.map)[0]
            T_wc = tum_to_T(folder.groundtruth[i, 1:])
            pose = np.array([to_planar(T_map_world @ T_wc @ inv(T_bc))])
            p = {k: int(mam.MapPointAssociationModel(pts, cam, c, grid if c.occlusion else None).predict(pose)[0])
                 for k, c in CONDITIONS.items()}
        r = tr.track(FrameInput(t, rgb, depth))
        if measure and r.state in (State.OK, State.RELOCALIZED, State.LOST):
            actual.append(r.associated)
            for k in CONDITIONS:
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
    print(f"{'condition':18s} " + " ".join(f"{f'{lo}-{hi}' if hi < 10**9 else f'{lo}+':>9s}" for lo, hi in BINS)
          + f" {'all':>9s}")
    counts = " ".join(f"{int(((act >= lo) & (act < hi)).sum()):9d}" for lo, hi in BINS)
    print(f"{'frames':18s} {counts} {len(act):9d}")
    out = {}
    for k in CONDITIONS:
        err = np.abs(allr[k] - act)
        per = {}
        for lo, hi in BINS:
            m = (act >= lo) & (act < hi)
            per[f"{lo}-{hi}" if hi < 10**9 else f"{lo}+"] = round(float(err[m].mean()), 2) if m.any() else None
        out[k] = (round(float(err.mean()), 2), per, round(float((allr[k] - act).mean()), 2))
        print(f"{k:18s} " + " ".join(f"{v if v is not None else '-':>9}" for v in per.values()) + f" {out[k][0]:9.2f}")
    mean_actual = float(act.mean())
    summary = {"mam_mae_full": out["full"][0], "mam_mae_fov_only": out["fov_only"][0],
               "mam_mae_fov_scale": out["fov_scale"][0], "mam_mae_fov_scale_angle": out["fov_scale_angle"][0],
               "mam_mae_occlusion": out["occlusion"][0], "mean_actual_count": round(mean_actual, 2),
               "mam_mae_full_fraction_of_mean": round(out["full"][0] / mean_actual, 4),
               "per_range": {k: v[1] for k, v in out.items()}, "mean_signed_error": {k: v[2] for k, v in out.items()},
               "frames": int(len(act)),
               "sequences": [s.name for s in seqs], "stride": a.stride, "alpha_max_deg": 30.0,
               "scale_slack": [0.8, 1.2], "grid_resolution_m": 0.05, "width": 320, "rate_hz": 20}
    print(json.dumps(summary))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
