"""End to end over the real services as separate processes on Zenoh: the simulator (paper_env1, lockstep on
VSLAM's tracking, reduced real-time factor) feeding camera ingest through hw/camera/raw and the motor bridge
through the Arduino stand-in's pty, VSLAM, mapper, planner and executive; a goal sent on robot/mission/command
is reached, and the true robot is there."""

from __future__ import annotations

import importlib.util
import json
import math
import threading
import time

import pytest

from runtime.bus import Qos, Role
from runtime.msgs import mission, sim

pytestmark = [pytest.mark.integration, pytest.mark.slow]

START = (0.8, 0.8, 0.0)  # paper_env1's robot.start: map = base_link there
GOAL_MAP = (1.0, 0.3)  # 1 m ahead and a little left, in corridor 1


@pytest.mark.skipif(importlib.util.find_spec("planner.node") is None, reason="the planner service is not on this branch")
def test_a_short_goal_in_paper_env1_is_reached_over_the_real_services(stack, tmp_path):
    link = str(tmp_path / "arduino")
    clock = {"ROBOT_CLOCK": "bus"}
    stack.start("replay", ["-m", "replay"], {
        "ROBOT_WORLD": "paper_env1", "ROBOT_PTY_LINK": link, "ROBOT_CAMERA_RATE": "10",
        "ROBOT_REAL_TIME_FACTOR": "0.5", "ROBOT_LOCKSTEP_KEYS": json.dumps(["robot/vslam/tracking"]),
        "ROBOT_LOCKSTEP_TIMEOUT": "10"})
    stack.start("camera_ingest", ["-m", "camera_ingest"], {"ROBOT_DRIVER": "replay", "ROBOT_DOWNSAMPLE": "2", **clock})
    stack.start("motor_bridge", ["-m", "motor_bridge"], {"ROBOT_PORT": link, **clock})
    stack.start("vslam", ["-m", "vslam"], {"ROBOT_WIDTH": "320", **clock})
    stack.start("mapper", ["-m", "mapper"], clock)
    stack.start("planner", ["-m", "planner"], clock)
    ex = stack.start("executive", ["-m", "executive"], {"ROBOT_STATE_DIR": str(tmp_path / "state"), **clock})

    obs = stack.bus("observer", Role.EVALUATOR)
    lock = threading.Lock()
    truth: list = []
    status: list = []

    def keep(into):
        def add(m):
            with lock:
                into.append(m)
        return add

    obs.subscribe("sim/truth/pose", sim.TruePose, keep(truth), depth=2)
    obs.subscribe("robot/mission/status", mission.MissionStatus, keep(status), qos=Qos.RELIABLE)
    gw = stack.bus("gateway", Role.TOOL)
    cmd = mission.MissionCommand(id="e2e", action=mission.COMMAND_SUBMIT, kind=mission.MISSION_GOAL)
    cmd.goal.x, cmd.goal.y = GOAL_MAP
    rep = gw.query("robot/mission/command", request=cmd, reply_type=mission.MissionCommandReply, timeout=5.0)
    assert rep.accepted, rep.reason

    # a guard against a hang, not a speed check: ~60 s here alone, but the soak's load slows the lockstep 3x
    end = time.monotonic() + 240.0
    state = None
    while time.monotonic() < end:
        st = gw.query("robot/mission/state", mission.MissionStateRequest(id="e2e"), mission.MissionStateReply,
                      timeout=5.0)
        state = st.mission
        if state.state in (mission.GOAL_SUCCEEDED, mission.GOAL_FAILED, mission.GOAL_CANCELED):
            break
        time.sleep(0.5)
    with lock:
        phases = sorted({s.phase for s in status})
    assert state is not None and state.state == mission.GOAL_SUCCEEDED, (state, phases, ex.output()[-3000:])
    with lock:
        p = truth[-1].pose_world_base
    gx = START[0] + GOAL_MAP[0] * math.cos(START[2]) - GOAL_MAP[1] * math.sin(START[2])
    gy = START[1] + GOAL_MAP[0] * math.sin(START[2]) + GOAL_MAP[1] * math.cos(START[2])
    assert math.hypot(p.x - gx, p.y - gy) < 0.2, (p, gx, gy)  # the truth agrees (tolerance + VSLAM error)
    assert "following" in phases and state.travelled > 0.8
