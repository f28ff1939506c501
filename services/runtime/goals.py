"""A goal's (mission's) state: one enum for the executive, which owns the queue, and the gateway, which mirrors it.

The values are the REST names (mission.proto's GoalState without the GOAL_ prefix, lower case).
"""

from __future__ import annotations

from enum import StrEnum

from runtime.msgs import mission as pb


class GoalState(StrEnum):
    QUEUED = "queued"
    ACTIVE = "active"
    SUCCEEDED = "succeeded"
    FAILED = "failed"
    CANCELED = "canceled"

    @property
    def finished(self) -> bool:
        """Succeeded, failed or canceled: nothing will change it any more."""
        return self in (GoalState.SUCCEEDED, GoalState.FAILED, GoalState.CANCELED)


STATE_TO_PB = {GoalState.QUEUED: pb.GOAL_QUEUED, GoalState.ACTIVE: pb.GOAL_ACTIVE,
               GoalState.SUCCEEDED: pb.GOAL_SUCCEEDED, GoalState.FAILED: pb.GOAL_FAILED,
               GoalState.CANCELED: pb.GOAL_CANCELED}
STATE_FROM_PB = {v: k for k, v in STATE_TO_PB.items()}
