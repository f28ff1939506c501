"""TUM RGB-D folders: write a rendered sequence, read one back.

Layout (https://cvg.cit.tum.de/data/datasets/rgbd-dataset/file_formats): `rgb/<t>.png` (8-bit RGB),
`depth/<t>.png` (16-bit, 5000 units per metre, 0 = invalid), `rgb.txt` and `depth.txt`
(`timestamp filename`), `groundtruth.txt` (`timestamp tx ty tz qx qy qz qw`: the camera's optical
frame in the simulator's world frame, metres, Hamilton unit quaternion). Lines starting with `#` are
comments. Timestamps are seconds with 6 decimals.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

DEPTH_SCALE = 5000.0  # TUM: depth units per metre


def rot_to_quat(R: np.ndarray) -> np.ndarray:
    """Rotation matrix (3, 3) -> unit quaternion (qx, qy, qz, qw) with qw >= 0."""
    m = np.asarray(R, float)
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    if tr > 0:
        s = 2.0 * math.sqrt(tr + 1.0)
        q = [(m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, 0.25 * s]
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = [0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s, (m[2, 1] - m[1, 2]) / s]
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = [(m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s, (m[0, 2] - m[2, 0]) / s]
    else:
        s = 2.0 * math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = [(m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s, (m[1, 0] - m[0, 1]) / s]
    q = np.array(q)
    q /= np.linalg.norm(q)
    return -q if q[3] < 0 else q


def quat_to_rot(q: Sequence[float]) -> np.ndarray:
    """Unit quaternion (qx, qy, qz, qw) -> rotation matrix (3, 3)."""
    x, y, z, w = np.asarray(q, float) / np.linalg.norm(q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def T_to_tum(T: np.ndarray) -> np.ndarray:
    """4x4 pose -> (tx, ty, tz, qx, qy, qz, qw)."""
    return np.concatenate([np.asarray(T, float)[:3, 3], rot_to_quat(np.asarray(T, float)[:3, :3])])


def tum_to_T(v: Sequence[float]) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = v[:3]
    T[:3, :3] = quat_to_rot(v[3:7])
    return T


def write_tum(out_dir: str | Path, frames: Iterable[tuple[float, np.ndarray, np.ndarray, np.ndarray]],
              name: str = "sim") -> int:
    """Write frames (t [s], rgb (H, W, 3) uint8 RGB, depth (H, W) float32 m with 0 invalid,
    T_world_camera 4x4 optical frame) as a TUM RGB-D folder. Returns the number of frames."""
    out = Path(out_dir)
    (out / "rgb").mkdir(parents=True, exist_ok=True)
    (out / "depth").mkdir(parents=True, exist_ok=True)
    rgb_lines = ["# color images", f"# file: '{name}'", "# timestamp filename"]
    depth_lines = ["# depth maps", f"# file: '{name}'", "# timestamp filename"]
    gt_lines = ["# ground truth trajectory (camera optical frame in the simulator world frame)",
                f"# file: '{name}'", "# timestamp tx ty tz qx qy qz qw"]
    n = 0
    for t, rgb, depth, T in frames:
        ts = f"{t:.6f}"
        cv2.imwrite(str(out / "rgb" / f"{ts}.png"), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
        d16 = np.clip(np.round(np.asarray(depth, np.float64) * DEPTH_SCALE), 0, 65535).astype(np.uint16)
        cv2.imwrite(str(out / "depth" / f"{ts}.png"), d16)
        rgb_lines.append(f"{ts} rgb/{ts}.png")
        depth_lines.append(f"{ts} depth/{ts}.png")
        gt_lines.append(ts + " " + " ".join(f"{v:.6f}" for v in T_to_tum(T)))
        n += 1
    (out / "rgb.txt").write_text("\n".join(rgb_lines) + "\n")
    (out / "depth.txt").write_text("\n".join(depth_lines) + "\n")
    (out / "groundtruth.txt").write_text("\n".join(gt_lines) + "\n")
    return n


def _read_list(path: Path) -> list[list[str]]:
    rows = []
    for line in path.read_text().splitlines():
        line = line.strip()
        if line and not line.startswith("#"):
            rows.append(line.split())
    return rows


@dataclass
class TumSequence:
    """A TUM folder: associated (t_rgb, rgb path, t_depth, depth path) and ground truth (N, 8) or None."""

    root: Path
    pairs: list[tuple[float, Path, float, Path]]
    groundtruth: np.ndarray | None

    def __len__(self) -> int:
        return len(self.pairs)

    def frame(self, i: int) -> tuple[float, np.ndarray, np.ndarray]:
        """(t_rgb [s], rgb (H, W, 3) uint8 RGB, depth (H, W) float32 m, 0 invalid)."""
        t, rp, _, dp = self.pairs[i]
        bgr = cv2.imread(str(rp), cv2.IMREAD_COLOR)
        d = cv2.imread(str(dp), cv2.IMREAD_UNCHANGED)
        if bgr is None or d is None:
            raise FileNotFoundError(f"cannot read {rp} or {dp}")
        return t, cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB), (d.astype(np.float32) / DEPTH_SCALE)

    def pose_at(self, t: float, max_dt: float = 0.02) -> np.ndarray | None:
        """Ground-truth T_world_camera at the nearest stamp within max_dt, else None."""
        if self.groundtruth is None or len(self.groundtruth) == 0:
            return None
        i = int(np.argmin(np.abs(self.groundtruth[:, 0] - t)))
        if abs(self.groundtruth[i, 0] - t) > max_dt:
            return None
        return tum_to_T(self.groundtruth[i, 1:])


def associate(a: list[tuple[float, str]], b: list[tuple[float, str]], max_dt: float = 0.02) -> list[tuple[int, int]]:
    """Greedy one-to-one association by nearest timestamps within max_dt (as TUM's associate.py)."""
    if not a or not b:
        return []
    ta = np.array([x[0] for x in a])
    tb = np.array([x[0] for x in b])
    cand = [(abs(ta[i] - tb[j]), i, j) for i in range(len(ta))
            for j in np.nonzero(np.abs(tb - ta[i]) <= max_dt)[0]]
    cand.sort()
    used_a, used_b, out = set(), set(), []
    for _, i, j in cand:
        if i not in used_a and j not in used_b:
            used_a.add(i)
            used_b.add(int(j))
            out.append((i, int(j)))
    return sorted(out)


def read_tum(root: str | Path, max_dt: float = 0.02) -> TumSequence:
    """Read a TUM RGB-D folder; colour and depth associated by timestamp within max_dt [s]."""
    root = Path(root)
    rgb = [(float(r[0]), r[1]) for r in _read_list(root / "rgb.txt")]
    dep = [(float(r[0]), r[1]) for r in _read_list(root / "depth.txt")]
    pairs = [(rgb[i][0], root / rgb[i][1], dep[j][0], root / dep[j][1]) for i, j in associate(rgb, dep, max_dt)]
    gt = None
    if (root / "groundtruth.txt").exists():
        rows = _read_list(root / "groundtruth.txt")
        gt = np.array([[float(v) for v in r[:8]] for r in rows]) if rows else np.zeros((0, 8))
    return TumSequence(root, pairs, gt)


def render_sequence(world, robot, waypoints: Sequence[tuple[float, float, float]] | None = None,
                    speed: float = 0.3, rate: float = 20.0, rng: np.random.Generator | None = None,
                    width: int | None = None, t0: float = 0.0, angular_speed: float = 1.0):
    """Frames (t, rgb, depth, T_world_camera) of the robot driving `waypoints` (x, y, theta) at `speed`
    [m/s] and `angular_speed` [rad/s], one every 1/rate s. Without waypoints: the world's shortest
    route from robot.start to goal "goal" (turning in place at vertices, then to the goal's theta)."""
    from replay.render import RgbdCamera, camera_pose
    from replay.route import robot_route_radius, shortest_route
    from replay.trajectory import polyline_waypoints, timed_poses
    from runtime.camera import CameraModel

    if waypoints is None:
        _, poly = shortest_route(world, robot_route_radius(robot))
        waypoints = polyline_waypoints(poly, world.start[2], world.goal("goal")[2])
    rng = rng if rng is not None else np.random.default_rng(0)
    cam = RgbdCamera(world, CameraModel.from_robot(robot.camera, width))
    T_bc = robot.camera.T_base_camera()
    ts, poses = timed_poses(waypoints, speed, rate, angular_speed)
    for t, (x, y, th) in zip(ts, poses, strict=True):
        T = camera_pose(x, y, th, T_bc)
        rgb, depth = cam.capture(T, rng)
        yield t0 + float(t), rgb, depth, T


def main(argv: list[str] | None = None) -> int:
    import argparse
    import json

    from replay.world import load_world

    ap = argparse.ArgumentParser(description="Render a world's route as a TUM RGB-D folder")
    ap.add_argument("world")
    ap.add_argument("out_dir")
    ap.add_argument("--speed", type=float, default=0.3, help="m/s")
    ap.add_argument("--rate", type=float, default=20.0, help="Hz")
    ap.add_argument("--width", type=int, default=None, help="e.g. 320 for 320x240")
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args(argv)
    from runtime.robot import load_robot

    w = load_world(a.world)
    n = write_tum(a.out_dir, render_sequence(w, load_robot(), None, a.speed, a.rate, np.random.default_rng(a.seed), a.width),
                  name=w.name)
    print(json.dumps({"world": w.name, "frames": n, "out": str(a.out_dir), "speed": a.speed, "rate": a.rate}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
