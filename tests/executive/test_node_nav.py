"""The executive's control loop on the in-process bus: a scripted planner and VSLAM, a kinematic robot driven by
its cmd_vel, the manual clock moved tick by tick (wiring: plan requests, commands, outcomes, e-stop, cancel)."""

from __future__ import annotations

import math

import pytest
from exec_helpers import Collector, wait_for

from executive.node import ExecutiveNode, ExecutiveSettings
from runtime.bus import Hub, InProcBus, Qos, Role
from runtime.clock import ManualClock, to_timestamp
from runtime.msgs import drive, mission, planning, slam

DT = 0.05


def header(t, frame="map"):
    from runtime.msgs import common

    h = common.Header(frame_id=frame)
    to_timestamp(t, h.stamp)
    return h


class NavRig:
    def __init__(self, tmp_path, planner=True, **settings):
        self.hub = Hub()
        self.clock = ManualClock(10.0)
        s = ExecutiveSettings(state_dir=tmp_path, persist=False, health_period=5.0, control_period=DT, **settings)
        self.node = ExecutiveNode(InProcBus("executive", self.hub), s, clock=self.clock)
        self.vslam = InProcBus("vslam", self.hub)
        self.bridge = InProcBus("motor_bridge", self.hub)
        self.tool = InProcBus("gateway", self.hub, Role.TOOL)
        self.pub_pose = self.vslam.publisher("robot/vslam/pose", slam.VslamPose)
        self.pub_track = self.vslam.publisher("robot/vslam/tracking", slam.TrackingState)
        self.pub_odom = self.bridge.publisher("robot/drive/odom", drive.Odometry)
        self.pub_estop = self.tool.publisher("robot/safety/estop", drive.EStop)
        self.cmds = Collector()
        self.bridge.subscribe("robot/drive/cmd_vel", drive.VelocityCommand, self.cmds, qos=Qos.RELIABLE)
        self.requests: list[planning.PlanRequest] = []
        if planner:
            self.planner = InProcBus("planner", self.hub)
            self.planner.queryable("robot/planner/plan", planning.PlanRequest, planning.PlanReply, self.plan)
        self.pose = (0.0, 0.0, 0.0)
        self.node.start()

    def plan(self, req: planning.PlanRequest) -> planning.PlanReply:
        self.requests.append(req)
        x0, y0, th0 = req.start.x, req.start.y, req.start.theta
        d = math.atan2(req.goal.y - y0, req.goal.x - x0)
        rep = planning.PlanReply(id=req.id, error=planning.PLAN_OK)
        for x, y, th, m, turn in ((x0, y0, th0, planning.MOTION_START, 0.0),
                                  (x0, y0, d, planning.MOTION_TURN, math.remainder(d - th0, 2 * math.pi)),
                                  (req.goal.x, req.goal.y, d, planning.MOTION_FORWARD, 0.0)):
            s = rep.path.states.add(motion=m, turn=turn, predicted_map_points=200)
            s.pose.x, s.pose.y, s.pose.theta = x, y, th
        rep.path.reaches_goal = True
        return rep

    def submit(self, mid, x, y, **kw):
        return self.tool.query("robot/mission/command", mission.MissionCommand(
            id=mid, action=mission.COMMAND_SUBMIT, goal=dict(x=x, y=y), **kw), mission.MissionCommandReply)

    def state(self, mid):
        return self.tool.query("robot/mission/state", mission.MissionStateRequest(id=mid),
                               mission.MissionStateReply).mission

    def sense(self):
        """Odometry (here = map) and VSLAM for the current pose at the current time, processed by the node."""
        t = self.clock.now()
        x, y, th = self.pose
        o = drive.Odometry(header=header(t, "odom"))
        o.pose_odom_base.x, o.pose_odom_base.y, o.pose_odom_base.theta = x, y, th
        self.pub_odom.put(o)
        p = slam.VslamPose(header=header(t), state=slam.TRACKING_STATE_OK)
        p.pose2d_map_base.x, p.pose2d_map_base.y, p.pose2d_map_base.theta = x, y, th
        self.pub_pose.put(p)
        self.pub_track.put(slam.TrackingState(header=header(t), state=slam.TRACKING_STATE_OK,
                                              associated_map_points=300))
        wait_for(lambda: self.node.tracking_info is not None and abs(self.node.tracking_info.stamp - t) < 1e-6
                 and (e := self.node.estimator.estimate()) is not None and abs(e.stamp - t) < 1e-6,
                 what="the node to take the inputs")

    def tick(self):
        """One control period: sense, move the clock, wait for the command, drive the robot with it."""
        self.sense()
        n = len(self.cmds.all())
        self.clock.advance(DT)
        c = wait_for(lambda: len(self.cmds.all()) > n and self.cmds.all()[n], what="a command")
        x, y, th = self.pose
        self.pose = (x + c.linear * math.cos(th) * DT, y + c.linear * math.sin(th) * DT,
                     math.remainder(th + c.angular * DT, 2 * math.pi))
        return c

    def run_until(self, mid, done, ticks=400):
        for _ in range(ticks):
            self.tick()
            m = self.state(mid)
            if done(m):
                return m
        raise AssertionError(f"mission {mid} still {m}")

    def close(self):
        for b in (self.vslam, self.bridge, self.tool, getattr(self, "planner", None)):
            if b is not None:
                b.close()
        self.node.stop()


@pytest.fixture
def rig(tmp_path):
    r = NavRig(tmp_path, plan_iterations=500, seed=7)
    yield r
    r.close()


def finished(m):
    return m.state in (mission.GOAL_SUCCEEDED, mission.GOAL_FAILED, mission.GOAL_CANCELED)


def test_a_goal_is_planned_driven_and_reached(rig):
    assert rig.submit("g1", 1.0, 0.5).accepted
    m = rig.run_until("g1", finished)
    assert m.state == mission.GOAL_SUCCEEDED and m.cause == mission.CAUSE_REACHED, m
    assert math.hypot(rig.pose[0] - 1.0, rig.pose[1] - 0.5) < 0.15
    req = rig.requests[0]
    assert req.constraint.min_map_points == 60 and req.allow_partial and req.iteration_budget == 500
    assert req.tolerance_xy == pytest.approx(0.15) and req.tolerance_theta == pytest.approx(math.pi)
    assert req.id == "g1/1" and req.start.x == pytest.approx(0.0)
    assert m.travelled == pytest.approx(math.hypot(1.0, 0.5), abs=0.1) and m.replans == 0
    cmds = rig.cmds.all()
    assert max(c.linear for c in cmds) <= 0.3 + 1e-9 and all(abs(c.angular) <= 1.0 + 1e-9 for c in cmds)
    assert cmds[-1].linear == 0.0 and cmds[-1].angular == 0.0 and cmds[-1].source == "executive"


def test_naive_mission_plans_without_the_constraint(rig):
    rig.submit("n", 0.5, 0.0, constraint=dict(min_map_points=0))
    rig.run_until("n", lambda m: bool(rig.requests))
    assert rig.requests[0].constraint.min_map_points == 0


def test_estop_stops_and_fails_the_active_mission(rig):
    rig.submit("g1", 2.0, 0.0)
    rig.run_until("g1", lambda m: m.phase == "following" and rig.cmds.last().linear > 0.1)
    n = len(rig.cmds.all())
    rig.pub_estop.put(drive.EStop(engaged=True, source="test"))
    m = wait_for(lambda: (m := rig.state("g1")) and finished(m) and m, what="the mission to end")
    assert m.state == mission.GOAL_FAILED and m.cause == mission.CAUSE_ESTOP
    c = wait_for(lambda: len(rig.cmds.all()) > n and rig.cmds.all()[n], what="a stop")
    assert c.linear == 0 and c.angular == 0


def test_cancel_of_the_active_mission_stops_the_robot_and_the_next_one_starts(rig):
    rig.submit("g1", 2.0, 0.0)
    rig.submit("g2", 0.0, 0.0)
    rig.run_until("g1", lambda m: m.phase == "following" and rig.cmds.last().linear > 0.1)
    rep = rig.tool.query("robot/mission/command", mission.MissionCommand(id="g1", action=mission.COMMAND_CANCEL),
                         mission.MissionCommandReply)
    assert rep.accepted and rep.state == mission.GOAL_CANCELED
    assert wait_for(lambda: (c := rig.cmds.last()) and c.linear == 0.0, what="a stop")
    m = rig.run_until("g2", finished)
    assert m.state == mission.GOAL_SUCCEEDED  # it drove back to (0, 0) from where g1 was canceled


def test_no_planner_fails_the_mission_with_a_clear_reason(tmp_path):
    r = NavRig(tmp_path, planner=False, plan_timeout=0.5)
    try:
        r.submit("g", 1.0, 0.0)
        m = r.run_until("g", finished)
        assert m.state == mission.GOAL_FAILED and m.cause == mission.CAUSE_PLAN_FAILED
        assert "robot/planner/plan" in m.reason
    finally:
        r.close()


def test_the_round_probes_settings_reach_the_navigator(tmp_path):
    r = NavRig(tmp_path, route_viewpoint=2.0, watched_advance=0.75, goal_refine=0.0, features_lead=2)
    try:
        cfg = r.node._nav_config()
        assert (cfg.route_viewpoint, cfg.watched_advance, cfg.goal_refine, cfg.features_lead) == (2.0, 0.75, 0.0, 2)
    finally:
        r.close()
    with pytest.raises(ValueError, match="watched_advance"):
        ExecutiveSettings(state_dir=tmp_path, watched_advance=-1.0)
