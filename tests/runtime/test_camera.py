"""runtime.camera.CameraModel: the one pinhole model (construction, rescaling, projection)."""

from __future__ import annotations

import numpy as np
import pytest

import mam
from runtime.camera import CameraModel
from runtime.robot import load_robot

ROBOT = load_robot()


def test_from_robot_is_what_the_mam_loads():
    cam = CameraModel.from_robot(ROBOT.camera)
    assert cam == mam.camera_from_robot_yaml("deploy/robot.yaml")
    assert (cam.width, cam.height, cam.depth_min, cam.depth_max) == (640, 480, 0.35, 4.5)
    np.testing.assert_allclose(cam.T_base_camera, ROBOT.camera.T_base_camera())


def test_scaled_and_downsampled_keep_pixel_centres():
    cam = CameraModel.from_robot(ROBOT.camera)
    half = cam.scaled(320, 240)
    assert half == cam.downsampled(2) == CameraModel.from_robot(ROBOT.camera, 320)
    # pixel centres kept: (319.5 + 0.5) / 2 - 0.5 (the naive cx / 2 = 159.75 is a quarter pixel off)
    assert (half.fx, half.cx, half.cy) == (262.5, 159.5, 119.5)
    assert cam.downsampled(1) is cam
    with pytest.raises(ValueError, match="factor"):
        cam.downsampled(0)


def test_project_backproject_round_trip():
    cam = CameraModel(525.0, 525.0, 319.5, 239.5, 640, 480)
    rng = np.random.default_rng(1)
    depth = rng.uniform(0.5, 4.0, (480, 640))
    depth[10, 20] = 0.0
    depth[11, 20] = np.nan
    pts = cam.backproject(depth)
    assert np.isnan(pts[10, 20]).all() and np.isnan(pts[11, 20]).all()
    uv, inside = cam.project(pts[100:110, 200:210].reshape(-1, 3))
    v, u = np.mgrid[100:110, 200:210]
    np.testing.assert_allclose(uv, np.stack([u.ravel(), v.ravel()], 1), atol=1e-9)
    assert inside.all()
    _, inside = cam.project(np.array([[0.0, 0.0, -1.0], [10.0, 0.0, 1.0], [0.0, 0.0, 1.0]]))
    assert inside.tolist() == [False, False, True]
    with pytest.raises(ValueError, match="640x480"):
        cam.backproject(np.zeros((240, 320)))


def test_rejects_bad_values():
    with pytest.raises(ValueError, match="fx"):
        CameraModel(float("nan"), 1.0, 0.0, 0.0, 640, 480)
    with pytest.raises(ValueError, match="depth range"):
        CameraModel(1.0, 1.0, 0.0, 0.0, 640, 480, depth_min=5.0, depth_max=4.0)
    with pytest.raises(ValueError, match="width"):
        CameraModel(1.0, 1.0, 0.0, 0.0, True, 480)
