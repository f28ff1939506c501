"""Messages (robot.mission.v1) <-> the executive's core types."""

from __future__ import annotations

import math

from executive.follow import Motion, Waypoint
from executive.gridview import GridState
from executive.missions import Cause, CommandError, Mission, MissionKind, MissionQueue, MissionSpec
from executive.navigator import Frontier, PlanAsk, PlanResult, PlanStatus, Route, Tracking, TrackingInfo
from executive.pose import Pose2
from runtime import codec
from runtime.clock import from_timestamp, to_timestamp
from runtime.goals import STATE_TO_PB
from runtime.msgs import drive, planning, slam
from runtime.msgs import map as map_pb
from runtime.msgs import mission as pb

KIND_FROM_PB = {pb.MISSION_KIND_UNSPECIFIED: MissionKind.GOAL, pb.MISSION_GOAL: MissionKind.GOAL,
                pb.MISSION_EXPLORE: MissionKind.EXPLORE, pb.MISSION_FETCH: MissionKind.FETCH}
KIND_TO_PB = {MissionKind.GOAL: pb.MISSION_GOAL, MissionKind.EXPLORE: pb.MISSION_EXPLORE,
              MissionKind.FETCH: pb.MISSION_FETCH}
CAUSE_TO_PB = {
    Cause.NONE: pb.MISSION_CAUSE_UNSPECIFIED, Cause.REACHED: pb.CAUSE_REACHED, Cause.CANCELED: pb.CAUSE_CANCELED,
    Cause.ESTOP: pb.CAUSE_ESTOP, Cause.RESTARTED: pb.CAUSE_RESTARTED, Cause.TRACKING_LOST: pb.CAUSE_TRACKING_LOST,
    Cause.NO_PROGRESS: pb.CAUSE_NO_PROGRESS, Cause.TIME_LIMIT: pb.CAUSE_TIME_LIMIT,
    Cause.PLAN_FAILED: pb.CAUSE_PLAN_FAILED, Cause.BLOCKED: pb.CAUSE_BLOCKED, Cause.NO_POSE: pb.CAUSE_NO_POSE,
    Cause.INTERNAL: pb.CAUSE_INTERNAL,
}
ERROR_TO_PB = {
    CommandError.INVALID: pb.COMMAND_INVALID, CommandError.UNKNOWN_ID: pb.COMMAND_UNKNOWN_ID,
    CommandError.DUPLICATE_ID: pb.COMMAND_DUPLICATE_ID, CommandError.BUSY: pb.COMMAND_BUSY,
    CommandError.ESTOP_ENGAGED: pb.COMMAND_ESTOP_ENGAGED, CommandError.FINISHED: pb.COMMAND_FINISHED,
    CommandError.UNSUPPORTED: pb.COMMAND_UNSUPPORTED,
}


def spec_from_command(cmd: pb.MissionCommand) -> MissionSpec:
    """A submit's spec. No `constraint` field: the executive's default lambda; constraint with
    min_map_points 0: feature constraint off."""
    return MissionSpec(
        kind=KIND_FROM_PB.get(cmd.kind, MissionKind.GOAL), x=cmd.goal.x, y=cmd.goal.y, theta=cmd.goal.theta,
        has_theta=cmd.has_goal_theta, tolerance_xy=cmd.tolerance_xy, tolerance_theta=cmd.tolerance_theta,
        min_map_points=int(cmd.constraint.min_map_points) if cmd.HasField("constraint") else None,
        object_ids=tuple(cmd.object_ids), time_limit=cmd.time_limit,
    )


def record(m: Mission, queue: MissionQueue, default_min_map_points: int, default_time_limit: float) -> pb.MissionRecord:
    s = m.spec
    r = pb.MissionRecord(
        id=m.id, kind=KIND_TO_PB[s.kind], state=STATE_TO_PB[m.state], reason=m.reason, replans=m.replans,
        proximity_explorations=m.proximity_explorations, travelled=m.travelled, has_goal_theta=s.has_theta,
        tolerance_xy=s.tolerance_xy, tolerance_theta=s.tolerance_theta, object_ids=list(s.object_ids),
        cause=CAUSE_TO_PB[m.cause], sequence=m.sequence, queue_position=queue.queue_position(m),
        frames_lost=m.frames_lost, phase=m.phase, time_limit=s.time_limit or default_time_limit,
    )
    r.goal.x, r.goal.y, r.goal.theta = s.x, s.y, s.theta
    r.constraint.min_map_points = default_min_map_points if s.min_map_points is None else s.min_map_points
    to_timestamp(m.created, r.created)
    to_timestamp(m.updated, r.updated)
    if m.started is not None:
        to_timestamp(m.started, r.started)
    if m.finished is not None:
        to_timestamp(m.finished, r.finished)
    return r


# ---- navigation inputs and the planner ------------------------------------------------------------------

_TRACKING = {slam.TRACKING_STATE_OK: Tracking.OK, slam.TRACKING_STATE_LOST: Tracking.LOST,
             slam.TRACKING_STATE_RELOCALIZED: Tracking.RELOCALIZED,
             slam.TRACKING_STATE_NOT_INITIALIZED: Tracking.NOT_INITIALIZED,
             slam.TRACKING_STATE_UNSPECIFIED: Tracking.NOT_INITIALIZED}
_MOTION_FROM_PB = {planning.MOTION_START: Motion.START, planning.MOTION_TURN: Motion.TURN,
                   planning.MOTION_FORWARD: Motion.FORWARD, planning.MOTION_BACKWARD: Motion.BACKWARD,
                   planning.MOTION_UNSPECIFIED: Motion.START}
_MOTION_TO_PB = {v: k for k, v in _MOTION_FROM_PB.items() if k != planning.MOTION_UNSPECIFIED}
_PLAN_STATUS = {planning.PLAN_OK: PlanStatus.OK, planning.PLAN_PARTIAL: PlanStatus.PARTIAL,
                planning.PLAN_NO_VALID_PATH: PlanStatus.NO_VALID_PATH,
                planning.PLAN_START_LOW_FEATURES: PlanStatus.START_LOW_FEATURES,
                planning.PLAN_START_OCCUPIED: PlanStatus.START_OCCUPIED,
                planning.PLAN_GOAL_OCCUPIED: PlanStatus.GOAL_OCCUPIED, planning.PLAN_NO_MAP: PlanStatus.NO_MAP}


def tracking_state(code: int) -> Tracking:
    return _TRACKING.get(code, Tracking.NOT_INITIALIZED)


def vslam_pose(m: slam.VslamPose) -> tuple[float, Pose2, bool]:
    """(frame time, base_link in map, trusted)."""
    p = m.pose2d_map_base
    return from_timestamp(m.header.stamp), (p.x, p.y, p.theta), tracking_state(m.state).tracked


def tracking(m: slam.TrackingState) -> TrackingInfo:
    return TrackingInfo(tracking_state(m.state), int(m.associated_map_points), from_timestamp(m.header.stamp),
                        int(m.features))


def odometry(m: drive.Odometry) -> tuple[float, Pose2]:
    p = m.pose_odom_base
    return from_timestamp(m.header.stamp), (p.x, p.y, p.theta)


def frontiers(m: map_pb.FrontierClusters) -> list[Frontier]:
    out = []
    for c in m.clusters:
        target = (c.target.x, c.target.y) if c.HasField("target") else (c.centroid.x, c.centroid.y)
        out.append(Frontier((c.centroid.x, c.centroid.y), target, int(c.size_cells)))
    return out


def apply_grid(state: GridState, m: map_pb.OccupancyGrid) -> None:
    """Apply a grid message to `state` (GridGap on a version gap; ValueError/DecodeError on bad arrays)."""
    layers = {ly.name: codec.from_ndarray(ly.data) for ly in m.layers if ly.name == GridState.LAYER}
    patches = [(p.layer, p.row, p.col, codec.from_ndarray(p.data)) for p in m.patches if p.layer == GridState.LAYER]
    v = m.version
    state.apply(v.map_id, v.version, v.full_snapshot, v.base_version, m.resolution, m.width, m.height,
                (m.origin.x, m.origin.y), layers, patches)


def waypoints(path: planning.Path) -> list[Waypoint]:
    return [Waypoint(s.pose.x, s.pose.y, s.pose.theta, _MOTION_FROM_PB.get(s.motion, Motion.START), s.turn,
                     s.predicted_map_points) for s in path.states]


def path_msg(wps: list[Waypoint], header) -> planning.Path:
    out = planning.Path(header=header)
    for w in wps:
        s = out.states.add(motion=_MOTION_TO_PB[w.motion], turn=w.turn, predicted_map_points=w.map_points)
        s.pose.x, s.pose.y, s.pose.theta = w.x, w.y, w.theta
    return out


def plan_request(ask: PlanAsk, header, mission_id: str, planner: str, time_budget: float, iterations: int,
                 seed: int, min_grid_version: int) -> planning.PlanRequest:
    g = ask.goal
    req = planning.PlanRequest(header=header, id=f"{mission_id}/{ask.number}", tolerance_xy=g.tolerance_xy,
                               tolerance_theta=g.tolerance_theta if g.has_theta else math.pi, planner=planner,
                               time_budget=time_budget, iteration_budget=iterations, seed=seed,
                               allow_partial=True, min_grid_version=min_grid_version,
                               prefer_optimistic_route=ask.optimistic)
    for x, y in ask.route_places:
        req.route_places.add(x=x, y=y)
    req.start.x, req.start.y, req.start.theta = ask.start
    req.goal.x, req.goal.y, req.goal.theta = g.x, g.y, g.theta if g.has_theta else 0.0
    req.constraint.min_map_points = g.min_map_points
    return req


def route(r: planning.OptimisticRoute) -> Route:
    return Route(r.distance_to_goal, (r.entry.x, r.entry.y) if r.HasField("entry") else None)


def plan_result(rep: planning.PlanReply) -> PlanResult:
    status = _PLAN_STATUS.get(rep.error, PlanStatus.FAILED)
    name = planning.PlanError.Name(rep.error) if rep.error in planning.PlanError.values() else str(rep.error)
    return PlanResult(status, waypoints(rep.path) if status in (PlanStatus.OK, PlanStatus.PARTIAL) else [],
                      rep.path.reaches_goal, f"{name}: {rep.message}" if rep.message else name,
                      route(rep.route_from_start) if rep.HasField("route_from_start") else None,
                      route(rep.route_from_end) if rep.HasField("route_from_end") else None,
                      tuple(rep.route_place_distances))
