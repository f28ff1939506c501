"""Offline VSLAM on a TUM RGB-D folder: the estimate in TUM format and a summary (robotctl vslam run).

Colour and depth are associated by timestamp within 0.02 s (replay.tum.associate); every line of the
estimate carries the timestamp of its rgb.txt entry; frames without a trusted pose are left out.
ATE RMSE after a rigid alignment (Horn / Umeyama without scale) when groundtruth.txt exists.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from replay.tum import T_to_tum, _read_list, associate, tum_to_T
from runtime.camera import CameraModel
from vslam.config import VslamConfig
from vslam.tracker import FrameInput, State, Tracker, TrackResult


@dataclass
class TumFolder:
    """Associated (t_rgb, rgb path, depth path) of a TUM folder, and ground truth (N, 8) or None."""

    root: Path
    frames: list[tuple[float, Path, Path]]
    groundtruth: np.ndarray | None
    stamps: list[str] = field(default_factory=list)  # the rgb.txt stamps as written (estimate lines repeat them)

    @classmethod
    def read(cls, root: str | Path, max_dt: float = 0.02) -> TumFolder:
        root = Path(root)
        for name in ("rgb.txt", "depth.txt"):
            if not (root / name).is_file():
                raise FileNotFoundError(f"{root / name} does not exist (not a TUM RGB-D folder)")
        rgb = [(float(r[0]), r[1]) for r in _read_list(root / "rgb.txt")]
        dep = [(float(r[0]), r[1]) for r in _read_list(root / "depth.txt")]
        rgb_text = [r[0] for r in _read_list(root / "rgb.txt")]
        pairs = associate(rgb, dep, max_dt)
        frames = [(rgb[i][0], root / rgb[i][1], root / dep[j][1]) for i, j in pairs]
        gt = None
        if (root / "groundtruth.txt").is_file():
            rows = _read_list(root / "groundtruth.txt")
            gt = np.array([[float(v) for v in r[:8]] for r in rows]) if rows else np.zeros((0, 8))
        return cls(root, frames, gt, [rgb_text[i] for i, _ in pairs])

    def load(self, i: int, depth_scale: float) -> tuple[float, np.ndarray | None, np.ndarray | None]:
        """(t, rgb uint8 (H, W, 3) or None if unreadable, depth [m] float32 or None)."""
        t, rp, dp = self.frames[i]
        bgr = cv2.imread(str(rp), cv2.IMREAD_COLOR)
        d = cv2.imread(str(dp), cv2.IMREAD_UNCHANGED)
        rgb = cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB) if bgr is not None else None
        depth = (d.astype(np.float32) / np.float32(depth_scale)) if d is not None and d.ndim == 2 else None
        return t, rgb, depth


@dataclass
class RunSummary:
    frames: int
    tracked: int
    track_ms: list[float] = field(default_factory=list)
    lost_stamps: list[float] = field(default_factory=list)
    estimate: list[tuple[float, np.ndarray]] = field(default_factory=list)
    estimate_stamps: list[str] = field(default_factory=list)
    results: list[TrackResult] = field(default_factory=list)

    @property
    def tracked_fraction(self) -> float:
        return self.tracked / self.frames if self.frames else 0.0


def run_sequence(folder: TumFolder, camera: CameraModel, config: VslamConfig | None = None, depth_scale: float = 5000.0,
                 progress: Callable[[int, int, TrackResult], None] | None = None, tracker: Tracker | None = None,
                 keep_results: bool = False) -> tuple[RunSummary, Tracker]:
    """Track every associated frame; returns the summary (estimate of T_map_camera per trusted frame) and the tracker."""
    tr = tracker or Tracker(camera, config)
    s = RunSummary(len(folder.frames), 0)
    for i in range(len(folder.frames)):
        t, rgb, depth = folder.load(i, depth_scale)
        if rgb is None:
            tr.counters["unreadable_image"] += 1
            continue
        res = tr.track(FrameInput(t, rgb, depth))
        s.track_ms.append(res.track_time * 1000.0)
        if res.T_map_camera is not None:
            s.tracked += 1
            s.estimate.append((t, res.T_map_camera))
            s.estimate_stamps.append(folder.stamps[i] if folder.stamps else f"{t:.6f}")
        elif res.state == State.LOST:
            s.lost_stamps.append(t)
        if keep_results:
            s.results.append(res)
        if progress:
            progress(i, len(folder.frames), res)
    return s, tr


def write_estimate(path: str | Path, estimate: list[tuple[float, np.ndarray]], stamps: list[str] | None = None) -> None:
    """TUM trajectory lines; `stamps` (the rgb.txt stamps as written) keep each line's stamp verbatim."""
    lines = ["# timestamp tx ty tz qx qy qz qw (camera optical frame in map)"]
    for k, (t, T) in enumerate(estimate):
        stamp = stamps[k] if stamps else f"{t:.6f}"
        lines.append(f"{stamp} " + " ".join(f"{v:.6f}" for v in T_to_tum(T)))
    Path(path).write_text("\n".join(lines) + "\n")


def align_rigid(A: np.ndarray, B: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """R, t minimising sum |R A_i + t - B_i|^2 (Kabsch / Horn, no scale). A, B (N, 3)."""
    ca, cb = A.mean(0), B.mean(0)
    H = (A - ca).T @ (B - cb)
    U, _, Vt = np.linalg.svd(H)
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(Vt.T @ U.T))])
    R = Vt.T @ D @ U.T
    return R, cb - R @ ca


def ate(estimate: list[tuple[float, np.ndarray]], groundtruth: np.ndarray, max_dt: float = 0.02,
        until: float | None = None) -> tuple[float, int]:
    """ATE RMSE [m] of camera positions after rigid alignment, and the number of frames compared."""
    if groundtruth is None or len(groundtruth) == 0 or not estimate:
        return math.nan, 0
    gt_t = groundtruth[:, 0]
    A, B = [], []
    for t, T in estimate:
        if until is not None and t > until:
            continue
        j = int(np.argmin(np.abs(gt_t - t)))
        if abs(gt_t[j] - t) <= max_dt:
            A.append(T[:3, 3])
            B.append(tum_to_T(groundtruth[j, 1:])[:3, 3])
    if len(A) < 3:
        return math.nan, len(A)
    A, B = np.array(A), np.array(B)
    R, t = align_rigid(A, B)
    err = np.linalg.norm(A @ R.T + t - B, axis=1)
    return float(np.sqrt(np.mean(err**2))), len(A)
