"""End to end in simulation: cmd_vel -> motor bridge -> serial pty -> firmware core -> physics -> truth and odometry."""

from __future__ import annotations

import math
import threading
import time

import pytest

from runtime.bus import Qos, Role
from runtime.msgs import drive, sim

pytestmark = pytest.mark.integration


def test_velocity_commands_move_the_simulated_robot(stack, tmp_path):
    link = str(tmp_path / "arduino")
    stack.start("replay", ["-m", "replay"], {"ROBOT_WORLD": "paper_env1", "ROBOT_PTY_LINK": link,
                                             "ROBOT_WIDTH": "160", "ROBOT_HEIGHT": "120", "ROBOT_CAMERA_RATE": "5"})
    stack.start("motor_bridge", ["-m", "motor_bridge"], {"ROBOT_PORT": link, "ROBOT_CLOCK": "bus"})
    execu, obs = stack.bus("executive", Role.SERVICE), stack.bus("observer", Role.EVALUATOR)
    lock = threading.Lock()
    truth, odom = [], []
    obs.subscribe("sim/truth/pose", sim.TruePose, lambda m: truth.append(m), depth=5)
    obs.subscribe("robot/drive/odom", drive.Odometry, lambda m: odom.append(m), qos=Qos.RELIABLE)
    end = time.monotonic() + 15
    while time.monotonic() < end and not (truth and odom):
        time.sleep(0.05)
    assert truth and odom, "no truth or no odometry: the bridge did not reach the stand-in"
    with lock:
        x0 = truth[-1].pose_world_base
        o0 = odom[-1].pose_odom_base
    pub = execu.publisher("robot/drive/cmd_vel", drive.VelocityCommand)
    t_end = time.monotonic() + 3.0
    while time.monotonic() < t_end:  # 0.15 m/s forward, 0.3 rad/s left, for 3 s
        pub.put(drive.VelocityCommand(linear=0.15, angular=0.3, source="test"))
        time.sleep(0.05)
    time.sleep(1.2)  # command timeout, then the wheels stop
    with lock:
        x1 = truth[-1].pose_world_base
        o1 = odom[-1].pose_odom_base
    moved = math.hypot(x1.x - x0.x, x1.y - x0.y)
    turned = math.remainder(x1.theta - x0.theta, 2 * math.pi)
    assert 0.3 < moved < 0.6, moved  # ~0.45 m commanded, less the acceleration ramp
    assert 0.6 < turned < 1.1, turned  # ~0.9 rad commanded
    # odometry (in its own frame) agrees with the true motion
    o_moved = math.hypot(o1.x - o0.x, o1.y - o0.y)
    o_turned = math.remainder(o1.theta - o0.theta, 2 * math.pi)
    assert abs(o_moved - moved) < 0.03 and abs(o_turned - turned) < 0.05, (o_moved, moved, o_turned, turned)
    # and the robot has stopped
    time.sleep(0.3)
    with lock:
        assert abs(truth[-1].linear) < 0.01
