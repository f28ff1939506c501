"""Builders for the MAM tests (a plain module: tests/conftest.py is the suite-wide conftest)."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

import mam
from mam.reference import predict_reference

ROBOT_YAML = Path(__file__).resolve().parents[2] / "deploy" / "robot.yaml"


def T_map_camera(camera: mam.CameraModel, x: float, y: float, theta: float) -> np.ndarray:
    T_map_base = np.eye(4)
    c, s = math.cos(theta), math.sin(theta)
    T_map_base[:2, :2] = [[c, -s], [s, c]]
    T_map_base[:2, 3] = [x, y]
    return T_map_base @ camera.T_base_camera


def point_seen_at(camera, pose, u: float, v: float, depth: float) -> np.ndarray:
    """Map position of the point that the camera at pose (x, y, theta) sees at pixel (u, v), depth Z [m]."""
    X = (u - camera.cx) / camera.fx * depth
    Y = (v - camera.cy) / camera.fy * depth
    return (T_map_camera(camera, *pose) @ np.array([X, Y, depth, 1.0]))[:3]


def camera_centre(camera, pose) -> np.ndarray:
    return T_map_camera(camera, *pose)[:3, 3]


def points(positions, normals=None, d_min=None, d_max=None, n_visible=None, n_found=None) -> mam.MapPointSet:
    positions = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
    n = len(positions)
    return mam.MapPointSet(
        ids=np.arange(n),
        positions=positions,
        normals=np.asarray(
            normals if normals is not None else np.tile([1.0, 0.0, 0.0], (n, 1)), dtype=np.float64
        ).reshape(-1, 3),
        d_min=np.full(n, 0.5) if d_min is None else np.broadcast_to(np.asarray(d_min, float), (n,)),
        d_max=np.full(n, 5.0) if d_max is None else np.broadcast_to(np.asarray(d_max, float), (n,)),
        n_visible=np.full(n, 10) if n_visible is None else np.broadcast_to(np.asarray(n_visible), (n,)),
        n_found=np.full(n, 10) if n_found is None else np.broadcast_to(np.asarray(n_found), (n,)),
    )


def viewed_point(camera, pose, u=None, v=None, depth=2.0, normal_tilt=0.0, **kw) -> mam.MapPointSet:
    """One point at pixel (u, v) and depth; its mean viewing direction is the current ray turned sideways by
    exactly normal_tilt [rad] (about the axis perpendicular to the ray in the ray's vertical plane)."""
    u = camera.cx if u is None else u
    v = camera.cy if v is None else v
    p = point_seen_at(camera, pose, u, v, depth)
    ray = p - camera_centre(camera, pose)
    ray /= np.linalg.norm(ray)
    up = np.array([0.0, 0.0, 1.0])
    axis = up - ray[2] * ray
    axis /= np.linalg.norm(axis)
    n = ray * math.cos(normal_tilt) + np.cross(axis, ray) * math.sin(normal_tilt)
    assert abs(n @ ray - math.cos(normal_tilt)) < 1e-12
    return points([p], [n], **kw)


def paper_code(**kw) -> mam.MamConfig:
    """The paper's code's model (ORB-SLAM2's scale slack, no detector border, n_found / n_visible), changed by kw:
    the condition tests are written against it."""
    return dataclasses.replace(mam.PAPER_CODE, **kw)


def count(pts, camera, pose, config=mam.PAPER_CODE, grid=None) -> int:
    """Count at one pose from the fast path, asserting the reference agrees."""
    fast = mam.MapPointAssociationModel(pts, camera, config, grid).predict(np.array([pose], dtype=np.float64))
    ref = predict_reference(pts, camera, np.array([pose], dtype=np.float64), config, grid)
    assert fast.tolist() == ref.tolist()
    return int(fast[0])
