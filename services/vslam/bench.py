"""`make bench-vslam`: our VSLAM and ORB-SLAM3 side by side, in the same run, on the same simulator frames.

Sequences (written by the simulator as TUM folders, 20 Hz, 0.3 m/s, 1 rad/s, seed 0; cached in
--cache): the shortest routes and the `detour` waypoints of paper_env1 and paper_env2, and the `loop`
of maze, at 640x480; the maze loop again at 320x240 (the stack's configuration). Per sequence and
system: time per frame from decoded image in to pose out (features included; median, p95; wall clock, and
ours also in CPU time of the tracking process, which a loaded machine inflates less), ATE RMSE
after rigid alignment (whole sequence, and up to the first loop event), fraction of frames tracked,
and where tracking was lost. ORB-SLAM3 (pyorbslam3, 1000 features, the small vocabulary of
vslam/orbslam3/) runs in its own virtual environment (--orbslam3-python). Last line: one JSON object.
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from replay.tum import render_sequence, tum_to_T, write_tum
from replay.world import load_world
from replay.world_check import CORNERS, detour_waypoints
from runtime.camera import CameraModel
from runtime.robot import REPO_ROOT, load_robot
from vslam.tracker import FrameInput, State, Tracker
from vslam.tum_run import TumFolder, align_rigid

HERE = Path(__file__).resolve().parent / "orbslam3"


@dataclass(frozen=True)
class Seq:
    world: str
    route: str  # "shortest", "detour", "loop"
    width: int

    @property
    def name(self) -> str:
        return f"{self.world}_{self.route}_{self.width}"


SEQUENCES = [Seq("paper_env1", "shortest", 640), Seq("paper_env1", "detour", 640), Seq("paper_env2", "shortest", 640),
             Seq("paper_env2", "detour", 640), Seq("maze", "loop", 640), Seq("maze", "loop", 320)]


def ensure_sequence(seq: Seq, cache: Path, seed: int = 0) -> Path:
    out = cache / seq.name
    if (out / "rgb.txt").is_file() and (out / "groundtruth.txt").is_file():
        return out
    w = load_world(seq.world)
    wps = None if seq.route == "shortest" else (detour_waypoints(w) if seq.route == "detour" else w.waypoints[seq.route])
    t0 = time.time()
    n = write_tum(out, render_sequence(w, load_robot(), wps, 0.3, 20.0, np.random.default_rng(seed), seq.width),
                  name=w.name)
    print(f"  rendered {seq.name}: {n} frames in {time.time() - t0:.0f} s", file=sys.stderr, flush=True)
    return out


def base_xy(T_world_camera: np.ndarray, T_base_camera: np.ndarray) -> np.ndarray:
    return (T_world_camera @ np.linalg.inv(T_base_camera))[:2, 3]


def ate_rmse(est: list[tuple[float, np.ndarray]], gt: dict[float, np.ndarray], until: float | None = None) -> float:
    A = [T[:3, 3] for t, T in est if (until is None or t < until) and round(t, 6) in gt]
    B = [gt[round(t, 6)][:3, 3] for t, T in est if (until is None or t < until) and round(t, 6) in gt]
    if len(A) < 3:
        return math.nan
    A, B = np.array(A), np.array(B)
    R, tt = align_rigid(A, B)
    return float(np.sqrt(np.mean(np.sum((A @ R.T + tt - B) ** 2, axis=1))))


def run_ours(folder: TumFolder, cam: CameraModel, local_ba: str) -> list[dict]:
    tr = Tracker(cam, local_ba=local_ba)
    out = []
    try:
        for i in range(len(folder.frames)):
            t, rgb, depth = folder.load(i, 5000.0)
            c0 = time.process_time()
            r = tr.track(FrameInput(t, rgb, depth))
            cpu = (time.process_time() - c0) * 1000.0
            out.append({"t": t, "ms": r.track_time * 1000.0, "cpu_ms": cpu, "tracked": r.T_map_camera is not None,
                        "lost": r.state == State.LOST, "pose": r.T_map_camera, "event": ""})
    finally:
        tr.close()
    return out


def run_orbslam3(python: str, tum: Path, width: int, tmp: Path) -> list[dict]:
    settings = HERE / f"sim_camera_{width}.yaml"
    out = tmp / f"orbslam3_{tum.name}.jsonl"
    r = subprocess.run([python, str(HERE / "bench_orbslam3.py"), "--tum", str(tum), "--settings", str(settings),
                        "--vocab", str(HERE / "small_voc.txt.gz"), "--out", str(out)], capture_output=True, text=True,
                       timeout=3600)
    if r.returncode != 0:
        raise RuntimeError(f"ORB-SLAM3 failed on {tum}: {r.stderr[-2000:]}")
    rows = []
    for line in out.read_text().splitlines():
        d = json.loads(line)
        pose = None
        if d["pose_wc"] is not None:
            pose = np.eye(4)
            pose[:3] = np.array(d["pose_wc"]).reshape(3, 4)
        ok = d["state"] == "OK" and pose is not None
        rows.append({"t": d["t"], "ms": d["ms"], "tracked": ok, "lost": d["state"] in ("LOST", "RECENTLY_LOST"),
                     "pose": pose if ok else None, "event": d["event"]})
    return rows


def summarise(rows: list[dict], folder: TumFolder, seq: Seq, T_bc: np.ndarray) -> dict:
    gt = {round(float(r[0]), 6): tum_to_T(r[1:]) for r in folder.groundtruth}
    est = [(r["t"], r["pose"]) for r in rows if r["pose"] is not None]
    loops = [r["t"] for r in rows if r["event"] in ("loop", "merge")]
    first_loop = loops[0] if loops else None
    xy = np.array([base_xy(gt[round(r["t"], 6)], T_bc) for r in rows])
    path = float(np.sum(np.linalg.norm(np.diff(xy, axis=0), axis=1)))
    lost = np.array([r["lost"] for r in rows])
    ms = np.array([r["ms"] for r in rows])
    s = {"frames": len(rows), "tracked_fraction": float(np.mean([r["tracked"] for r in rows])),
         "track_ms_median": float(np.median(ms)), "track_ms_p95": float(np.percentile(ms, 95)),
         "ate_rmse_m": ate_rmse(est, gt), "ate_rmse_m_before_loop": ate_rmse(est, gt, first_loop),
         "first_loop_t": first_loop, "path_m": path, "frames_lost": int(lost.sum()), "ms": ms,
         "cpu_ms": np.array([r.get("cpu_ms", math.nan) for r in rows])}
    if seq.world in CORNERS:
        d = np.linalg.norm(xy - np.array(CORNERS[seq.world]), axis=1)
        near = np.flatnonzero(d <= 1.0)
        first_near = int(near[0]) if len(near) else len(rows)
        s["lost_near_corner"] = bool(np.any(lost & (d <= 1.0)))
        s["lost_before_corner"] = int(lost[:first_near].sum())
        li = np.flatnonzero(lost)
        s["first_lost_corner_dist_m"] = float(d[li[0]]) if len(li) else None
    if lost.any():
        i = int(np.flatnonzero(lost)[0])
        s["first_lost_at"] = [round(float(v), 2) for v in xy[i]]
    return s


def fmt(v, nd=3):
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return f"{v:.{nd}f}" if isinstance(v, float) else str(v)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cache", type=Path, default=REPO_ROOT / "out" / "bench-vslam")
    ap.add_argument("--orbslam3-python", default=str(REPO_ROOT / ".venv-orbslam3" / "bin" / "python"))
    ap.add_argument("--local-ba", default="process", choices=["process", "inline", "off"])
    ap.add_argument("--only", nargs="*", default=None, help="sequence names (e.g. maze_loop_320)")
    a = ap.parse_args(argv)
    cv2.setNumThreads(1)
    robot = load_robot()
    T_bc = robot.camera.T_base_camera()
    a.cache.mkdir(parents=True, exist_ok=True)
    seqs = [s for s in SEQUENCES if a.only is None or s.name in a.only]
    results = {}
    for seq in seqs:
        print(f"{seq.name}:", file=sys.stderr, flush=True)
        tum = ensure_sequence(seq, a.cache)
        folder = TumFolder.read(tum)
        cam = CameraModel.from_robot(robot.camera, seq.width)
        t0 = time.time()
        ours = summarise(run_ours(folder, cam, a.local_ba), folder, seq, T_bc)
        print(f"  ours: {time.time() - t0:.0f} s, tracked {ours['tracked_fraction']:.3f}, ATE {fmt(ours['ate_rmse_m'])} m",
              file=sys.stderr, flush=True)
        t0 = time.time()
        orb = summarise(run_orbslam3(a.orbslam3_python, tum, seq.width, a.cache), folder, seq, T_bc)
        print(f"  ORB-SLAM3: {time.time() - t0:.0f} s, tracked {orb['tracked_fraction']:.3f}, "
              f"ATE {fmt(orb['ate_rmse_m'])} m", file=sys.stderr, flush=True)
        results[seq.name] = (seq, ours, orb)

    print(f"{'sequence':22s} {'system':10s} {'frames':>6s} {'tracked':>7s} {'ms med':>7s} {'ms p95':>7s} "
          f"{'ATE m':>7s} {'ATE<loop':>8s} {'path m':>7s} {'lost':>5s}  first lost at (m from corner)")
    for name, (_seq, ours, orb) in results.items():
        for sysname, s in (("ours", ours), ("ORB-SLAM3", orb)):
            where = s.get("first_lost_at")
            wc = s.get("first_lost_corner_dist_m")
            print(f"{name:22s} {sysname:10s} {s['frames']:6d} {s['tracked_fraction']:7.3f} {s['track_ms_median']:7.1f} "
                  f"{s['track_ms_p95']:7.1f} {fmt(s['ate_rmse_m']):>7s} {fmt(s['ate_rmse_m_before_loop']):>8s} "
                  f"{s['path_m']:7.2f} {s['frames_lost']:5d}  {where or '-'}"
                  f"{f' ({wc:.2f})' if wc is not None else ''}")
    full = [v for v in results.values() if v[0].width == 640]
    kept = [v for v in full if v[0].route != "shortest"]
    shortest = [v for v in full if v[0].route == "shortest"]
    summary: dict = {"sequences": sorted(results)}
    if full:
        summary["track_ms_median"] = round(float(np.median(np.concatenate([o["ms"] for _, o, _ in full]))), 2)
        summary["orbslam3_track_ms_median"] = round(float(np.median(np.concatenate([b["ms"] for _, _, b in full]))), 2)
        summary["track_ms_p95"] = round(float(np.percentile(np.concatenate([o["ms"] for _, o, _ in full]), 95)), 2)
        summary["orbslam3_track_ms_p95"] = round(float(np.percentile(np.concatenate([b["ms"] for _, _, b in full]), 95)), 2)
        summary["track_cpu_ms_median"] = round(float(np.median(np.concatenate([o["cpu_ms"] for _, o, _ in full]))), 2)
        summary["track_time_ratio_vs_orbslam3"] = round(summary["track_ms_median"] / summary["orbslam3_track_ms_median"], 3)
    if kept:
        summary["ate_rmse_m"] = round(max(o["ate_rmse_m"] for _, o, _ in kept), 4)
        summary["ate_fraction_of_path"] = round(max(o["ate_rmse_m"] / o["path_m"] for _, o, _ in kept), 5)
        summary["ate_ratio_vs_orbslam3_max"] = round(max(o["ate_rmse_m"] / b["ate_rmse_m"] for _, o, b in kept), 3)
        summary["tracked_fraction"] = round(min(o["tracked_fraction"] for _, o, _ in kept), 4)
        summary["orbslam3_ate_rmse_m"] = {s.name: round(b["ate_rmse_m"], 4) for s, _, b in kept}
        summary["orbslam3_ate_rmse_m_before_loop"] = {s.name: round(b["ate_rmse_m_before_loop"], 4) for s, _, b in kept}
        summary["our_ate_rmse_m"] = {s.name: round(o["ate_rmse_m"], 4) for s, o, _ in kept}
        summary["orbslam3_tracked_fraction"] = round(min(b["tracked_fraction"] for _, _, b in kept), 4)
    if shortest or kept:
        summary["lost_on_shortest"] = sum(bool(o.get("lost_near_corner")) for _, o, _ in shortest)
        summary["lost_elsewhere"] = (sum(o["frames_lost"] for _, o, _ in kept)
                                     + sum(o.get("lost_before_corner", 0) for _, o, _ in shortest))
        summary["orbslam3_lost_on_shortest"] = sum(bool(b.get("lost_near_corner")) for _, _, b in shortest)
        summary["orbslam3_lost_elsewhere"] = (sum(b["frames_lost"] for _, _, b in kept)
                                              + sum(b.get("lost_before_corner", 0) for _, _, b in shortest))
    small = [v for v in results.values() if v[0].width == 320 and v[0].route == "loop"]
    if small:
        _, o, b = small[0]
        summary["track_ms_median_320"] = round(o["track_ms_median"], 2)
        summary["track_cpu_ms_median_320"] = round(float(np.median(o["cpu_ms"])), 2)
        summary["ate_rmse_m_320"] = round(o["ate_rmse_m"], 4)
        summary["orbslam3_track_ms_median_320"] = round(b["track_ms_median"], 2)
        summary["orbslam3_ate_rmse_m_320"] = round(b["ate_rmse_m"], 4)
    summary.update({"features": 1000, "levels": 8, "scale_factor": 1.2, "lost_threshold": 30, "rate_hz": 20,
                    "speed_m_s": 0.3, "angular_speed_rad_s": 1.0, "local_ba": a.local_ba, "odometry": False,
                    "seed": 0, "orbslam3": "pyorbslam3 0.1.1, small_voc (k=9, L=4)", "corner_radius_m": 1.0})
    print(json.dumps(summary))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
