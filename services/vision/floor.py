"""The floor plane from depth: predicted from the camera's mount and the IMU's tilt, refined by RANSAC.

Frames: points are in the camera's optical frame (z forward, x right, y down). A floor plane is
(n, h): n the unit "up" direction in the optical frame, h the camera's height above the floor [m], so
that a point X lies height(X) = n . X + h above the floor. For a mount with pitch p (positive looking
down) and roll r (yaw does not change the floor), n = (-sin r cos p, -cos r cos p, -sin p).

The prediction is the robot description's mount, rotated by the body's forward tilt from the IMU (report
6.1.1, eq. 19: T' = R(phi^R) T_0). Each frame then refines it with a RANSAC fit of the depth points near the
predicted plane (report 6.1: the floor is the main plane), keeping only planes whose normal is within
`max_tilt` of the prediction; the least-squares fit of the inliers is the frame's floor. Too few floor
points means the floor is not in view.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from runtime.robot import R_BODY_OPTICAL, PoseRPY, rot_x, rot_y, rot_z


@dataclass(frozen=True)
class FloorPlane:
    """height(X) = n . X + h for optical-frame points X [m]; n unit, pointing up."""

    n: np.ndarray
    h: float

    def heights(self, points: np.ndarray) -> np.ndarray:
        """Height above the floor [m] of (..., 3) optical-frame points."""
        return points @ self.n + self.h

    @property
    def pitch(self) -> float:
        """Camera pitch [rad], positive looking down."""
        return float(math.asin(float(np.clip(-self.n[2], -1.0, 1.0))))

    @property
    def roll(self) -> float:
        """Camera roll [rad] (about its forward axis)."""
        return float(math.atan2(-self.n[0], -self.n[1]))

    def angle_to(self, other: FloorPlane) -> float:
        """Angle between the two normals [rad]."""
        return float(math.acos(float(np.clip(self.n @ other.n, -1.0, 1.0))))


def plane_from_mount(T_base_camera: np.ndarray) -> FloorPlane:
    """The floor z = 0 of base_link as seen from a camera mounted at T_base_camera (optical frame in base)."""
    R, t = T_base_camera[:3, :3], T_base_camera[:3, 3]
    return FloorPlane(R.T @ np.array([0.0, 0.0, 1.0]), float(t[2]))


def tilted_mount(T_base_camera: np.ndarray, tilt: float) -> np.ndarray:
    """Report eq. (19): the mount seen from the level floor when the body pitches forward by `tilt` [rad]."""
    T = np.eye(4)
    T[:3, :3] = rot_y(tilt)
    return T @ T_base_camera


def mount_rpy(T_base_camera: np.ndarray) -> PoseRPY:
    """The robot description's pose_base (x, y, z, roll, pitch, yaw) of an optical-frame mount."""
    Rb = T_base_camera[:3, :3] @ R_BODY_OPTICAL.T  # body = Rz(yaw) Ry(pitch) Rx(roll)
    pitch = math.asin(float(np.clip(-Rb[2, 0], -1.0, 1.0)))
    roll = math.atan2(Rb[2, 1], Rb[2, 2])
    yaw = math.atan2(Rb[1, 0], Rb[0, 0])
    x, y, z = (float(v) for v in T_base_camera[:3, 3])
    return PoseRPY(x=x, y=y, z=z, roll=roll, pitch=pitch, yaw=yaw)


def mount_matrix(p: PoseRPY) -> np.ndarray:
    """4x4 optical-frame mount from a pose_base (the same rule as runtime.robot.Camera.T_base_camera)."""
    T = np.eye(4)
    T[:3, :3] = rot_z(p.yaw) @ rot_y(p.pitch) @ rot_x(p.roll) @ R_BODY_OPTICAL
    T[:3, 3] = (p.x, p.y, p.z)
    return T


def mount_with_plane(T_base_camera: np.ndarray, plane: FloorPlane) -> np.ndarray:
    """The mount whose height, pitch and roll are the floor plane's; x, y and yaw kept (the floor cannot see them)."""
    p = mount_rpy(T_base_camera)
    return mount_matrix(PoseRPY(x=p.x, y=p.y, z=plane.h, roll=plane.roll, pitch=plane.pitch, yaw=p.yaw))


@dataclass(frozen=True)
class FloorFit:
    plane: FloorPlane
    inliers: int  # floor points that support the plane
    candidates: int  # points near the predicted plane
    rms: float  # [m] of the inliers
    refined: bool  # False: not enough floor in view, `plane` is the prediction


@dataclass(frozen=True)
class FloorConfig:
    band: float = 0.06  # [m] points within band + band_per_m * range of the prediction are candidates
    band_per_m: float = 0.06
    max_range: float = 2.0  # [m] farther floor is too noisy to fit (and walls' feet bias it)
    inlier_tol: float = 0.008  # [m] at 1 m; grows with range squared (the sensor's axial noise)
    max_tilt: float = math.radians(8.0)  # refined normal within this of the prediction
    max_height_change: float = 0.05  # [m] refined height within this of the prediction
    min_points: int = 120  # fewer floor points: the floor is not in view
    iterations: int = 48
    score_points: int = 1500
    stride: int = 3  # fit on every stride-th pixel in each direction


def fit_floor(points: np.ndarray, predicted: FloorPlane, rng: np.random.Generator,
              cfg: FloorConfig = FloorConfig()) -> FloorFit:
    """RANSAC floor plane from (H, W, 3) optical-frame points (NaN = no return) near the predicted plane."""
    P = points[:: cfg.stride, :: cfg.stride].reshape(-1, 3)
    P = P[np.isfinite(P[:, 2])]
    rng_m = np.linalg.norm(P, axis=1)
    near = (rng_m < cfg.max_range) & (np.abs(P @ predicted.n + predicted.h) < cfg.band + cfg.band_per_m * rng_m)
    C, r = P[near], rng_m[near]
    if len(C) < cfg.min_points:
        return FloorFit(predicted, 0, len(C), float("nan"), False)
    tol = cfg.inlier_tol * np.maximum(r, 0.5) ** 2
    k = cfg.iterations
    # hypotheses scored on a random subset (the refit below uses every candidate)
    sub = rng.choice(len(C), cfg.score_points, replace=False) if len(C) > cfg.score_points else np.arange(len(C))
    Cs, tols = C[sub], tol[sub]
    idx = sub[rng.integers(0, len(sub), (k, 3))]
    a, b, c = C[idx[:, 0]], C[idx[:, 1]], C[idx[:, 2]]
    nrm = np.cross(b - a, c - a)
    ln = np.linalg.norm(nrm, axis=1)
    ok = ln > 1e-9
    nrm = nrm / np.where(ok, ln, 1.0)[:, None]
    nrm *= np.sign(nrm @ predicted.n)[:, None]  # point up, as the prediction
    cosang = nrm @ predicted.n
    ok &= cosang > math.cos(cfg.max_tilt)
    hh = -np.einsum("ij,ij->i", nrm, a)
    ok &= np.abs(hh - predicted.h) < cfg.max_height_change
    if not ok.any():
        return FloorFit(predicted, 0, len(C), float("nan"), False)
    nrm, hh = nrm[ok], hh[ok]
    score = (np.abs(Cs @ nrm.T + hh[None, :]) < tols[:, None]).sum(axis=0)
    best = int(np.argmax(score))
    inl = np.abs(C @ nrm[best] + hh[best]) < tol
    # least squares on the inliers: the normal is the smallest principal axis
    Q = C[inl]
    if len(Q) < cfg.min_points:
        return FloorFit(predicted, int(len(Q)), len(C), float("nan"), False)
    mu = Q.mean(axis=0)
    _, _, vt = np.linalg.svd(Q - mu, full_matrices=False)
    n = vt[2] * np.sign(vt[2] @ predicted.n)
    h = -float(n @ mu)
    plane = FloorPlane(n, h)
    if plane.angle_to(predicted) > cfg.max_tilt or abs(h - predicted.h) > cfg.max_height_change:
        return FloorFit(predicted, int(len(Q)), len(C), float("nan"), False)
    rms = float(np.sqrt(np.mean((Q @ n + h) ** 2)))
    return FloorFit(plane, int(len(Q)), len(C), rms, True)


def ray_floor_range(cam, plane: FloorPlane) -> np.ndarray:
    """(H, W) distance along each pixel's optical axis (z) at which its ray meets the floor; inf above the horizon."""
    u = (np.arange(cam.width) - cam.cx) / cam.fx
    v = (np.arange(cam.height) - cam.cy) / cam.fy
    # ray (u, v, 1) * z: height n . ray * z + h = 0  ->  z = -h / (n . ray)
    dot = plane.n[0] * u[None, :] + plane.n[1] * v[:, None] + plane.n[2]
    with np.errstate(divide="ignore"):
        z = np.where(dot < -1e-6, -plane.h / dot, np.inf)
    return z
