"""TUM RGB-D folders: write a rendered sequence and read it back."""

import math

import numpy as np
import pytest

from replay.render import camera_pose
from replay.trajectory import polyline_waypoints, timed_poses
from replay.tum import DEPTH_SCALE, quat_to_rot, read_tum, render_sequence, rot_to_quat, write_tum
from replay.world import load_world


@pytest.fixture(scope="module")
def robot():
    from runtime.robot import load_robot

    return load_robot()


def test_quaternion_round_trip():
    rng = np.random.default_rng(0)
    for _ in range(50):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        R = quat_to_rot(q)
        assert np.allclose(R @ R.T, np.eye(3), atol=1e-12)
        q2 = rot_to_quat(R)
        assert np.allclose(q2, q if q[3] >= 0 else -q, atol=1e-9)


def test_timed_poses_speed_and_rate():
    wps = [(0.0, 0.0, 0.0), (1.5, 0.0, 0.0), (1.5, 0.0, math.pi / 2)]
    t, p = timed_poses(wps, speed=0.3, rate=10.0, angular_speed=1.0)
    assert t[1] - t[0] == pytest.approx(0.1)
    assert t[-1] == pytest.approx(5.0 + math.pi / 2, abs=0.1)
    i = int(np.argmin(np.abs(t - 2.5)))
    assert p[i, 0] == pytest.approx(0.75, abs=1e-9) and p[i, 2] == 0.0
    assert p[-1, 2] == pytest.approx(math.pi / 2, abs=0.1)


def test_write_and_read_back(tmp_path, robot):
    w = load_world("maze")
    wps = polyline_waypoints(np.array([[0.5, 0.5], [0.5, 1.0], [0.8, 1.5]]), math.pi / 2)
    frames = list(render_sequence(w, robot, wps, speed=0.3, rate=5.0, rng=np.random.default_rng(3), width=320, t0=100.0))
    n = write_tum(tmp_path / "seq", frames, name="maze")
    assert n == len(frames) > 5
    seq = read_tum(tmp_path / "seq")
    assert len(seq) == n
    assert seq.groundtruth.shape == (n, 8)
    for i in (0, n // 2, n - 1):
        t, rgb, depth = seq.frame(i)
        t0, rgb0, depth0, T0 = frames[i]
        assert t == pytest.approx(t0, abs=1e-6)
        assert np.array_equal(rgb, rgb0)
        assert rgb.shape == (240, 320, 3) and depth.dtype == np.float32
        assert np.array_equal(depth == 0, depth0 == 0)
        assert np.abs(depth - depth0).max() <= 0.5 / DEPTH_SCALE + 1e-6
        T = seq.pose_at(t)
        assert np.allclose(T, T0, atol=1e-5)
    # ground truth is the optical frame: its z axis points along the robot's heading, pitched down
    x, y, th = wps[0]
    T_expect = camera_pose(x, y, th, robot.camera.T_base_camera())
    assert np.allclose(seq.pose_at(100.0), T_expect, atol=1e-5)
    assert seq.pose_at(100.0)[2, 2] < 0  # looking slightly down


def test_association_within_20ms(tmp_path):
    (tmp_path / "rgb.txt").write_text("# c\n1.000 rgb/a.png\n1.100 rgb/b.png\n1.300 rgb/c.png\n")
    (tmp_path / "depth.txt").write_text("# d\n1.010 depth/a.png\n1.095 depth/b.png\n1.350 depth/c.png\n")
    seq = read_tum(tmp_path)
    assert [(round(p[0], 3), round(p[2], 3)) for p in seq.pairs] == [(1.0, 1.01), (1.1, 1.095)]
    assert seq.groundtruth is None
