"""The mission queue: missions run one at a time in the order they were accepted.

Pure: plain values in and out (time is passed in as robot-clock seconds), no bus, no files. The node
persists `to_dict()` after every change and rebuilds the queue with `MissionQueue.from_dict()` plus
`recover()` on start-up.

States and their moves:

    queued --start--> active --finish--> succeeded | failed | canceled
    queued --cancel / e-stop / restart--> canceled

Only one mission is active at a time; the next queued one (lowest `sequence`) starts when the
executive asks for it (`start_next`), never by itself. A restarted executive reports what it was
doing and does not drive on: `recover()` fails the mission that was active (cause RESTARTED) and
cancels the queued ones. The e-stop does the same with cause ESTOP (`estop()`), and submissions are
refused while it is engaged. Every change bumps `revision`, which the status carries so that a
mirror (the REST gateway) knows when to re-read the queue.
"""

from __future__ import annotations

import math
import uuid
from dataclasses import asdict, dataclass, replace
from enum import StrEnum

from runtime.goals import GoalState

# Defaults where a command leaves a field at 0 (ARCHITECTURE.md; CONTRACTS.md REST defaults)
DEFAULT_TOLERANCE_XY = 0.15  # [m]
DEFAULT_TOLERANCE_THETA = 0.5  # [rad]
MAX_ID_LENGTH = 128


MissionState = GoalState  # the executive's name for the shared goal state (runtime.goals)


class MissionKind(StrEnum):
    GOAL = "goal"
    EXPLORE = "explore"
    FETCH = "fetch"


class Cause(StrEnum):
    """Why a mission ended (mission.proto MissionCause)."""

    NONE = ""
    REACHED = "reached"
    CANCELED = "canceled"
    ESTOP = "estop"
    RESTARTED = "restarted"
    TRACKING_LOST = "tracking_lost"
    NO_PROGRESS = "no_progress"
    TIME_LIMIT = "time_limit"
    PLAN_FAILED = "plan_failed"
    BLOCKED = "blocked"
    NO_POSE = "no_pose"
    INTERNAL = "internal"


class CommandError(StrEnum):
    """Why a command was refused (mission.proto CommandError)."""

    INVALID = "invalid"
    UNKNOWN_ID = "unknown_id"
    DUPLICATE_ID = "duplicate_id"
    BUSY = "busy"
    ESTOP_ENGAGED = "estop_engaged"
    FINISHED = "finished"
    UNSUPPORTED = "unsupported"


class Rejected(Exception):
    """A command refused with a typed error and a reason in words."""

    def __init__(self, error: CommandError, reason: str):
        super().__init__(reason)
        self.error, self.reason = error, reason


@dataclass(frozen=True)
class MissionSpec:
    """What a submit asks for. Goals are in `map` [m, rad]; min_map_points None = the executive's default
    lambda, 0 = feature constraint off (the naive robot)."""

    kind: MissionKind = MissionKind.GOAL
    x: float = 0.0
    y: float = 0.0
    theta: float = 0.0
    has_theta: bool = False
    tolerance_xy: float = 0.0  # 0: default
    tolerance_theta: float = 0.0  # 0: default
    min_map_points: int | None = None
    object_ids: tuple[int, ...] = ()
    time_limit: float = 0.0  # [s]; 0: the executive's default


@dataclass
class Mission:
    id: str
    spec: MissionSpec
    sequence: int
    state: MissionState = MissionState.QUEUED
    cause: Cause = Cause.NONE
    reason: str = ""
    created: float = 0.0
    updated: float = 0.0
    started: float | None = None
    finished: float | None = None
    phase: str = ""
    replans: int = 0
    proximity_explorations: int = 0
    travelled: float = 0.0  # [m]
    frames_lost: int = 0


@dataclass(frozen=True)
class QueueLimits:
    max_queued: int = 100  # more queued missions than this: BUSY
    history: int = 200  # finished missions kept (oldest dropped first)
    max_goal_range: float = 1000.0  # |x|, |y| of a goal in map [m]
    max_tolerance_xy: float = 5.0  # [m]
    supported_kinds: tuple[MissionKind, ...] = (MissionKind.GOAL,)


def validate(spec: MissionSpec, limits: QueueLimits) -> MissionSpec:
    """The spec with defaults filled in; Rejected(INVALID / UNSUPPORTED) with the reason otherwise."""
    if spec.kind not in limits.supported_kinds:
        raise Rejected(CommandError.UNSUPPORTED, f"mission kind {spec.kind.value!r} is not carried out by this "
                       f"executive (supported: {', '.join(k.value for k in limits.supported_kinds)})")
    for name in ("x", "y", "theta", "tolerance_xy", "tolerance_theta", "time_limit"):
        v = getattr(spec, name)
        if not math.isfinite(v):
            raise Rejected(CommandError.INVALID, f"{name} must be finite (got {v})")
    if abs(spec.x) > limits.max_goal_range or abs(spec.y) > limits.max_goal_range:
        raise Rejected(CommandError.INVALID, f"goal ({spec.x:g}, {spec.y:g}) is beyond {limits.max_goal_range:g} m "
                       "of the map origin")
    tol_xy = spec.tolerance_xy or DEFAULT_TOLERANCE_XY
    tol_th = spec.tolerance_theta or DEFAULT_TOLERANCE_THETA
    if not 0 < tol_xy <= limits.max_tolerance_xy:
        raise Rejected(CommandError.INVALID, f"tolerance_xy must be in (0, {limits.max_tolerance_xy:g}] m "
                       f"(got {spec.tolerance_xy:g})")
    if not 0 < tol_th <= math.pi:
        raise Rejected(CommandError.INVALID, f"tolerance_theta must be in (0, pi] rad (got {spec.tolerance_theta:g})")
    if spec.time_limit < 0:
        raise Rejected(CommandError.INVALID, f"time_limit must be >= 0 s (got {spec.time_limit:g})")
    if spec.min_map_points is not None and spec.min_map_points < 0:
        raise Rejected(CommandError.INVALID, f"min_map_points must be >= 0 (got {spec.min_map_points})")
    theta = math.remainder(spec.theta, 2 * math.pi) if spec.has_theta else 0.0
    return replace(spec, theta=theta, tolerance_xy=tol_xy, tolerance_theta=tol_th)


class MissionQueue:
    def __init__(self, limits: QueueLimits | None = None):
        self.limits = limits or QueueLimits()
        self._missions: dict[str, Mission] = {}  # insertion = acceptance order
        self._next_seq = 1
        self.revision = 0
        self.estop_engaged = False

    # ---- reading ----------------------------------------------------------------------------------
    def get(self, mission_id: str) -> Mission | None:
        return self._missions.get(mission_id)

    @property
    def active(self) -> Mission | None:
        return next((m for m in self._missions.values() if m.state is MissionState.ACTIVE), None)

    def queued(self) -> list[Mission]:
        return [m for m in self._missions.values() if m.state is MissionState.QUEUED]

    def finished(self) -> list[Mission]:
        return [m for m in self._missions.values() if m.state.finished]

    def missions(self, include_finished: bool = True) -> list[Mission]:
        """In acceptance order."""
        return [m for m in self._missions.values() if include_finished or not m.state.finished]

    def queue_position(self, m: Mission) -> int:
        """1-based place among the queued missions (1 = next to run); 0 when not queued."""
        if m.state is not MissionState.QUEUED:
            return 0
        return 1 + sum(1 for q in self.queued() if q.sequence < m.sequence)

    # ---- commands ---------------------------------------------------------------------------------
    def submit(self, mission_id: str, spec: MissionSpec, now: float) -> tuple[Mission, bool]:
        """Accept a mission at the end of the queue; returns (mission, created).

        Submitting again an id with the same spec is an idempotent retry (created False); another spec
        under a known id is DUPLICATE_ID. An empty id gets a UUID.
        """
        mission_id = mission_id or ""
        if len(mission_id) > MAX_ID_LENGTH or any(not c.isprintable() or c.isspace() for c in mission_id):
            raise Rejected(CommandError.INVALID, f"id must be 1..{MAX_ID_LENGTH} printable characters without spaces")
        spec = validate(spec, self.limits)
        if mission_id and mission_id in self._missions:
            old = self._missions[mission_id]
            if old.spec == spec:
                return old, False
            raise Rejected(CommandError.DUPLICATE_ID, f"mission {mission_id} exists ({old.state.value}) with another goal")
        if self.estop_engaged:
            raise Rejected(CommandError.ESTOP_ENGAGED, "e-stop engaged: release it before submitting")
        if len(self.queued()) >= self.limits.max_queued:
            raise Rejected(CommandError.BUSY, f"{self.limits.max_queued} missions already queued")
        mission_id = mission_id or str(uuid.uuid4())
        m = Mission(mission_id, spec, self._next_seq, created=now, updated=now, reason="waiting for its turn")
        self._next_seq += 1
        self._missions[mission_id] = m
        self._changed()
        return m, True

    def cancel(self, mission_id: str, now: float, reason: str = "canceled by request") -> Mission:
        """Cancel a queued or the active mission (the caller stops the robot for an active one)."""
        m = self._missions.get(mission_id)
        if m is None:
            raise Rejected(CommandError.UNKNOWN_ID, f"no mission {mission_id!r}")
        if m.state.finished:
            raise Rejected(CommandError.FINISHED, f"mission {mission_id} already {m.state.value}")
        self._end(m, MissionState.CANCELED, Cause.CANCELED, reason, now)
        return m

    # ---- the executive's side ---------------------------------------------------------------------
    def start_next(self, now: float) -> Mission | None:
        """Make the first queued mission active (if none is and the e-stop is released)."""
        if self.active is not None or self.estop_engaged:
            return None
        q = self.queued()
        if not q:
            return None
        m = q[0]
        m.state, m.started, m.updated, m.reason, m.phase = MissionState.ACTIVE, now, now, "started", "starting"
        self._changed()
        return m

    def finish(self, mission_id: str, state: MissionState, cause: Cause, reason: str, now: float) -> Mission:
        m = self._missions[mission_id]
        if not state.finished:
            raise ValueError(f"finish needs a final state, not {state.value}")
        if m.state.finished:
            return m
        self._end(m, state, cause, reason, now)
        return m

    def progress(self, mission_id: str, now: float, **fields) -> bool:
        """Update an active mission's phase, reason or counters; True (and a new revision) if anything changed."""
        m = self._missions.get(mission_id)
        if m is None or m.state is not MissionState.ACTIVE:
            return False
        changed = False
        for k, v in fields.items():
            if k not in ("phase", "reason", "replans", "proximity_explorations", "travelled", "frames_lost"):
                raise KeyError(k)
            if getattr(m, k) != v:
                setattr(m, k, v)
                changed = True
        if changed:
            m.updated = now
            self._changed()
        return changed

    def estop(self, engaged: bool, now: float, reason: str = "e-stop engaged") -> list[Mission]:
        """Engage or release the e-stop; engaging fails the active mission and cancels queued ones."""
        ended: list[Mission] = []
        if engaged and not self.estop_engaged:
            ended = self._end_all(Cause.ESTOP, reason, "e-stop engaged before it started", now)
        if engaged != self.estop_engaged:
            self.estop_engaged = engaged
            self._changed()
        return ended

    def recover(self, now: float) -> list[Mission]:
        """After a restart: the active mission fails, queued ones are canceled (no driving on by itself)."""
        return self._end_all(Cause.RESTARTED, "interrupted: the executive restarted while it was active",
                             "the executive restarted before it started; submit it again", now)

    # ---- persistence ------------------------------------------------------------------------------
    def to_dict(self) -> dict:
        return {"version": 1, "next_sequence": self._next_seq, "revision": self.revision,
                "missions": [_mission_to_dict(m) for m in self._missions.values()]}

    @classmethod
    def from_dict(cls, data: dict, limits: QueueLimits | None = None) -> MissionQueue:
        """Rebuild a queue persisted by `to_dict`; ValueError naming what is wrong otherwise."""
        if not isinstance(data, dict) or data.get("version") != 1:
            raise ValueError(f"unsupported mission state format (version {data.get('version') if isinstance(data, dict) else '?'})")
        q = cls(limits)
        try:
            for i, md in enumerate(data["missions"]):
                try:
                    m = _mission_from_dict(md)
                except (KeyError, TypeError, ValueError) as e:
                    raise ValueError(f"missions[{i}]: {e}") from None
                q._missions[m.id] = m
            q._next_seq = max([int(data["next_sequence"])] + [m.sequence + 1 for m in q._missions.values()])
            q.revision = int(data["revision"])
        except KeyError as e:
            raise ValueError(f"missing field {e}") from None
        if sum(m.state is MissionState.ACTIVE for m in q._missions.values()) > 1:
            raise ValueError("more than one active mission")
        return q

    # ---- internals --------------------------------------------------------------------------------
    def _end(self, m: Mission, state: MissionState, cause: Cause, reason: str, now: float) -> None:
        m.state, m.cause, m.reason, m.finished, m.updated = state, cause, reason, now, now
        m.phase = ""
        self._changed()
        self._trim()

    def _end_all(self, cause: Cause, active_reason: str, queued_reason: str, now: float) -> list[Mission]:
        ended = []
        for m in list(self._missions.values()):
            if m.state is MissionState.ACTIVE:
                phase = f" (phase {m.phase})" if m.phase else ""
                self._end(m, MissionState.FAILED, cause, active_reason + phase, now)
                ended.append(m)
            elif m.state is MissionState.QUEUED:
                self._end(m, MissionState.CANCELED, cause, queued_reason, now)
                ended.append(m)
        return ended

    def _trim(self) -> None:
        done = self.finished()
        for m in done[: max(0, len(done) - self.limits.history)]:
            del self._missions[m.id]

    def _changed(self) -> None:
        self.revision += 1


def _mission_to_dict(m: Mission) -> dict:
    d = asdict(m)
    d["spec"]["object_ids"] = list(m.spec.object_ids)
    return d


def _mission_from_dict(d: dict) -> Mission:
    sd = dict(d["spec"])
    sd["kind"] = MissionKind(sd["kind"])
    sd["object_ids"] = tuple(int(i) for i in sd.get("object_ids", ()))
    spec = MissionSpec(**sd)
    fields_ = {k: v for k, v in d.items() if k != "spec"}
    fields_["state"] = MissionState(fields_["state"])
    fields_["cause"] = Cause(fields_.get("cause", ""))
    m = Mission(spec=spec, **fields_)
    if not m.id or m.sequence < 1:
        raise ValueError("mission without id or sequence")
    return m


__all__ = ["Cause", "CommandError", "Mission", "MissionKind", "MissionQueue", "MissionSpec", "MissionState",
           "QueueLimits", "Rejected", "validate"]
