"""Path following (turn, straight, turn) and the VSLAM + odometry pose estimate, on a kinematic robot."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from executive.follow import FollowerConfig, Motion, PathFollower, Waypoint, segments
from executive.pose import PoseEstimator, between, compose, inverse, wrap

CFG = FollowerConfig()


def drive(follower, pose, dt=0.05, steps=4000, noise=None, lag=0):
    """Integrate the unicycle under the follower's commands; returns (final pose, commands, path length)."""
    x, y, th = pose
    cmds, length = [], 0.0
    hist = [(x, y, th)] * (lag + 1)
    rng = np.random.default_rng(0)
    for _ in range(steps):
        seen = hist[0]
        if noise:
            seen = (seen[0] + rng.normal(0, noise), seen[1] + rng.normal(0, noise), seen[2] + rng.normal(0, noise))
        c = follower.step(seen, dt)
        cmds.append(c)
        if c.done or c.off_path:
            break
        x += c.linear * math.cos(th) * dt
        y += c.linear * math.sin(th) * dt
        th = wrap(th + c.angular * dt)
        length += abs(c.linear) * dt
        hist = hist[1:] + [(x, y, th)]
    return (x, y, th), cmds, length


def path_tft(x0, y0, th0, x1, y1, th1, backward=False):
    """The planner's shape: start, turn, straight, final turn."""
    d = math.atan2(y1 - y0, x1 - x0) + (math.pi if backward else 0.0)
    return [Waypoint(x0, y0, th0, Motion.START), Waypoint(x0, y0, d, Motion.TURN, wrap(d - th0)),
            Waypoint(x1, y1, d, Motion.BACKWARD if backward else Motion.FORWARD),
            Waypoint(x1, y1, th1, Motion.TURN, wrap(th1 - d))]


def test_segments_of_the_planners_motion():
    segs = segments(path_tft(0, 0, 0, 1, 1, math.pi))
    assert [s.motion for s in segs] == [Motion.TURN, Motion.FORWARD, Motion.TURN]
    assert segs[0].turn == pytest.approx(math.pi / 4) and segs[1].length == pytest.approx(math.sqrt(2))


def test_segments_of_states_without_motion_are_turn_forward_turn():
    segs = segments([Waypoint(0, 0, 0, Motion.START), Waypoint(0, 2, 0, Motion.START)])
    assert [s.motion for s in segs] == [Motion.TURN, Motion.FORWARD, Motion.TURN]


@pytest.mark.parametrize("backward", [False, True])
def test_turn_straight_turn_reaches_the_goal_within_tolerance(backward):
    f = PathFollower(path_tft(0, 0, 0.3, 2.0, 1.0, -2.0, backward), CFG)
    end, cmds, length = drive(f, (0, 0, 0.3))
    assert cmds[-1].done
    assert math.hypot(end[0] - 2.0, end[1] - 1.0) < 0.03 and abs(wrap(end[2] + 2.0)) < 0.05
    assert length == pytest.approx(math.hypot(2, 1), abs=0.05)
    assert all(abs(c.linear) <= CFG.max_linear + 1e-9 and abs(c.angular) <= CFG.max_angular + 1e-9 for c in cmds)
    if backward:
        assert all(c.linear <= 0 for c in cmds)


def test_speed_changes_stay_within_the_acceleration_limits():
    f = PathFollower(path_tft(0, 0, 0, 3.0, 0, 0), CFG)
    _, cmds, _ = drive(f, (0, 0, 0))
    dv = np.diff([c.linear for c in cmds])
    assert dv.max() <= CFG.linear_accel * 0.05 + 1e-9  # speeding up is ramped
    assert max(c.linear for c in cmds) == pytest.approx(CFG.max_linear)


def test_a_turn_goes_the_way_the_path_says_not_the_short_way():
    # +270 degrees counter-clockwise, although -90 would be shorter: the planner checked this one
    p = [Waypoint(0, 0, 0, Motion.START), Waypoint(0, 0, -math.pi / 2, Motion.TURN, 1.5 * math.pi)]
    f = PathFollower(p, CFG)
    end, cmds, _ = drive(f, (0, 0, 0))
    assert cmds[-1].done and abs(wrap(end[2] + math.pi / 2)) < 0.05
    assert all(c.angular >= 0 for c in cmds)
    assert sum(c.angular for c in cmds) * 0.05 == pytest.approx(1.5 * math.pi, abs=0.08)


def test_pose_noise_and_lag_are_tolerated():
    f = PathFollower(path_tft(0, 0, 0, 2.0, -1.0, 1.0), CFG)
    end, cmds, _ = drive(f, (0, 0, 0), noise=0.005, lag=2)
    assert cmds[-1].done and math.hypot(end[0] - 2.0, end[1] + 1.0) < 0.06


def test_off_the_path_stops_and_says_why():
    f = PathFollower(path_tft(0, 0, 0, 2.0, 0, 0), CFG)
    f.step((0.5, 0.0, 0.0), 0.05)
    c = f.step((0.6, 0.4, 0.0), 0.05)
    assert c.off_path and "off the line" in c.off_path and c.linear == 0 and c.angular == 0


@pytest.mark.parametrize("turn", [True, False])
def test_a_motion_that_does_not_move_the_robot_stops_as_stalled(turn):
    """The robot pushed against a wall (paper_env2 seed 4: an exploring turn pushed on for 175 s): a motion
    commanded for stall_timeout without advancing stops off the path; a slow one that advances does not."""
    path = ([Waypoint(0, 0, 0, Motion.START), Waypoint(0, 0, 2.0, Motion.TURN, 2.0)] if turn
            else path_tft(0, 0, 0, 2.0, 0, 0))
    f = PathFollower(path, CFG)
    t, cmd = 0.0, None
    while t < 10.0:
        cmd = f.step((0.0, 0.0, 0.0), 0.05)
        if cmd.off_path:
            break
        t += 0.05
    assert cmd.off_path.startswith("stalled") and ("turn" in cmd.off_path) == turn, cmd
    assert 2.9 <= t <= 3.2 and cmd.linear == 0 and cmd.angular == 0
    off = FollowerConfig(stall_timeout=0.0)
    f = PathFollower(path, off)
    assert not any(f.step((0.0, 0.0, 0.0), 0.05).off_path for _ in range(200))
    slow = FollowerConfig(turn_speed=0.12, max_linear=0.05)
    end, cmds, _ = drive(PathFollower(path, slow), (0.0, 0.0, 0.0), steps=20000)
    assert cmds[-1].done and not any(c.off_path for c in cmds)


@settings(max_examples=40, deadline=None)
@given(st.floats(-3, 3), st.floats(-3, 3), st.floats(-3, 3), st.floats(-3, 3), st.booleans())
def test_any_planner_motion_is_driven_to_its_end(x1, y1, th1, th0, backward):
    if math.hypot(x1, y1) < 0.05:
        return
    f = PathFollower(path_tft(0, 0, th0, x1, y1, th1, backward), CFG)
    end, cmds, _ = drive(f, (0, 0, th0), steps=6000)
    assert cmds[-1].done, cmds[-1]
    assert math.hypot(end[0] - x1, end[1] - y1) < 0.03 and abs(wrap(end[2] - th1)) < 0.05


# ---- pose estimate ---------------------------------------------------------------------------------

def test_se2_algebra():
    a, b = (1.0, 2.0, 0.5), (-0.3, 0.7, 2.0)
    assert compose(a, inverse(a)) == pytest.approx((0, 0, 0), abs=1e-12)
    assert compose(a, between(a, b)) == pytest.approx(b)


def test_vslam_anchor_plus_odometry_increment():
    est = PoseEstimator()
    # odom frame is rotated and shifted from map; the robot drives 1 m forward along +x of map
    T_map_odom = (0.5, -1.0, math.pi / 2)
    odom_of = lambda p: compose(inverse(T_map_odom), p)  # noqa: E731
    for i in range(101):
        t = i * 0.02
        est.add_odom(t, odom_of((0.5 * t, 0.0, 0.0)))
    assert est.estimate() is None  # no VSLAM pose yet
    est.add_vslam(1.0, (0.5, 0.0, 0.0), trusted=True)  # the frame taken at t=1 s
    e = est.estimate()
    assert e.pose == pytest.approx((1.0, 0.0, 0.0), abs=1e-9) and not e.dead_reckoning and e.vslam_stamp == 1.0
    # a frame of a late VSLAM pose (taken between odometry samples) is interpolated
    est.add_vslam(1.01, (0.505, 0.01, 0.0), trusted=True)
    assert est.estimate().pose == pytest.approx((1.0, 0.01, 0.0), abs=1e-9)
    est.add_vslam(1.5, (9.0, 9.0, 0.0), trusted=False)  # lost: ignored, dead reckoning
    e = est.estimate()
    assert e.dead_reckoning and e.pose == pytest.approx((1.0, 0.01, 0.0), abs=1e-9)


def test_odometry_reset_is_carried_across():
    est = PoseEstimator()
    est.add_odom(0.0, (0.0, 0.0, 0.0))
    est.add_vslam(0.0, (2.0, 3.0, 0.0), True)
    est.add_odom(0.02, (0.01, 0.0, 0.0))
    est.add_odom(0.04, (5.0, 5.0, 0.0))  # the bridge restarted with another baseline
    est.add_odom(0.06, (5.01, 5.0, 0.0))
    assert est.estimate().pose == pytest.approx((2.02, 3.0, 0.0), abs=1e-9)
