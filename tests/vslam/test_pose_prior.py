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
                                 prior_R, prior_t, info, np.zeros(3), np.zeros(3))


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


# ---- the planar-motion prior ----------------------------------------------------------------------

def _level_camera(h=0.25, yaw=0.3):
    """A forward-looking optical camera at height h over the floor, turned yaw about the map's z: T_cw."""
    R_bc = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])  # optical -> base (x fwd, z up)
    c, s = math.cos(yaw), math.sin(yaw)
    R_wc = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]) @ R_bc
    C = np.array([1.0, -0.5, h])
    return R_wc.T, -R_wc.T @ C, R_bc[2].copy()  # R_cw, t_cw, base z axis in the camera


def _height_tilt(R_cw, t_cw, up_c):
    C = -R_cw.T @ t_cw
    return C[2], math.degrees(math.acos(min(1.0, float(R_cw[:, 2] @ up_c))))


def test_the_planar_prior_alone_sets_the_height_and_levels_the_camera():
    R_true, t_true, up = _level_camera()
    tilt = so3_exp(np.array([0.05, 0.0, -0.08]))  # 5.5 degrees off, and 0.3 m low
    R0 = tilt @ R_true
    t0 = tilt @ t_true + R0 @ np.array([0.0, 0.0, 0.3])
    info = np.eye(6) * 1e-3  # a weak pose prior at the start pose holds the free directions (x, y, yaw)
    plane = np.array([0.25, 1 / 0.02**2, 1 / 0.01**2])
    R, t, _, _ = kernels.pose_optimize(R0, t0, np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0, np.bool_),
                                       np.zeros(0), CAM, BF, 4, 10, R0, t0, info, plane, up)
    h, tl = _height_tilt(R, t, up)
    h0, tl0 = _height_tilt(R0, t0, up)
    assert abs(h0 - 0.25) > 0.1 and tl0 > 5.0
    assert h == pytest.approx(0.25, abs=1e-3) and tl < 0.05, (h, tl)
    # off: the pose stays at the start
    R2, t2, _, _ = kernels.pose_optimize(R0, t0, np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0, np.bool_),
                                         np.zeros(0), CAM, BF, 4, 10, R0, t0, info, np.array([0.25, 0, 0]), up)
    assert np.allclose(R2, R0, atol=1e-9) and np.allclose(t2, t0, atol=1e-9)


def test_a_consistent_planar_prior_keeps_a_well_observed_pose_and_pulls_a_loose_one_level():
    R_true, t_true, up = _level_camera()
    Xc = _scene(n=200)
    X = (Xc - t_true) @ R_true  # map points: the scene seen from the true pose
    obs = _observe(Xc, noise=0.5)
    plane = np.array([0.25, 1 / 0.02**2, 1 / 0.01**2])
    n = len(X)
    start = so3_exp(np.array([0.01, 0.01, 0.0])) @ R_true, t_true + 0.02
    R, t, inl, _ = kernels.pose_optimize(*start, X, obs, np.ones(n, np.bool_), np.ones(n), CAM, BF, 4, 10,
                                         np.eye(3), np.zeros(3), np.zeros((6, 6)), plane, up)
    assert inl.mean() > 0.9 and np.linalg.norm(-R.T @ t - (-R_true.T @ t_true)) < 0.01
    # few far points at the image centre only: height and tilt are loose; the prior holds them
    few = Xc[:, 2] > 3.5
    Xf, of = X[few][:8], obs[few][:8]
    tilt = so3_exp(np.array([0.0, 0.0, 0.06]))  # rolled 3.4 degrees
    loose = [kernels.pose_optimize(tilt @ R_true, tilt @ t_true, Xf, of, np.ones(len(Xf), np.bool_),
                                   np.ones(len(Xf)), CAM, BF, 4, 10, np.eye(3), np.zeros(3), np.zeros((6, 6)), p, up)
             for p in (np.zeros(3), plane)]
    tl_off = _height_tilt(loose[0][0], loose[0][1], up)[1]
    tl_on = _height_tilt(loose[1][0], loose[1][1], up)[1]
    assert tl_on < tl_off, (tl_on, tl_off)


def _ba_problem(plane):
    from vslam import ba

    rng = np.random.default_rng(0)
    poses = []
    for _ in range(3):
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = so3_exp(rng.normal(0, 0.1, 3)), rng.normal(0, 0.3, 3)
        poses.append(T)
    pts = rng.uniform(-1, 1, (40, 3)) + [0.0, 0.0, 4.0]
    e_pose, e_point = np.repeat(np.arange(3), 40), np.tile(np.arange(40), 3)
    obs = np.full((120, 3), np.nan)
    obs[:, :2] = (160.0, 120.0)
    return ba.BaProblem(np.arange(3), np.array(poses), np.array([False, True, True]), np.arange(40), pts, e_pose,
                        e_point, obs, np.ones(120), CAM[:4].copy(), BF, 10, 0, plane, np.array([0.0, -1.0, 0.0]))


def test_local_ba_planar_rows_have_the_jacobian_of_their_residuals(monkeypatch):
    from vslam import ba

    got = {}

    def capture(fun, x0, jac, **kw):
        got.update(fun=fun, jac=jac, x0=x0)
        raise StopIteration

    monkeypatch.setattr(ba, "least_squares", capture)
    with pytest.raises(StopIteration):
        ba.solve(_ba_problem(np.array([0.3, 100.0, 1000.0])))
    fun, jac, x0 = got["fun"], got["jac"], got["x0"]
    E = 120
    assert len(fun(x0)) == 3 * E + 4 * 2  # 4 rows per free pose
    J = jac(x0).toarray()[3 * E:]
    Jn = np.zeros_like(J)
    for i in range(len(x0)):
        d = np.zeros(len(x0))
        d[i] = 1e-6
        Jn[:, i] = (fun(x0 + d)[3 * E:] - fun(x0 - d)[3 * E:]) / 2e-6
    assert np.abs(Jn).max() > 1.0 and np.allclose(J, Jn, atol=1e-6)
    with pytest.raises(StopIteration):
        ba.solve(_ba_problem(None))
    assert len(got["fun"](got["x0"])) == 3 * E
