"""The mission queue over real Zenoh: the executive as a process, commands and queries from another session,
and a crash (SIGKILL) followed by a restart on the same state directory."""

from __future__ import annotations

import signal

import pytest
from exec_helpers import Collector, wait_for

from executive.missions import Cause, MissionQueue, MissionSpec, MissionState
from executive.store import StateStore
from runtime.bus import Qos, Role
from runtime.msgs import mission

pytestmark = pytest.mark.integration


def start_executive(stack, state_dir):
    return stack.start("executive", ["-m", "executive"], {"ROBOT_STATE_DIR": str(state_dir),
                                                          "ROBOT_STATUS_PERIOD": "0.2"})


def test_queue_over_zenoh_survives_a_crash(stack, tmp_path):
    d = tmp_path / "state"
    q = MissionQueue()  # what a previous run left: one done, one active, one queued
    for mid in ("done", "running", "waiting"):
        q.submit(mid, MissionSpec(x=1.0, y=2.0), 1.0)
    q.start_next(2.0)
    q.finish("done", MissionState.SUCCEEDED, Cause.REACHED, "goal reached", 3.0)
    q.start_next(4.0)
    q.progress("running", 4.5, phase="following")
    StateStore(d).save(q)

    proc = start_executive(stack, d)
    gw = stack.bus("gateway", Role.TOOL)
    status = Collector()
    gw.subscribe("robot/mission/status", mission.MissionStatus, status, qos=Qos.RELIABLE)

    def query(key, req, rep):
        return gw.query(key, req, rep, timeout=5.0)

    got = {m.id: m for m in query("robot/mission/queue", mission.MissionQueueRequest(include_finished=True),
                                  mission.MissionQueue).missions}
    assert got["running"].state == mission.GOAL_FAILED and got["running"].cause == mission.CAUSE_RESTARTED
    assert got["waiting"].state == mission.GOAL_CANCELED and got["done"].state == mission.GOAL_SUCCEEDED
    s = wait_for(lambda: status.last(), timeout=10, what="status over zenoh")
    assert "restarted" in s.reason and s.active_id == ""

    rep = query("robot/mission/command", mission.MissionCommand(id="new", action=mission.COMMAND_SUBMIT,
                                                                goal=dict(x=3.0, y=-1.0)), mission.MissionCommandReply)
    assert rep.accepted and rep.state == mission.GOAL_QUEUED and rep.mission.sequence == 4
    bad = query("robot/mission/command", mission.MissionCommand(id="new2", action=mission.COMMAND_SUBMIT,
                                                                goal=dict(x=float("inf"))), mission.MissionCommandReply)
    assert not bad.accepted and bad.error == mission.COMMAND_INVALID and "finite" in bad.reason

    # it becomes active and waits for a VSLAM pose (there is none in this test)
    active = wait_for(lambda: (r := _state(gw, "new")) and r.mission.state == mission.GOAL_ACTIVE and r,
                      timeout=10, what="the mission to start")
    assert active.mission.phase == "waiting_for_pose"
    proc.popen.send_signal(signal.SIGKILL)  # a crash: no clean shutdown
    proc.popen.wait(5)
    start_executive(stack, d)
    st = wait_for(lambda: _state(gw, "new"), timeout=10, what="the restarted executive")
    assert st.found and st.mission.goal.x == 3.0
    assert st.mission.state == mission.GOAL_FAILED and st.mission.cause == mission.CAUSE_RESTARTED
    assert "waiting_for_pose" in st.mission.reason


def _state(bus, mid):
    try:
        return bus.query("robot/mission/state", mission.MissionStateRequest(id=mid), mission.MissionStateReply,
                         timeout=1.0)
    except Exception:  # noqa: BLE001 - not up yet
        return None
