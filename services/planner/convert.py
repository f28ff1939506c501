"""robot.planning.v1 / robot.map.v1 / robot.slam.v1 messages <-> the planner's core types."""

from __future__ import annotations

import math

import numpy as np

from mam import convert as mam_convert
from planner.mapstate import LAYERS, GridStore, MapPointStore
from planner.motion import Motion, PathState
from planner.rrtstar import PlanCode, PlanQuery, PlanResult
from runtime import codec
from runtime.msgs import planning

DEFAULT_TOL_XY = 0.15
DEFAULT_TOL_THETA = 0.5

_MOTION = {Motion.START: planning.MOTION_START, Motion.TURN: planning.MOTION_TURN,
           Motion.FORWARD: planning.MOTION_FORWARD, Motion.BACKWARD: planning.MOTION_BACKWARD}


def apply_grid(store: GridStore, m, now: float = 0.0) -> None:
    """Apply a robot.map.v1.OccupancyGrid (VersionGap on a gap; ValueError on bad arrays)."""
    layers = {ly.name: codec.from_ndarray(ly.data) for ly in m.layers if ly.name in LAYERS}
    patches = [(p.layer, int(p.row), int(p.col), codec.from_ndarray(p.data)) for p in m.patches if p.layer in LAYERS]
    v = m.version
    store.apply(v.map_id, int(v.version), bool(v.full_snapshot), int(v.base_version), float(m.resolution),
                int(m.width), int(m.height), (m.origin.x, m.origin.y), layers, patches, now, m.source_map_id)


def apply_map_points(store: MapPointStore, m) -> None:
    """Apply a robot.slam.v1.MapPoints (VersionGap on a gap; ValueError on bad arrays)."""
    v = m.version
    store.apply(v.map_id, int(v.version), bool(v.full_snapshot), int(v.base_version), mam_convert.from_msg(m),
                list(v.removed_ids))


def plan_query(req, time_budget_default: float) -> PlanQuery:
    tol_xy = req.tolerance_xy if req.tolerance_xy > 0 else DEFAULT_TOL_XY
    tol_th = req.tolerance_theta if req.tolerance_theta > 0 else DEFAULT_TOL_THETA
    tb = req.time_budget if req.time_budget > 0 else (0.0 if req.iteration_budget > 0 else time_budget_default)
    return PlanQuery((req.start.x, req.start.y, req.start.theta), (req.goal.x, req.goal.y, req.goal.theta),
                     tol_xy, tol_th, tb, int(req.iteration_budget), int(req.seed), bool(req.allow_partial),
                     bool(req.prefer_optimistic_route), tuple((p.x, p.y) for p in req.route_places))


def request_lambda(req) -> int | None:
    """lambda from the request: None (the default) when the constraint is not set."""
    return int(req.constraint.min_map_points) if req.HasField("constraint") else None


def path_msg(states: list[PathState], out, *, lam: int = 0, step: float = 0.0, angle_step: float = 0.0,
             goal=None, reaches: bool = False, clearance=None, cost=None):
    for i, s in enumerate(states):
        ps = out.states.add(motion=_MOTION[s.motion], turn=s.turn, predicted_map_points=int(s.mam),
                            segment_min_map_points=int(s.segment_min_mam))
        ps.pose.x, ps.pose.y, ps.pose.theta = s.x, s.y, s.theta
        if clearance is not None:
            ps.clearance = float(clearance[i])
        if cost is not None:
            ps.cost = int(cost[i])
    out.length = float(sum(math.hypot(b.x - a.x, b.y - a.y) for a, b in zip(states, states[1:], strict=False)))
    out.rotation = float(sum(abs(s.turn) for s in states))
    out.reaches_goal = reaches
    if goal is not None and states:
        out.distance_to_goal = math.hypot(states[-1].x - goal[0], states[-1].y - goal[1])
    out.min_map_points = int(lam)
    out.check_step = step
    out.check_angle_step = angle_step
    return out


def plan_reply(rep, res: PlanResult, goal) -> None:
    rep.error = int(res.code)
    rep.message = res.message
    rep.planning_time = res.planning_time
    rep.iterations = res.iterations
    rep.first_solution_time = res.first_solution_time
    path_msg(res.states, rep.path, lam=res.min_map_points, step=res.check_step, angle_step=res.check_angle_step,
             goal=goal, reaches=res.reaches_goal)
    optimistic_route(res.route_start, rep.route_from_start)
    optimistic_route(res.route_end, rep.route_from_end)
    rep.route_place_distances.extend(float(d) for d in res.route_places)


def optimistic_route(info, out) -> None:
    """planner.optroute.RouteInfo -> robot.planning.v1.OptimisticRoute (left unset for None)."""
    if info is None:
        return
    out.distance_to_goal = float(info.distance)
    if info.entry is not None:
        out.entry.x, out.entry.y = info.entry


def error_code(code: PlanCode) -> int:
    return int(code)


def matrix(nd) -> np.ndarray:
    a = codec.from_ndarray(nd)
    return np.asarray(a, dtype=np.float64)
