"""The pose optimisation's prior term (wheel odometry between frames) and the tracker's odometry uncertainty."""

from __future__ import annotations

import math

import numpy as np
import pytest

from runtime.camera import CameraModel
from runtime.robot import load_robot
from vslam import kernels
from vslam.config import VslamConfig
from vslam.geometry import so3_exp
from vslam.tracker import Tracker

CAM = np.array([262.5, 262.5, 159.5, 119.5, 320.0, 240.0])
BF = CAM[0] * 0.075


def _scene(n=200, seed=1):
    rng = np.random.default_rng(seed)
    Xc = np.stack([rng.uniform(-1.5, 1.5, n), rng.uniform(-1.0, 1.0, n), rng.uniform(1.0, 4.0, n)], 1)
    return Xc  # in the true camera frame; the true pose is the identity


def _observe(Xc, noise=0.0, seed=2):
    rng = np.random.default_rng(seed)
    u = CAM[0] * Xc[:, 0] / Xc[:, 2] + CAM[2]
    v = CAM[1] * Xc[:, 1] / Xc[:, 2] + CAM[3]
    obs = np.stack([u, v, u - BF / Xc[:, 2]], 1) + noise * rng.standard_normal((len(Xc), 3))
    return obs


def _solve(X, obs, R0, t0, prior_R, prior_t, info):
    n = len(X)
    return kernels.pose_optimize(R0, t0, X, obs, np.ones(n, np.bool_), np.ones(n), CAM, BF, 4, 10,
                                 prior_R, prior_t, info)


def test_with_the_prior_alone_the_optimum_is_the_prior_pose():
    R_p = so3_exp(np.array([0.02, -0.15, 0.01]))
    t_p = np.array([0.05, -0.01, 0.12])
    X = np.zeros((0, 3))
    R, t, _, _ = _solve(X, np.zeros((0, 3)), np.eye(3), np.zeros(3), R_p, t_p, np.eye(6) * 1e4)
    assert np.allclose(R, R_p, atol=1e-6) and np.allclose(t, t_p, atol=1e-6)


def test_the_prior_pulls_the_pose_by_its_weight_and_no_prior_changes_nothing():
    X = _scene()
    obs = _observe(X, noise=0.5)
    R_p, t_p = np.eye(3), np.array([0.05, 0.0, 0.0])  # the odometry says 5 cm to the side
    R0, t0 = so3_exp(np.array([0.0, 0.01, 0.0])), np.array([0.01, 0.0, 0.01])
    R_free, t_free, inl_free, _ = _solve(X, obs, R0, t0, R_p, t_p, np.zeros((6, 6)))
    assert np.linalg.norm(t_free) < 0.01 and inl_free.mean() > 0.9
    off = []
    for w in (1e3, 1e5, 1e7, 1e10):
        _, t, _, _ = _solve(X, obs, R0, t0, R_p, t_p, np.eye(6) * w)
        off.append(np.linalg.norm(t - t_p))
    assert all(a > b for a, b in zip(off, off[1:], strict=False)), off
    assert off[0] > 0.04 and off[-1] < 1e-3, off


def test_odometry_information_is_the_base_uncertainty_carried_to_the_camera():
    robot = load_robot()
    cam = CameraModel.from_robot(robot.camera, 320)
    cfg = VslamConfig()
    tr = Tracker(cam, cfg, local_ba="off")
    info = tr._odom_prior_info((0.0, 0.0, 0.0), (0.03, 0.0, 0.0))
    cov = np.linalg.inv(info)
    # yaw of base_link is rotation about the camera's -y axis (optical frame: x right, y down, z forward)
    T_bc = np.asarray(cam.T_base_camera)
    yaw_axis_cam = T_bc[:3, :3].T @ np.array([0.0, 0.0, 1.0])
    s_yaw = cfg.odom_sigma_yaw + cfg.odom_sigma_yaw_per_m * 0.03
    assert math.sqrt(yaw_axis_cam @ cov[3:, 3:] @ yaw_axis_cam) == pytest.approx(s_yaw, rel=1e-9)
    # turning in place: the yaw is less certain than driving straight; no odometry or weight 0: no prior
    turn = np.linalg.inv(tr._odom_prior_info((0.0, 0.0, 0.0), (0.0, 0.0, 0.3)))
    assert yaw_axis_cam @ turn[3:, 3:] @ yaw_axis_cam > yaw_axis_cam @ cov[3:, 3:] @ yaw_axis_cam
    assert tr._odom_prior_info(None, (0.0, 0.0, 0.0)) is None
    off = Tracker(cam, VslamConfig(odom_prior_weight=0.0), local_ba="off")
    assert off._odom_prior_info((0.0, 0.0, 0.0), (0.03, 0.0, 0.0)) is None
    # symmetric, positive definite
    assert np.allclose(info, info.T) and np.all(np.linalg.eigvalsh(info) > 0)
