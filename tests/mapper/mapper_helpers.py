"""Helpers of the mapper tests: constructed depth scans."""

from __future__ import annotations

import math

import numpy as np

from runtime.camera import CameraModel
from runtime.robot import load_robot

ROBOT = load_robot()
T_BC = ROBOT.camera.T_base_camera()
CAM = CameraModel.from_robot(ROBOT.camera, 160)


def planar(x, y, th):
    c, s = math.cos(th), math.sin(th)
    T = np.eye(4)
    T[:2, :2] = [[c, -s], [s, c]]
    T[0, 3], T[1, 3] = x, y
    return T


def box_scan(cam: CameraModel, T_map_camera: np.ndarray, wall_x: float, floor: bool = True,
             box: tuple[float, float, float, float, float] | None = None) -> np.ndarray:
    """A constructed depth image [m]: the floor z = 0, a wall at x = wall_x (map frame, facing -x, infinite),
    and optionally an axis-aligned box (x0, x1, y0, y1, height) on the floor; 0 where the nearest hit is
    beyond the camera's range."""
    v, u = np.mgrid[0:cam.height, 0:cam.width]
    d_cam = np.stack([(u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy, np.ones_like(u, float)], axis=-1)
    R, o = T_map_camera[:3, :3], T_map_camera[:3, 3]
    d = d_cam @ R.T  # map-frame ray per unit of optical depth
    t = np.full(d.shape[:2], np.inf)
    with np.errstate(divide="ignore", invalid="ignore"):
        tw = (wall_x - o[0]) / d[..., 0]
        t = np.where((tw > 0), np.minimum(t, tw), t)
        if floor:
            tf = -o[2] / d[..., 2]
            t = np.where(tf > 0, np.minimum(t, tf), t)
        if box is not None:
            x0, x1, y0, y1, h = box
            tmin = np.full(t.shape, -np.inf)
            tmax = np.full(t.shape, np.inf)
            for axis, lo, hi in ((0, x0, x1), (1, y0, y1), (2, 0.0, h)):
                a = (lo - o[axis]) / d[..., axis]
                b = (hi - o[axis]) / d[..., axis]
                tmin = np.maximum(tmin, np.minimum(a, b))
                tmax = np.minimum(tmax, np.maximum(a, b))
            hitb = (tmax >= tmin) & (tmin > 0)
            t = np.where(hitb, np.minimum(t, tmin), t)
    depth = np.where(np.isfinite(t) & (t >= cam.depth_min) & (t <= cam.depth_max), t, 0.0)
    return depth.astype(np.float32)


