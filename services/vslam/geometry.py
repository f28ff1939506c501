"""Small rigid-transform helpers (4x4 homogeneous matrices, planar poses). Pure numpy."""

from __future__ import annotations

import math

import numpy as np


def inv(T: np.ndarray) -> np.ndarray:
    """Inverse of a rigid 4x4 transform."""
    R, t = T[:3, :3], T[:3, 3]
    out = np.eye(4)
    out[:3, :3] = R.T
    out[:3, 3] = -R.T @ t
    return out


def planar(x: float, y: float, theta: float) -> np.ndarray:
    """4x4 transform of a planar pose (x, y [m], theta [rad] about z)."""
    c, s = math.cos(theta), math.sin(theta)
    T = np.eye(4)
    T[:2, :2] = [[c, -s], [s, c]]
    T[0, 3], T[1, 3] = x, y
    return T


def to_planar(T: np.ndarray) -> tuple[float, float, float]:
    """(x, y, yaw) of a 4x4 transform (yaw of its x axis in the xy plane)."""
    return float(T[0, 3]), float(T[1, 3]), math.atan2(T[1, 0], T[0, 0])


def rotation_angle(R: np.ndarray) -> float:
    """Angle [rad] of a rotation matrix."""
    return math.acos(max(-1.0, min(1.0, (float(np.trace(R)) - 1.0) / 2.0)))


def so3_exp(w: np.ndarray) -> np.ndarray:
    th = float(np.linalg.norm(w))
    if th < 1e-12:
        return np.eye(3)
    k = w / th
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(th) * K + (1 - math.cos(th)) * K @ K


def so3_log(R: np.ndarray) -> np.ndarray:
    th = rotation_angle(R)
    if th < 1e-9:
        return np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]]) / 2
    if math.pi - th < 1e-6:
        # axis from the symmetric part
        A = (R + np.eye(3)) / 2
        k = np.sqrt(np.clip(np.diag(A), 0, None))
        i = int(np.argmax(k))
        k = A[:, i] / max(k[i], 1e-12)
        return th * k / np.linalg.norm(k)
    return th / (2 * math.sin(th)) * np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])


def orthonormalize(T: np.ndarray) -> np.ndarray:
    """The nearest rigid transform to T (its rotation projected on SO(3)): composing poses frame after
    frame would otherwise amplify rounding errors."""
    U, _, Vt = np.linalg.svd(T[:3, :3])
    R = U @ Vt
    if np.linalg.det(R) < 0:
        U[:, -1] *= -1
        R = U @ Vt
    out = np.array(T, dtype=np.float64, copy=True)
    out[:3, :3] = R
    out[3] = (0, 0, 0, 1)
    return out
