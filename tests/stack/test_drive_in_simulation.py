"""End to end in simulation: cmd_vel -> motor bridge -> serial pty -> firmware core -> physics -> truth and odometry."""

from __future__ import annotations

import math
import threading
import time

import pytest

from runtime.bus import Qos, Role
from runtime.clock import from_timestamp
from runtime.msgs import drive, sim
from support.wait import wait_for

pytestmark = pytest.mark.integration


def test_velocity_commands_move_the_simulated_robot(stack, tmp_path):
    link = str(tmp_path / "arduino")
    stack.start("replay", ["-m", "replay"], {"ROBOT_WORLD": "paper_env1", "ROBOT_PTY_LINK": link,
                                             "ROBOT_WIDTH": "160", "ROBOT_HEIGHT": "120", "ROBOT_CAMERA_RATE": "5"})
    stack.start("motor_bridge", ["-m", "motor_bridge"], {"ROBOT_PORT": link, "ROBOT_CLOCK": "bus"})
    execu, obs = stack.bus("executive", Role.SERVICE), stack.bus("observer", Role.EVALUATOR)
    lock = threading.Lock()
    truth, odom = [], []

    def on_truth(m):
        with lock:
            truth.append(m)

    def on_odom(m):
        with lock:
            odom.append(m)

    def last(items):
        with lock:
            return items[-1] if items else None

    obs.subscribe("sim/truth/pose", sim.TruePose, on_truth, depth=5)
    obs.subscribe("robot/drive/odom", drive.Odometry, on_odom, qos=Qos.RELIABLE)
    wait_for(lambda: truth and odom, timeout=15, what="truth and odometry (the bridge reaching the stand-in)")
    x0, o0 = last(truth).pose_world_base, last(odom).pose_odom_base
    sim_t = lambda: from_timestamp(last(truth).header.stamp)  # noqa: E731
    pub = execu.publisher("robot/drive/cmd_vel", drive.VelocityCommand)
    # 0.15 m/s forward, 0.3 rad/s left, for 3 s of simulated time (the simulator may run slower than the wall)
    t_start = sim_t()
    deadline = time.monotonic() + 60
    while sim_t() < t_start + 3.0:
        assert time.monotonic() < deadline, "simulated time stopped advancing"
        pub.put(drive.VelocityCommand(linear=0.15, angular=0.3, source="test"))
        time.sleep(0.05)
    t_cmd_end = sim_t()
    # the bridge's command timeout, then the wheels stop
    wait_for(lambda: sim_t() > t_cmd_end + 1.0 and abs(last(truth).linear) < 0.01 and abs(last(truth).angular) < 0.01,
             timeout=30, what="the robot to stop after the commands")
    x1 = last(truth).pose_world_base
    t1 = from_timestamp(last(truth).header.stamp)
    wait_for(lambda: from_timestamp(last(odom).header.stamp) >= t1, timeout=15, what="odometry up to the same time")
    o1 = last(odom).pose_odom_base
    moved = math.hypot(x1.x - x0.x, x1.y - x0.y)
    turned = math.remainder(x1.theta - x0.theta, 2 * math.pi)
    # ~0.45 m and ~0.9 rad commanded, less the acceleration ramp, plus at most the 0.5 s command timeout
    assert 0.3 < moved < 0.6, moved
    assert 0.6 < turned < 1.1, turned
    # odometry (in its own frame) agrees with the true motion
    o_moved = math.hypot(o1.x - o0.x, o1.y - o0.y)
    o_turned = math.remainder(o1.theta - o0.theta, 2 * math.pi)
    assert abs(o_moved - moved) < 0.03 and abs(o_turned - turned) < 0.05, (o_moved, moved, o_turned, turned)
