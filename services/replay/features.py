"""Visual-feature check of rendered camera sequences: ORB features and frame-to-frame matches.

Used by the world check (do the shipped worlds make a distance-optimal route lose tracking?) and by
the snapshot tool. The loss criterion follows ORB-SLAM2: tracking is lost with fewer than 30 inliers.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from replay.render import RgbdCamera, camera_pose
from runtime.camera import CameraModel


@dataclass
class FeatureTrack:
    """Per frame: ORB keypoints, ratio-test matches to the previous frame, and PnP-RANSAC inliers among
    them (3-D points from the previous frame's depth); frame 0 has matches = inliers = -1."""

    poses: list[tuple[float, float, float]]
    keypoints: np.ndarray
    matches: np.ndarray
    inliers: np.ndarray


def track_features(camera: RgbdCamera, T_base_camera: np.ndarray, poses: list[tuple[float, float, float]],
                   rng: np.random.Generator, n_features: int = 1000, ratio: float = 0.8) -> FeatureTrack:
    """Render noisy frames at robot poses (x, y, theta) and count ORB features / matches / inliers."""
    orb = cv2.ORB_create(n_features)
    bf = cv2.BFMatcher(cv2.NORM_HAMMING)
    intr: CameraModel = camera.intr
    K = intr.K()
    nk, nm, ni = [], [], []
    prev = None
    for x, y, th in poses:
        rgb, depth = camera.capture(camera_pose(x, y, th, T_base_camera), rng)
        grey = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)
        kp, des = orb.detectAndCompute(grey, None)
        nk.append(len(kp))
        if prev is None:
            nm.append(-1)
            ni.append(-1)
        else:
            pkp, pdes, pdepth = prev
            good = []
            if des is not None and pdes is not None and len(des) >= 2 and len(pdes) >= 2:
                for pair in bf.knnMatch(pdes, des, k=2):
                    if len(pair) == 2 and pair[0].distance < ratio * pair[1].distance:
                        good.append(pair[0])
            nm.append(len(good))
            ni.append(_pnp_inliers(pkp, kp, good, pdepth, K))
        prev = (kp, des, depth)
    return FeatureTrack(list(poses), np.array(nk), np.array(nm), np.array(ni))


def _pnp_inliers(pkp, kp, good, pdepth: np.ndarray, K: np.ndarray) -> int:
    if len(good) < 6:
        return 0
    uv0 = np.array([pkp[m.queryIdx].pt for m in good], np.float32)
    uv1 = np.array([kp[m.trainIdx].pt for m in good], np.float32)
    ui = np.clip(np.round(uv0[:, 0]).astype(int), 0, pdepth.shape[1] - 1)
    vi = np.clip(np.round(uv0[:, 1]).astype(int), 0, pdepth.shape[0] - 1)
    z = pdepth[vi, ui]
    ok = z > 0
    if ok.sum() < 6:
        return 0
    X = np.stack([(uv0[ok, 0] - K[0, 2]) / K[0, 0] * z[ok], (uv0[ok, 1] - K[1, 2]) / K[1, 1] * z[ok], z[ok]], axis=1)
    found, _, _, inl = cv2.solvePnPRansac(X.astype(np.float64), uv1[ok].astype(np.float64), K, None,
                                          iterationsCount=100, reprojectionError=3.0, confidence=0.99)
    return int(len(inl)) if found and inl is not None else 0
