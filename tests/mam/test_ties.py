"""Exact ties: points exactly on each limit are decided as documented, the same by both paths.

A camera with fx = fy = 512, cx = 320, cy = 240 sits at the base origin looking along map x
(no pitch), so camera coordinates are exact: X = -y, Y = -z, Z = x, and pixel coordinates of
the points below are exact binary fractions.
"""

from __future__ import annotations

import math

import numpy as np
from mam_helpers import count, paper_code, points

import mam
from runtime.robot import R_BODY_OPTICAL

T = np.eye(4)
T[:3, :3] = R_BODY_OPTICAL
CAM = mam.CameraModel(512.0, 512.0, 320.0, 240.0, 640, 480, T)
POSE = (0.0, 0.0, 0.0)
ALONG_X = [1.0, 0.0, 0.0]


def test_image_borders_are_half_open():
    # Z = 2: u = 512 * X * 0.5 + 320, v = 512 * Y * 0.5 + 240.
    assert count(points([[2.0, 1.25, 0.0]], [[2.0, 1.25, 0.0]]), CAM, POSE) == 1  # u = 0
    assert count(points([[2.0, -1.25, 0.0]], [[2.0, -1.25, 0.0]]), CAM, POSE) == 0  # u = 640
    assert count(points([[2.0, 0.0, 0.9375]], [[2.0, 0.0, 0.9375]]), CAM, POSE) == 1  # v = 0
    assert count(points([[2.0, 0.0, -0.9375]], [[2.0, 0.0, -0.9375]]), CAM, POSE) == 0  # v = 480
    assert count(points([[0.0, 0.0, 0.0]], [ALONG_X]), CAM, POSE, paper_code(angle=False, scale=False)) == 0  # Z = 0


def _solve(f, target: float, guess: float) -> float:
    """A float x near guess with f(x) == target exactly (walks ulps)."""
    x = guess
    for _ in range(64):
        y = f(x)
        if y == target:
            return x
        x = math.nextafter(x, math.inf if y < target else -math.inf)
    raise AssertionError("no exact solution near the guess")


def test_scale_region_is_closed():
    p = [[2.0, 0.0, 0.0]]  # distance exactly 2
    d_max = _solve(lambda d: 1.2 * d, 2.0, 2.0 / 1.2)
    assert count(points(p, [ALONG_X], d_min=0.1, d_max=d_max), CAM, POSE) == 1
    assert count(points(p, [ALONG_X], d_min=0.1, d_max=math.nextafter(d_max, 0.0)), CAM, POSE) == 0
    d_min = _solve(lambda d: 0.8 * d, 2.0, 2.0 / 0.8)
    assert count(points(p, [ALONG_X], d_min=d_min, d_max=10.0), CAM, POSE) == 1
    assert count(points(p, [ALONG_X], d_min=math.nextafter(d_min, 10.0), d_max=10.0), CAM, POSE) == 0


def test_angle_limit_is_strict():
    pts = points([[2.0, 0.0, 0.0]], [[math.cos(0.4), math.sin(0.4), 0.0]])
    nx = float(pts.normals[0, 0])  # stored after normalisation
    alpha = _solve(math.cos, nx, math.acos(nx))  # cos(alpha_max) * 2 == nx * 2 == dot
    assert count(pts, CAM, POSE, paper_code(alpha_max=alpha)) == 0
    assert count(pts, CAM, POSE, paper_code(alpha_max=alpha + 1e-12)) == 1
