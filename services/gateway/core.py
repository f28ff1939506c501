"""The gateway's pure core: goal states, the executive's refusals as HTTP, workspace bounds, tokens.

Plain values only (no bus, no FastAPI, no environment): the node and the app build on these.
"""

from __future__ import annotations

import hmac
import math
import re
from dataclasses import asdict, dataclass, field
from enum import StrEnum

from runtime.goals import GoalState


class Refusal(StrEnum):
    """Why a command was not carried out: the executive's CommandError, plus the gateway's own."""

    INVALID = "invalid"
    UNSUPPORTED = "unsupported"
    UNKNOWN_ID = "unknown_id"
    DUPLICATE_ID = "duplicate_id"
    BUSY = "busy"
    ESTOP_ENGAGED = "estop_engaged"
    FINISHED = "finished"
    # the gateway's own
    EXECUTIVE_UNREACHABLE = "executive_unreachable"


#: HTTP status of each refusal (the executive's suggested mapping; BUSY as 429: retry later).
HTTP_STATUS: dict[Refusal, int] = {
    Refusal.INVALID: 422, Refusal.UNSUPPORTED: 422, Refusal.DUPLICATE_ID: 409, Refusal.BUSY: 429,
    Refusal.ESTOP_ENGAGED: 409, Refusal.UNKNOWN_ID: 404, Refusal.FINISHED: 409,
    Refusal.EXECUTIVE_UNREACHABLE: 503,
}


class Refused(Exception):
    """A command refused (by the executive or the gateway): `error`, words in `reason`."""

    def __init__(self, error: Refusal, reason: str, goal: GoalRecord | None = None):
        super().__init__(reason)
        self.error, self.reason, self.goal = error, reason, goal

    @property
    def http_status(self) -> int:
        return HTTP_STATUS[self.error]


@dataclass(frozen=True)
class Workspace:
    """Goals outside [x_min, x_max] x [y_min, y_max] (map frame, m) are refused before they reach the bus."""

    x_min: float = -50.0
    x_max: float = 50.0
    y_min: float = -50.0
    y_max: float = 50.0

    def problems(self, x: float, y: float) -> list[tuple[str, str]]:
        """(field, message) for each coordinate outside the bounds; empty when the goal is inside."""
        out = []
        for name, v, lo, hi in (("x", x, self.x_min, self.x_max), ("y", y, self.y_min, self.y_max)):
            if not (lo <= v <= hi):
                out.append((name, f"{name} = {v:g} m is outside the workspace [{lo:g}, {hi:g}] m (map frame)"))
        return out


#: Goal ids: what the executive accepts (1..128 printable ASCII characters, no spaces).
GOAL_ID_RE = re.compile(r"^[!-~]{1,128}$")


@dataclass
class GoalRecord:
    """One goal as the gateway keeps it (SQLite) and shows it (REST).

    `handed_over` is False while the goal waits for the executive (accepted while it was down); after
    that the executive owns it and the gateway only mirrors what the executive reports.
    Times are wall-clock seconds since the epoch at the gateway (`created`: accepted, `updated`: last
    change seen); robot-clock stamps of the executive are not mixed in.
    """

    id: str
    x: float
    y: float
    theta: float | None = None
    tolerance_xy: float = 0.15
    tolerance_theta: float = 0.5
    min_map_points: int | None = None  # None: the executive's default lambda
    state: GoalState = GoalState.QUEUED
    reason: str = ""
    cause: str = ""
    created: float = 0.0
    updated: float = 0.0
    handed_over: bool = False
    origin: str = "api"  # "api": through the gateway; "executive": seen in the executive's queue
    sequence: int = 0
    queue_position: int = 0
    phase: str = ""
    replans: int = 0
    travelled: float = 0.0

    def same_goal(self, other: GoalRecord) -> bool:
        """True when `other` asks for the same thing (an idempotent retry of the same id)."""
        return (self.x, self.y, self.theta, self.tolerance_xy, self.tolerance_theta, self.min_map_points) == \
               (other.x, other.y, other.theta, other.tolerance_xy, other.tolerance_theta, other.min_map_points)

    def as_dict(self) -> dict:
        d = asdict(self)
        d["state"] = self.state.value
        return d


#: The parts of a goal the executive's mirror reports (MissionRecord fields, converted).
MIRRORED = ("state", "reason", "cause", "sequence", "queue_position", "phase", "replans", "travelled")


def apply_mirror(goal: GoalRecord, seen: dict, now: float) -> bool:
    """Update `goal` from what the executive reports (`seen`: MIRRORED keys); True when anything changed."""
    changed = False
    for k in MIRRORED:
        if k in seen and getattr(goal, k) != seen[k]:
            setattr(goal, k, seen[k])
            changed = True
    if not goal.handed_over:
        goal.handed_over, changed = True, True
    if changed:
        goal.updated = now
    return changed


def token_matches(given: str | None, expected: str) -> bool:
    """Constant-time comparison of a presented bearer token with the configured one."""
    if not given or not expected:
        return False
    return hmac.compare_digest(given.encode("utf-8", "surrogateescape"), expected.encode("utf-8"))


def bearer_token(header: str | None) -> str | None:
    """The token of an `Authorization: Bearer <token>` header, None when absent or of another scheme."""
    if not header:
        return None
    scheme, _, value = header.partition(" ")
    if scheme.lower() != "bearer" or not value.strip():
        return None
    return value.strip()


@dataclass
class EStopState:
    """The latched e-stop: what the gateway republishes (2 Hz) and persists."""

    engaged: bool = False
    source: str = ""
    reason: str = ""
    since: float = 0.0  # wall clock of the last change; 0: never changed


@dataclass
class ServiceHealth:
    service: str
    state: str
    reason: str = ""
    seen: float = 0.0  # monotonic time of the last health message
    counters: dict[str, int] = field(default_factory=dict)


def finite(*values: float) -> bool:
    return all(math.isfinite(v) for v in values)
