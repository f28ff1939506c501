"""The planner node: maps from versioned snapshots and deltas (a gap asks for a snapshot), plan, route and
TSP queries, bad input as typed errors; on the in-process bus, and once as a process over real Zenoh."""

from __future__ import annotations

import math

import numpy as np
import pytest
from planner_helpers import world

import mam.convert
from planner.node import PlannerNode, PlannerSettings
from runtime import codec
from runtime.bus import Hub, InProcBus
from runtime.clock import ManualClock
from runtime.msgs import common, planning, slam
from runtime.msgs import map as map_pb
from support.wait import wait_for

LAM = 8
#: the room's map points: denser than planner_helpers' 600, since the node runs the MAM's calibrated default,
#: which counts about half of what the paper's code's model counts on this synthetic room
N_POINTS = 1500


def grid_msg(grid, version=1, map_id="m1", full=True):
    """A grid as the mapper sends it: its own id ("vslam-..."), built in VSLAM map `map_id`."""
    m = map_pb.OccupancyGrid(resolution=grid.resolution, width=grid.shape[1], height=grid.shape[0])
    m.origin.x, m.origin.y = grid.origin
    m.version.map_id, m.version.version, m.version.full_snapshot = f"vslam-grid-of-{map_id}", version, full
    m.source_map_id = map_id
    m.version.base_version = 0 if full else version - 1
    if full:
        ly = m.layers.add(name="occupancy")
        codec.to_ndarray(grid.occupancy, ly.data)
    return m


def points_msg(points, version=1, map_id="m1"):
    m = mam.convert.to_msg(points)
    m.version.map_id, m.version.version, m.version.full_snapshot = map_id, version, True
    return m




class Rig:
    def __init__(self, **settings):
        self.hub = Hub()
        s = PlannerSettings(health_period=5.0, min_map_points=LAM, **settings)
        self.node = PlannerNode(InProcBus("planner", self.hub), s, clock=ManualClock(5.0))
        self.mapper = InProcBus("mapper", self.hub)
        self.vslam = InProcBus("vslam", self.hub)
        self.exec = InProcBus("executive", self.hub)
        self.grid_pub = self.mapper.publisher("robot/map/grid", map_pb.OccupancyGrid)
        self.pts_pub = self.vslam.publisher("robot/vslam/map_points", slam.MapPoints)
        self.snapshots = 0
        grid, pts, _ = world(N_POINTS)
        self.grid, self.pts = grid, pts
        self.mapper.queryable("robot/map/grid/snapshot", common.SnapshotRequest, map_pb.OccupancyGrid, self._snap)
        self.node.start()

    def _snap(self, req):
        self.snapshots += 1
        return grid_msg(self.grid, version=7, map_id="m1")

    def feed(self, map_id_points="m1"):
        self.grid_pub.put(grid_msg(self.grid))
        self.pts_pub.put(points_msg(self.pts, map_id=map_id_points))
        wait_for(lambda: self.node.points.received and not self.node.grid.empty)

    def plan(self, **kw) -> planning.PlanReply:
        req = planning.PlanRequest(id="p", tolerance_xy=0.15, tolerance_theta=math.pi, allow_partial=True,
                                   iteration_budget=kw.pop("iterations", 600), seed=1)
        req.start.x, req.start.y, req.start.theta = kw.pop("start", (1.0, 0.8, 0.0))
        req.goal.x, req.goal.y, req.goal.theta = kw.pop("goal", (4.0, 0.8, 0.0))
        for k, v in kw.items():
            setattr(req, k, v)
        return self.exec.query("robot/planner/plan", req, planning.PlanReply, timeout=60.0)

    def close(self):
        for b in (self.exec, self.vslam, self.mapper):
            b.close()
        self.node.stop()


@pytest.fixture
def rig():
    r = Rig()
    yield r
    r.close()


def test_plan_route_and_tsp_over_the_bus(rig):
    assert rig.plan().error == planning.PLAN_NO_MAP
    rig.feed()
    rep = rig.plan(iterations=1500)
    assert rep.error in (planning.PLAN_OK, planning.PLAN_PARTIAL), rep.message
    assert rep.path.min_map_points == LAM and rep.map_id == "vslam-grid-of-m1" and rep.grid_version == 1
    st = rep.path.states
    assert st[0].motion == planning.MOTION_START
    assert all(s.predicted_map_points >= LAM and s.segment_min_map_points >= LAM for s in st)
    assert {s.motion for s in st[1:]} <= {planning.MOTION_TURN, planning.MOTION_FORWARD, planning.MOTION_BACKWARD}
    naive = rig.plan(planner="rrtstar")
    assert naive.error == planning.PLAN_OK and naive.path.min_map_points == 0

    rreq = planning.RouteRequest(id="r", target=planning.ROUTE_TARGET_POINT)
    rreq.start.x, rreq.start.y = 1.0, 0.8
    rreq.goal.x, rreq.goal.y = 4.0, 0.8
    route = rig.exec.query("robot/planner/route", rreq, planning.RouteReply, timeout=30.0)
    assert route.error == planning.PLAN_OK and route.path.length > 4.0

    treq = planning.TspRequest(id="t", solver="exact", use_grid=True, return_to_start=True)
    for x, y in ((1.0, 0.8), (4.0, 0.8), (1.0, 2.5), (4.0, 2.5)):
        treq.points.add(x=x, y=y)
    tsp = rig.exec.query("robot/planner/tsp", treq, planning.TspReply, timeout=30.0)
    assert tsp.error == planning.PLAN_OK and tsp.optimal and sorted(tsp.order) == [0, 1, 2, 3] and tsp.order[0] == 0


def test_bad_input_gets_typed_errors_and_the_node_goes_on(rig):
    rig.feed()
    assert rig.plan(goal=(math.nan, 1.0, 0.0)).error == planning.PLAN_INVALID_REQUEST
    assert rig.plan(goal=(50.0, 1.0, 0.0)).error == planning.PLAN_INVALID_REQUEST
    assert rig.plan(start=(2.45, 1.0, 0.0)).error == planning.PLAN_START_OCCUPIED
    assert rig.plan(goal=(2.45, 1.0, 0.0), allow_partial=False).error == planning.PLAN_GOAL_OCCUPIED
    # allowed partial paths, a goal in the wall is approached (approach_occupied_goal), every state clear of the wall
    rep = rig.plan(goal=(2.45, 1.0, 0.0))
    assert rep.error == planning.PLAN_PARTIAL and not rep.path.reaches_goal and rep.path.states[-1].pose.x < 2.45 - 0.2
    assert rig.plan(planner="nope").error == planning.PLAN_INVALID_REQUEST
    assert rig.plan(min_grid_version=5).error == planning.PLAN_NO_MAP
    t = planning.TspRequest(id="t")
    assert rig.exec.query("robot/planner/tsp", t, planning.TspReply).error == planning.PLAN_INVALID_REQUEST
    # map points of another map
    rig.pts_pub.put(points_msg(rig.pts, version=1, map_id="other"))
    wait_for(lambda: rig.node.points.map_id == "other")
    rep = rig.plan()
    assert rep.error == planning.PLAN_NO_MAP and "other" in rep.message
    assert rig.node.counters()["plans_invalid_request"] == 3


def test_a_version_gap_asks_for_a_snapshot(rig):
    rig.feed()
    delta = grid_msg(rig.grid, version=3, full=False)  # base 2, holding 1: a gap
    rig.grid_pub.put(delta)
    wait_for(lambda: rig.node.grid.version == 7)
    assert rig.snapshots == 1 and rig.node.counters()["grid_gaps"] == 1
    # a delta that follows applies its patch
    d = grid_msg(rig.grid, version=8, full=False)
    p = d.patches.add(layer="occupancy", row=2, col=2)
    codec.to_ndarray(np.full((2, 2), 2, np.uint8), p.data)
    rig.grid_pub.put(d)
    wait_for(lambda: rig.node.grid.version == 8)
    assert (rig.node.grid.grid().occupancy[2:4, 2:4] == 2).all()


@pytest.mark.integration
def test_planner_process_over_zenoh(stack):
    stack.start("planner", ["-m", "planner"], {"ROBOT_MIN_MAP_POINTS": str(LAM)})
    mapper = stack.bus("mapper")
    vslam = stack.bus("vslam")
    ex = stack.bus("executive")
    grid, pts, _ = world(N_POINTS)
    gp = mapper.publisher("robot/map/grid", map_pb.OccupancyGrid)
    pp = vslam.publisher("robot/vslam/map_points", slam.MapPoints)
    req = planning.PlanRequest(id="z", tolerance_xy=0.15, tolerance_theta=math.pi, allow_partial=True,
                               iteration_budget=800, seed=1)
    req.start.x, req.start.y = 1.0, 0.8
    req.goal.x, req.goal.y = 4.0, 0.8

    def ready():
        gp.put(grid_msg(grid))
        pp.put(points_msg(pts))
        rep = ex.query("robot/planner/plan", req, planning.PlanReply, timeout=60.0)
        return rep if rep.error != planning.PLAN_NO_MAP else None

    rep = wait_for(ready, timeout=60.0)
    assert rep.error in (planning.PLAN_OK, planning.PLAN_PARTIAL), rep.message
    assert all(s.predicted_map_points >= LAM for s in rep.path.states)
    bad = planning.PlanRequest(id="bad")
    bad.goal.x = math.inf
    assert ex.query("robot/planner/plan", bad, planning.PlanReply, timeout=30.0).error == planning.PLAN_INVALID_REQUEST

