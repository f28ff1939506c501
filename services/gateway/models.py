"""The REST API's request and response bodies (pydantic): what OpenAPI at /docs shows.

Requests refuse unknown fields, wrong types and non-finite numbers with a 422 that names the field.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field

Finite = Annotated[float, Field(allow_inf_nan=False)]
StateName = Literal["queued", "active", "succeeded", "failed", "canceled"]


class Constraint(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True)
    min_map_points: int = Field(60, ge=0, le=100_000,
                                description="lambda: predicted associated map points every path state keeps; "
                                            "0 turns the feature constraint off")


class GoalRequest(BaseModel):
    """A goal pose in the `map` frame. A goal in unexplored space is valid (the planner explores towards it)."""

    # strict: "1.5" or true is not a number here (JSON integers are)
    model_config = ConfigDict(extra="forbid", strict=True, json_schema_extra={"examples": [{"x": 1.0, "y": 0.5}]})
    x: Finite = Field(description="[m], map frame", ge=-1e6, le=1e6)
    y: Finite = Field(description="[m], map frame", ge=-1e6, le=1e6)
    theta: Finite | None = Field(None, ge=-2 * math.pi, le=2 * math.pi,
                                 description="[rad]; omitted: any heading at the goal")
    tolerance_xy: Finite = Field(0.15, gt=0, le=5.0, description="[m]")
    tolerance_theta: Finite = Field(0.5, gt=0, le=math.pi, description="[rad], used only with theta")
    constraint: Constraint | None = Field(None, description="omitted: the executive's default lambda (60)")
    id: str | None = Field(None, pattern=r"^[!-~]{1,128}$",
                           description="client-chosen id (1..128 printable characters, no spaces) for safe "
                                       "retries: the same id and goal again is accepted once; omitted: a UUID")


class GoalAccepted(BaseModel):
    id: str
    state: StateName


class Goal(BaseModel):
    id: str
    state: StateName
    reason: str = Field(description="why it is in this state, in words")
    cause: str = Field(description="why it ended (reached, canceled, estop, restarted, ...); empty while running")
    created: str = Field(description="ISO 8601, when the gateway accepted it (or first saw it)")
    updated: str = Field(description="ISO 8601, the last change the gateway saw")
    x: float
    y: float
    theta: float | None
    tolerance_xy: float
    tolerance_theta: float
    min_map_points: int | None = Field(description="lambda asked for; null: the executive's default")
    handed_over: bool = Field(description="false while the goal waits for the executive (it was not reachable)")
    origin: Literal["api", "executive"] = Field(description="api: sent through the gateway; executive: "
                                                            "seen in the executive's queue (another tool)")
    sequence: int = Field(description="the executive's acceptance order (0 before the hand-over)")
    queue_position: int = Field(description="1 = next to run; 0 when not queued")
    phase: str
    replans: int
    travelled: float = Field(description="[m]")


class GoalList(BaseModel):
    goals: list[Goal]
    queue_revision: int = Field(description="the executive's queue revision the mirror is at")


class Error(BaseModel):
    detail: str = Field(description="what was wrong, in words")
    error: str = Field(description="a code: invalid, unknown_id, duplicate_id, busy, estop_engaged, finished, "
                                   "unauthorized, executive_unreachable, no_map, ...")


class EStopRequest(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True)
    reason: str = Field("", max_length=500)


class EStop(BaseModel):
    engaged: bool
    source: str
    reason: str
    since: str | None = Field(description="ISO 8601 of the last change; null: never changed")


class Pose(BaseModel):
    x: float
    y: float
    theta: float
    frame: Literal["map"] = "map"
    source: str = Field(description="vslam (trusted pose) or executive (its estimate)")
    age: float = Field(description="[s] since it was received")


class Tracking(BaseModel):
    state: str = Field(description="ok, lost, relocalized, not_initialized")
    associated_map_points: int
    map_points: int
    keyframes: int
    frames_lost: int
    age: float = Field(description="[s] since it was received")


class PathPoint(BaseModel):
    x: float
    y: float
    theta: float


class Mission(BaseModel):
    executive_reachable: bool
    active_id: str
    phase: str
    reason: str
    queue_revision: int


class Service(BaseModel):
    state: str = Field(description="starting, ok, degraded, stopping, error, or gone (no health for a while)")
    reason: str
    age: float = Field(description="[s] since its last health message")


class Status(BaseModel):
    time: str
    pose: Pose | None
    tracking: Tracking | None
    path: list[PathPoint]
    mission: Mission
    estop: EStop
    services: dict[str, Service]


class MapInfo(BaseModel):
    """What a client needs to turn a click on /map.png into a goal: for pixel (col, row) of a picture at
    `scale` pixels per cell, x = origin_x + (col / scale) * resolution and
    y = origin_y + (height - row / scale) * resolution (row 0 is the top, the largest y)."""

    map_id: str
    version: int
    frame: Literal["map"] = "map"
    resolution: float = Field(description="[m] per cell")
    origin_x: float = Field(description="[m], map frame, corner of cell (0, 0)")
    origin_y: float
    width: int = Field(description="cells")
    height: int = Field(description="cells")
    layers: list[str]


class Healthz(BaseModel):
    status: Literal["ok", "degraded"]
    reason: str
    executive_reachable: bool
    database: str
