"""Messages (robot.mission.v1) <-> the executive's core types."""

from __future__ import annotations

from executive.missions import Cause, CommandError, Mission, MissionKind, MissionQueue, MissionSpec, MissionState
from runtime.clock import to_timestamp
from runtime.msgs import mission as pb

STATE_TO_PB = {
    MissionState.QUEUED: pb.GOAL_QUEUED, MissionState.ACTIVE: pb.GOAL_ACTIVE,
    MissionState.SUCCEEDED: pb.GOAL_SUCCEEDED, MissionState.FAILED: pb.GOAL_FAILED,
    MissionState.CANCELED: pb.GOAL_CANCELED,
}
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
        object_ids=tuple(cmd.object_ids),
    )


def record(m: Mission, queue: MissionQueue, default_min_map_points: int) -> pb.MissionRecord:
    s = m.spec
    r = pb.MissionRecord(
        id=m.id, kind=KIND_TO_PB[s.kind], state=STATE_TO_PB[m.state], reason=m.reason, replans=m.replans,
        proximity_explorations=m.proximity_explorations, travelled=m.travelled, has_goal_theta=s.has_theta,
        tolerance_xy=s.tolerance_xy, tolerance_theta=s.tolerance_theta, object_ids=list(s.object_ids),
        cause=CAUSE_TO_PB[m.cause], sequence=m.sequence, queue_position=queue.queue_position(m),
        frames_lost=m.frames_lost, phase=m.phase,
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
