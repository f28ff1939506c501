"""Messages (robot.mission.v1, robot.slam.v1, robot.system.v1, robot.drive.v1) <-> the gateway's core types."""

from __future__ import annotations

from datetime import UTC, datetime

from gateway.core import EStopState, GoalRecord, GoalState, Refusal
from runtime.goals import STATE_FROM_PB
from runtime.msgs import drive, mission, slam, system

REFUSAL_FROM_PB = {mission.COMMAND_INVALID: Refusal.INVALID, mission.COMMAND_UNKNOWN_ID: Refusal.UNKNOWN_ID,
                   mission.COMMAND_DUPLICATE_ID: Refusal.DUPLICATE_ID, mission.COMMAND_BUSY: Refusal.BUSY,
                   mission.COMMAND_ESTOP_ENGAGED: Refusal.ESTOP_ENGAGED, mission.COMMAND_FINISHED: Refusal.FINISHED,
                   mission.COMMAND_UNSUPPORTED: Refusal.UNSUPPORTED}
TRACKING_NAMES = {slam.TRACKING_STATE_OK: "ok", slam.TRACKING_STATE_LOST: "lost",
                  slam.TRACKING_STATE_RELOCALIZED: "relocalized",
                  slam.TRACKING_STATE_NOT_INITIALIZED: "not_initialized",
                  slam.TRACKING_STATE_UNSPECIFIED: "not_initialized"}


def refusal(code: int) -> Refusal:
    return REFUSAL_FROM_PB.get(code, Refusal.INVALID)


def cause_name(code: int) -> str:
    """CAUSE_REACHED -> "reached"; unset -> ""."""
    if code == mission.MISSION_CAUSE_UNSPECIFIED:
        return ""
    try:
        return mission.MissionCause.Name(code).removeprefix("CAUSE_").lower()
    except ValueError:
        return str(code)


def mirrored(r: mission.MissionRecord) -> dict:
    """The fields of a MissionRecord the gateway mirrors (core.MIRRORED)."""
    return {"state": STATE_FROM_PB.get(r.state, GoalState.QUEUED), "reason": r.reason, "cause": cause_name(r.cause),
            "sequence": int(r.sequence), "queue_position": int(r.queue_position), "phase": r.phase,
            "replans": int(r.replans), "travelled": round(float(r.travelled), 3)}


def goal_from_record(r: mission.MissionRecord, now: float) -> GoalRecord:
    """A goal first seen in the executive's queue (sent by another tool)."""
    g = GoalRecord(id=r.id, x=r.goal.x, y=r.goal.y, theta=r.goal.theta if r.has_goal_theta else None,
                   tolerance_xy=r.tolerance_xy or 0.15, tolerance_theta=r.tolerance_theta or 0.5,
                   min_map_points=int(r.constraint.min_map_points), created=now, updated=now, handed_over=True,
                   origin="executive")
    for k, v in mirrored(r).items():
        setattr(g, k, v)
    return g


def submit_command(g: GoalRecord) -> mission.MissionCommand:
    cmd = mission.MissionCommand(id=g.id, action=mission.COMMAND_SUBMIT, kind=mission.MISSION_GOAL,
                                 has_goal_theta=g.theta is not None, tolerance_xy=g.tolerance_xy,
                                 tolerance_theta=g.tolerance_theta)
    cmd.goal.x, cmd.goal.y, cmd.goal.theta = g.x, g.y, g.theta or 0.0
    if g.min_map_points is not None:  # absent: the executive's default lambda
        cmd.constraint.min_map_points = g.min_map_points
    return cmd


def cancel_command(goal_id: str) -> mission.MissionCommand:
    return mission.MissionCommand(id=goal_id, action=mission.COMMAND_CANCEL)


def estop_msg(e: EStopState, header) -> drive.EStop:
    return drive.EStop(header=header, engaged=e.engaged, source=e.source or "gateway", reason=e.reason)


def health_state(code: int) -> str:
    try:
        return system.ServiceState.Name(code).removeprefix("SERVICE_").lower()
    except ValueError:
        return "unknown"


def iso(t: float) -> str | None:
    """Wall-clock seconds -> ISO 8601 UTC with milliseconds; 0 -> None."""
    if not t:
        return None
    return datetime.fromtimestamp(t, UTC).isoformat(timespec="milliseconds").replace("+00:00", "Z")


def goal_view(g: GoalRecord) -> dict:
    """A goal as the REST API shows it (models.Goal)."""
    d = g.as_dict()
    d["created"], d["updated"] = iso(g.created) or "", iso(g.updated) or ""
    return d


def estop_view(e: EStopState) -> dict:
    return {"engaged": e.engaged, "source": e.source, "reason": e.reason, "since": iso(e.since)}
