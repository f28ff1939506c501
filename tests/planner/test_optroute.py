"""The optimistic route (planner.optroute) and what PlannerCore.plan reports of it."""

from __future__ import annotations

import math

import numpy as np
from planner_helpers import LAMBDA, MAM, RADIUS, camera, with_unexplored, world

from planner.core import CoreConfig, PlannerCore
from planner.grid import CELL_FREE, CELL_OCCUPIED, CELL_UNEXPLORED, PlanningGrid
from planner.optroute import UNKNOWN_FACTOR, route_field
from planner.rrtstar import NoValidPath, PlanCode, PlanQuery

GOAL = (3.5, 0.6)  # beyond x = 2.55 (unexplored), behind the partial wall x 2.4..2.5, y 0..1.9


def _grid():
    g, pts, _ = world()
    return with_unexplored(g, 2.55), pts


def test_the_dead_end_below_a_goal_behind_a_wall_is_further_along_the_route_than_the_way_round():
    """In straight line the dead end against the wall is the nearest place to the goal; along the optimistic
    route (round the wall's end) it is further than a place by the wall's end, and the route from either enters
    the unexplored beyond the wall's end (y > 1.9)."""
    grid, _ = _grid()
    f = route_field(grid, RADIUS, GOAL)
    dead_end, way_round = (2.17, 0.6), (2.2, 2.4)
    assert math.dist(dead_end, GOAL) < math.dist(way_round, GOAL)
    a, b = f.info(*dead_end), f.info(*way_round)
    assert b.distance < a.distance - 1.0, (a, b)
    for i in (a, b):
        assert i.entry is not None and i.entry[1] > 1.9 and i.entry[0] >= 2.55, i
        assert i.entry_distance < i.distance


def test_route_distance_in_open_explored_space_is_about_the_straight_line():
    occ = np.full((40, 60), CELL_FREE, np.uint8)
    grid = PlanningGrid(occ, 0.05, (0.0, 0.0), map_id="open", version=1)
    f = route_field(grid, RADIUS, (2.5, 1.0))
    i = f.info(0.5, 1.0)
    assert abs(i.distance - 2.0) < 0.1 and i.entry is None, i
    occ[:, 40:] = CELL_UNEXPLORED  # x >= 2.0 unexplored: that part costs UNKNOWN_FACTOR times its length
    grid = PlanningGrid(occ, 0.05, (0.0, 0.0), map_id="open", version=2)
    i = route_field(grid, RADIUS, (2.5, 1.0)).info(0.5, 1.0)
    assert abs(i.distance - (1.5 + UNKNOWN_FACTOR * 0.5)) < 0.15 and i.entry is not None and 1.95 < i.entry[0] < 2.1, i


def test_a_wall_with_no_way_round_leaves_no_route():
    occ = np.full((40, 60), CELL_FREE, np.uint8)
    occ[:, 30] = CELL_OCCUPIED
    grid = PlanningGrid(occ, 0.05, (0.0, 0.0), map_id="closed", version=1)
    assert math.isinf(route_field(grid, RADIUS, (2.5, 1.0)).info(0.5, 1.0).distance)


def test_a_plan_short_of_the_goal_reports_the_optimistic_route_from_its_start_and_its_end():
    grid, pts = _grid()
    core = PlannerCore(CoreConfig(RADIUS, LAMBDA, mam=MAM), camera())
    back = (1.2, 0.6, 0.0)
    q = PlanQuery(back, (*GOAL, 0.0), time_budget=0.0, iteration_budget=300, seed=1, prefer_optimistic=True)
    r = core.plan(q, grid, pts, ("test", 1), lam=0)
    assert r.code == PlanCode.PARTIAL and r.route_start is not None and r.route_end is not None
    f = route_field(grid, RADIUS, GOAL)
    last = r.states[-1]
    assert r.route_start.distance == f.info(*back[:2]).distance
    assert r.route_end.distance == f.info(last.x, last.y).distance < r.route_start.distance
    quiet = PlannerCore(CoreConfig(RADIUS, LAMBDA, mam=MAM, report_route=False), camera())
    r = quiet.plan(q, grid, pts, ("test", 1), lam=0)
    assert r.route_start is None and r.route_end is None


def test_no_valid_path_carries_the_optimistic_route_from_the_start():
    grid, pts = _grid()
    core = PlannerCore(CoreConfig(RADIUS, LAMBDA, optimistic=False, mam=MAM), camera())
    dead_end = (2.17, 0.6, 0.0)
    try:
        core.plan(PlanQuery(dead_end, (*GOAL, 0.0), time_budget=0.0, iteration_budget=300, seed=1), grid, pts,
                  ("test", 1))
    except NoValidPath as e:
        assert e.route_start is not None and e.route_start.distance == route_field(grid, RADIUS, GOAL).info(
            *dead_end[:2]).distance
    else:
        raise AssertionError("expected NoValidPath from the dead end")


def test_the_routes_go_through_the_plan_reply_to_the_executive():
    from executive import convert as exec_convert
    from planner import convert
    from planner.motion import Motion, PathState
    from planner.optroute import RouteInfo
    from planner.rrtstar import PlanResult
    from runtime.msgs import planning

    states = [PathState(0.0, 0.0, 0.0, Motion.START), PathState(1.0, 0.0, 0.0, Motion.FORWARD)]
    res = PlanResult(PlanCode.PARTIAL, states, 1.0, 0.0, False, 2.0, 0.1, -1.0, 10, 60, 0.01, 0.02,
                     route_start=RouteInfo(9.5, (4.0, 2.0), 6.0), route_end=RouteInfo(8.5), route_places=(7.0,))
    rep = planning.PlanReply()
    convert.plan_reply(rep, res, (3.0, 0.0, 0.0))
    got = exec_convert.plan_result(planning.PlanReply.FromString(rep.SerializeToString()))
    assert got.route_start.distance == 9.5 and got.route_start.entry == (4.0, 2.0)
    assert got.route_end.distance == 8.5 and got.route_end.entry is None and got.route_places == (7.0,)
    assert exec_convert.plan_result(planning.PlanReply(error=planning.PLAN_OK)).route_start is None


def test_the_route_distances_of_the_asked_places_come_back_on_the_same_map():
    grid, pts = _grid()
    core = PlannerCore(CoreConfig(RADIUS, LAMBDA, mam=MAM), camera())
    places = ((2.17, 0.6), (2.2, 2.4))
    q = PlanQuery((1.2, 0.6, 0.0), (*GOAL, 0.0), time_budget=0.0, iteration_budget=300, seed=1,
                  prefer_optimistic=True, route_places=places)
    r = core.plan(q, grid, pts, ("test", 1), lam=0)
    f = route_field(grid, RADIUS, GOAL)
    assert r.route_places == tuple(f.distance(*p) for p in places) and r.route_places[1] < r.route_places[0]


def test_the_places_go_from_the_executive_into_the_plan_query():
    from executive import convert as exec_convert
    from executive.navigator import Goal, PlanAsk
    from planner import convert
    from runtime.msgs import planning

    ask = PlanAsk((0.0, 0.0, 0.0), Goal(3.0, 0.0), 1, route_places=((0.0, 0.0), (1.5, -0.5)))
    req = exec_convert.plan_request(ask, None, "m", "", 1.0, 0, 0, 0)
    q = convert.plan_query(planning.PlanRequest.FromString(req.SerializeToString()), 1.0)
    assert q.route_places == ((0.0, 0.0), (1.5, -0.5))


def test_route_radius_grows_the_walls_of_the_optimistic_route_alone():
    """A doorway 0.4 m wide in a wall: closed to the route with walls grown by the planner's radius (0.213 m), open
    with route_radius 0.15; the path itself keeps the full radius either way."""
    occ = np.full((60, 60), CELL_FREE, np.uint8)
    occ[30, :] = CELL_OCCUPIED  # a wall along y = 1.5 ...
    occ[30, 26:34] = CELL_FREE  # ... with a gap x 1.3 .. 1.7
    occ[31:, :] = CELL_UNEXPLORED  # beyond it nothing seen yet
    grid = PlanningGrid(occ, 0.05, (0.0, 0.0), map_id="door", version=1)
    goal, start = (1.5, 2.6, 0.0), (1.5, 0.5, math.pi / 2)
    q = PlanQuery(start, goal, time_budget=0.0, iteration_budget=300, seed=1, prefer_optimistic=True)
    routes = {}
    for rr in (None, 0.15):
        core = PlannerCore(CoreConfig(0.213, 0, route_radius=rr, mam=MAM), camera())
        try:
            r = core.plan(q, grid, None, ("test", 1), lam=0)
            routes[rr] = r.route_start.distance
            wall = np.argwhere(occ == CELL_OCCUPIED) * 0.05 + 0.025  # (y, x) of the occupied cells' centres
            assert all(np.hypot(wall[:, 1] - s.x, wall[:, 0] - s.y).min() >= 0.213 - 0.026 for s in r.states)
        except NoValidPath as e:
            routes[rr] = e.route_start.distance if e.route_start is not None else math.inf
    # through the gap: 1 m in explored space, 1.05 m beyond it at UNKNOWN_FACTOR; the walls grown by 0.213 close it
    assert abs(routes[0.15] - (1.0 + UNKNOWN_FACTOR * 1.05)) < 0.2 and math.isinf(routes[None]), routes
