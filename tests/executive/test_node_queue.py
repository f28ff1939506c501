"""The executive node's mission queue on the in-process bus: commands, queries, status, e-stop, restart."""

from __future__ import annotations

import json

import pytest
from exec_helpers import Collector, wait_for

from executive.missions import MissionQueue, MissionSpec
from executive.node import ExecutiveNode, ExecutiveSettings
from executive.store import StateStore
from runtime.bus import Hub, InProcBus, Qos, Role
from runtime.clock import ManualClock
from runtime.msgs import drive, mission, system


class Rig:
    """The executive on the in-process bus. Its clock is manual and never moved here, so the control loop
    never runs: these tests are about the queue alone (missions stay queued)."""

    def __init__(self, state_dir, **settings):
        self.hub = Hub()
        self.settings = ExecutiveSettings(state_dir=state_dir, health_period=0.2, status_period=0.2, **settings)
        self.clock = ManualClock(100.0)
        self.node = ExecutiveNode(InProcBus("executive", self.hub), self.settings, clock=self.clock)
        self.tool = InProcBus("gateway", self.hub, Role.TOOL)
        self.status, self.health = Collector(), Collector()
        self.tool.subscribe("robot/mission/status", mission.MissionStatus, self.status, qos=Qos.RELIABLE)
        self.tool.subscribe("robot/health/status/executive", system.HealthStatus, self.health, qos=Qos.RELIABLE)
        self.estop_pub = self.tool.publisher("robot/safety/estop", drive.EStop)
        self.node.start()

    def command(self, **kw) -> mission.MissionCommandReply:
        return self.tool.query("robot/mission/command", mission.MissionCommand(**kw), mission.MissionCommandReply)

    def submit(self, mid, x=1.0, y=0.5, **kw):
        cmd = dict(id=mid, action=mission.COMMAND_SUBMIT, kind=mission.MISSION_GOAL, **kw)
        cmd["goal"] = dict(x=x, y=y, theta=kw.pop("theta", 0.0))
        return self.command(**cmd)

    def queue(self, finished=True) -> mission.MissionQueue:
        return self.tool.query("robot/mission/queue", mission.MissionQueueRequest(include_finished=finished),
                               mission.MissionQueue)

    def state(self, mid) -> mission.MissionStateReply:
        return self.tool.query("robot/mission/state", mission.MissionStateRequest(id=mid), mission.MissionStateReply)

    def close(self):
        self.tool.close()
        self.node.stop()


@pytest.fixture
def rig(tmp_path):
    r = Rig(tmp_path / "state")
    yield r
    r.close()


def test_submit_is_accepted_queued_and_mirrored_in_status_and_queries(rig):
    r1 = rig.submit("m1", 2.0, 1.0)
    assert r1.accepted and r1.error == mission.COMMAND_OK and r1.id == "m1" and r1.state == mission.GOAL_QUEUED
    assert r1.mission.sequence == 1 and r1.mission.queue_position == 1
    assert r1.mission.tolerance_xy == pytest.approx(0.15) and r1.mission.tolerance_theta == pytest.approx(0.5)
    assert r1.mission.constraint.min_map_points == 60  # the default lambda
    r2 = rig.submit("m2", 3.0, 1.0, constraint=dict(min_map_points=0))  # naive: constraint off
    assert r2.accepted and r2.mission.queue_position == 2 and r2.mission.constraint.min_map_points == 0
    q = rig.queue()
    assert [m.id for m in q.missions] == ["m1", "m2"] and q.active_id == "" and q.revision >= 2
    st = rig.state("m2")
    assert st.found and st.mission.goal.x == 3.0 and st.mission.state == mission.GOAL_QUEUED
    s = wait_for(lambda: (m := rig.status.last()) and m.queue_revision == q.revision and m, what="status")
    assert [m.id for m in s.missions] == ["m1", "m2"] and s.phase == "idle"


def test_refusals_are_typed_and_change_nothing(rig):
    rig.submit("m1")
    rev = rig.queue().revision
    cases = [
        (dict(id="m1", action=mission.COMMAND_SUBMIT, goal=dict(x=9.0)), mission.COMMAND_DUPLICATE_ID),
        (dict(id="m3", action=mission.COMMAND_SUBMIT, goal=dict(x=float("nan"))), mission.COMMAND_INVALID),
        (dict(id="m3", action=mission.COMMAND_SUBMIT, kind=mission.MISSION_FETCH), mission.COMMAND_UNSUPPORTED),
        (dict(id="zz", action=mission.COMMAND_CANCEL), mission.COMMAND_UNKNOWN_ID),
        (dict(id="m1"), mission.COMMAND_INVALID),  # no action
    ]
    for cmd, err in cases:
        rep = rig.command(**cmd)
        assert not rep.accepted and rep.error == err and rep.reason, (cmd, rep)
    assert rig.queue().revision == rev
    dup = rig.command(id="m1", action=mission.COMMAND_SUBMIT, goal=dict(x=9.0))
    assert dup.state == mission.GOAL_QUEUED and dup.mission.id == "m1"  # the existing mission is named
    assert rig.node.counters()["rejected"] == len(cases) + 1
    st = rig.state("nope")
    assert not st.found and st.error == mission.COMMAND_UNKNOWN_ID
    assert rig.state("").error == mission.COMMAND_INVALID


def test_retry_with_the_same_id_and_goal_is_idempotent(rig):
    a = rig.submit("m1", 2.0, 1.0)
    b = rig.submit("m1", 2.0, 1.0)
    assert b.accepted and b.mission.sequence == a.mission.sequence and "already" in b.reason
    assert len(rig.queue().missions) == 1


def test_cancel_a_queued_mission(rig):
    rig.submit("m1")
    rig.submit("m2")
    rep = rig.command(id="m1", action=mission.COMMAND_CANCEL)
    assert rep.accepted and rep.state == mission.GOAL_CANCELED and rep.mission.cause == mission.CAUSE_CANCELED
    assert rig.state("m2").mission.queue_position == 1
    again = rig.command(id="m1", action=mission.COMMAND_CANCEL)
    assert not again.accepted and again.error == mission.COMMAND_FINISHED
    assert [m.id for m in rig.queue(finished=False).missions] == ["m2"]


def test_estop_cancels_the_queue_and_refuses_submissions_until_released(rig):
    rig.submit("m1")
    rig.estop_pub.put(drive.EStop(engaged=True, source="test", reason="hands off"))
    wait_for(lambda: rig.queue().estop_engaged, what="e-stop seen")
    m1 = rig.state("m1").mission
    assert m1.state == mission.GOAL_CANCELED and m1.cause == mission.CAUSE_ESTOP
    rep = rig.submit("m2")
    assert not rep.accepted and rep.error == mission.COMMAND_ESTOP_ENGAGED
    s = wait_for(lambda: (m := rig.status.last()) and m.estop_engaged and m, what="status shows the e-stop")
    assert "hands off" in s.reason
    rig.estop_pub.put(drive.EStop(engaged=False, source="test"))
    wait_for(lambda: not rig.queue().estop_engaged, what="e-stop released")
    assert rig.submit("m2").accepted


def test_restart_reports_what_it_was_doing_and_does_not_drive_on(tmp_path):
    d = tmp_path / "state"
    q = MissionQueue()
    for mid in ("a", "b", "c"):
        q.submit(mid, MissionSpec(x=1.0), 1.0)
    q.start_next(2.0)
    q.finish("a", *_succeeded(), 3.0)
    q.start_next(4.0)
    q.progress("b", 5.0, phase="following", replans=3)
    StateStore(d).save(q)
    rig = Rig(d)
    try:
        got = rig.queue()
        assert got.active_id == ""
        by_id = {m.id: m for m in got.missions}
        assert by_id["a"].state == mission.GOAL_SUCCEEDED
        assert by_id["b"].state == mission.GOAL_FAILED and by_id["b"].cause == mission.CAUSE_RESTARTED
        assert "restarted" in by_id["b"].reason and "following" in by_id["b"].reason and by_id["b"].replans == 3
        assert by_id["c"].state == mission.GOAL_CANCELED and by_id["c"].cause == mission.CAUSE_RESTARTED
        s = wait_for(lambda: rig.status.last(), what="status")
        assert s.active_id == "" and s.phase == "idle" and "restarted" in s.reason and "mission b failed" in s.reason
        # ... and the recovery itself was persisted
        saved = json.loads((d / "missions.json").read_text())
        assert {m["id"]: m["state"] for m in saved["missions"]} == {"a": "succeeded", "b": "failed", "c": "canceled"}
        assert rig.submit("d").mission.sequence == 4
    finally:
        rig.close()


def test_the_queue_survives_a_clean_restart(tmp_path):
    d = tmp_path / "state"
    r = Rig(d)
    r.submit("m1", 1.0, 2.0)
    r.close()
    r2 = Rig(d)
    try:
        m = r2.state("m1").mission
        assert m.goal.y == 2.0 and m.state == mission.GOAL_CANCELED and m.cause == mission.CAUSE_RESTARTED
    finally:
        r2.close()


def test_a_corrupt_state_file_is_moved_aside_and_reported(tmp_path):
    d = tmp_path / "state"
    d.mkdir()
    (d / "missions.json").write_text("{not json")
    r = Rig(d)
    try:
        assert (d / "missions.json.corrupt-1").read_text() == "{not json"
        h = wait_for(lambda: next((m for m in r.health.all() if m.state == system.SERVICE_DEGRADED), None),
                     what="degraded health")
        assert "unreadable" in h.reason
        assert r.submit("m1").accepted  # and it goes on working
    finally:
        r.close()


def test_without_persistence_nothing_is_written(tmp_path):
    d = tmp_path / "state"
    r = Rig(d, persist=False)
    try:
        assert r.submit("m1").accepted
    finally:
        r.close()
    assert not d.exists()


def _succeeded():
    from executive.missions import Cause, MissionState

    return MissionState.SUCCEEDED, Cause.REACHED, "reached"
