import datetime

from google.protobuf import timestamp_pb2 as _timestamp_pb2
from robot.common.v1 import common_pb2 as _common_pb2
from robot.planning.v1 import planning_pb2 as _planning_pb2
from google.protobuf.internal import containers as _containers
from google.protobuf.internal import enum_type_wrapper as _enum_type_wrapper
from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from collections.abc import Iterable as _Iterable, Mapping as _Mapping
from typing import ClassVar as _ClassVar, Optional as _Optional, Union as _Union

DESCRIPTOR: _descriptor.FileDescriptor

class MissionKind(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    MISSION_KIND_UNSPECIFIED: _ClassVar[MissionKind]
    MISSION_GOAL: _ClassVar[MissionKind]
    MISSION_EXPLORE: _ClassVar[MissionKind]
    MISSION_FETCH: _ClassVar[MissionKind]

class CommandAction(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    COMMAND_ACTION_UNSPECIFIED: _ClassVar[CommandAction]
    COMMAND_SUBMIT: _ClassVar[CommandAction]
    COMMAND_CANCEL: _ClassVar[CommandAction]

class GoalState(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    GOAL_STATE_UNSPECIFIED: _ClassVar[GoalState]
    GOAL_QUEUED: _ClassVar[GoalState]
    GOAL_ACTIVE: _ClassVar[GoalState]
    GOAL_SUCCEEDED: _ClassVar[GoalState]
    GOAL_FAILED: _ClassVar[GoalState]
    GOAL_CANCELED: _ClassVar[GoalState]

class CommandError(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    COMMAND_ERROR_UNSPECIFIED: _ClassVar[CommandError]
    COMMAND_OK: _ClassVar[CommandError]
    COMMAND_INVALID: _ClassVar[CommandError]
    COMMAND_UNKNOWN_ID: _ClassVar[CommandError]
    COMMAND_DUPLICATE_ID: _ClassVar[CommandError]
    COMMAND_BUSY: _ClassVar[CommandError]
    COMMAND_ESTOP_ENGAGED: _ClassVar[CommandError]
    COMMAND_FINISHED: _ClassVar[CommandError]
    COMMAND_UNSUPPORTED: _ClassVar[CommandError]

class MissionCause(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    MISSION_CAUSE_UNSPECIFIED: _ClassVar[MissionCause]
    CAUSE_REACHED: _ClassVar[MissionCause]
    CAUSE_CANCELED: _ClassVar[MissionCause]
    CAUSE_ESTOP: _ClassVar[MissionCause]
    CAUSE_RESTARTED: _ClassVar[MissionCause]
    CAUSE_TRACKING_LOST: _ClassVar[MissionCause]
    CAUSE_NO_PROGRESS: _ClassVar[MissionCause]
    CAUSE_TIME_LIMIT: _ClassVar[MissionCause]
    CAUSE_PLAN_FAILED: _ClassVar[MissionCause]
    CAUSE_BLOCKED: _ClassVar[MissionCause]
    CAUSE_NO_POSE: _ClassVar[MissionCause]
    CAUSE_INTERNAL: _ClassVar[MissionCause]
MISSION_KIND_UNSPECIFIED: MissionKind
MISSION_GOAL: MissionKind
MISSION_EXPLORE: MissionKind
MISSION_FETCH: MissionKind
COMMAND_ACTION_UNSPECIFIED: CommandAction
COMMAND_SUBMIT: CommandAction
COMMAND_CANCEL: CommandAction
GOAL_STATE_UNSPECIFIED: GoalState
GOAL_QUEUED: GoalState
GOAL_ACTIVE: GoalState
GOAL_SUCCEEDED: GoalState
GOAL_FAILED: GoalState
GOAL_CANCELED: GoalState
COMMAND_ERROR_UNSPECIFIED: CommandError
COMMAND_OK: CommandError
COMMAND_INVALID: CommandError
COMMAND_UNKNOWN_ID: CommandError
COMMAND_DUPLICATE_ID: CommandError
COMMAND_BUSY: CommandError
COMMAND_ESTOP_ENGAGED: CommandError
COMMAND_FINISHED: CommandError
COMMAND_UNSUPPORTED: CommandError
MISSION_CAUSE_UNSPECIFIED: MissionCause
CAUSE_REACHED: MissionCause
CAUSE_CANCELED: MissionCause
CAUSE_ESTOP: MissionCause
CAUSE_RESTARTED: MissionCause
CAUSE_TRACKING_LOST: MissionCause
CAUSE_NO_PROGRESS: MissionCause
CAUSE_TIME_LIMIT: MissionCause
CAUSE_PLAN_FAILED: MissionCause
CAUSE_BLOCKED: MissionCause
CAUSE_NO_POSE: MissionCause
CAUSE_INTERNAL: MissionCause

class MissionCommand(_message.Message):
    __slots__ = ("header", "id", "action", "kind", "goal", "has_goal_theta", "tolerance_xy", "tolerance_theta", "constraint", "object_ids", "time_limit")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    ID_FIELD_NUMBER: _ClassVar[int]
    ACTION_FIELD_NUMBER: _ClassVar[int]
    KIND_FIELD_NUMBER: _ClassVar[int]
    GOAL_FIELD_NUMBER: _ClassVar[int]
    HAS_GOAL_THETA_FIELD_NUMBER: _ClassVar[int]
    TOLERANCE_XY_FIELD_NUMBER: _ClassVar[int]
    TOLERANCE_THETA_FIELD_NUMBER: _ClassVar[int]
    CONSTRAINT_FIELD_NUMBER: _ClassVar[int]
    OBJECT_IDS_FIELD_NUMBER: _ClassVar[int]
    TIME_LIMIT_FIELD_NUMBER: _ClassVar[int]
    header: _common_pb2.Header
    id: str
    action: CommandAction
    kind: MissionKind
    goal: _common_pb2.Pose2D
    has_goal_theta: bool
    tolerance_xy: float
    tolerance_theta: float
    constraint: _planning_pb2.FeatureConstraint
    object_ids: _containers.RepeatedScalarFieldContainer[int]
    time_limit: float
    def __init__(self, header: _Optional[_Union[_common_pb2.Header, _Mapping]] = ..., id: _Optional[str] = ..., action: _Optional[_Union[CommandAction, str]] = ..., kind: _Optional[_Union[MissionKind, str]] = ..., goal: _Optional[_Union[_common_pb2.Pose2D, _Mapping]] = ..., has_goal_theta: _Optional[bool] = ..., tolerance_xy: _Optional[float] = ..., tolerance_theta: _Optional[float] = ..., constraint: _Optional[_Union[_planning_pb2.FeatureConstraint, _Mapping]] = ..., object_ids: _Optional[_Iterable[int]] = ..., time_limit: _Optional[float] = ...) -> None: ...

class MissionCommandReply(_message.Message):
    __slots__ = ("header", "id", "accepted", "error", "reason", "state", "mission")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    ID_FIELD_NUMBER: _ClassVar[int]
    ACCEPTED_FIELD_NUMBER: _ClassVar[int]
    ERROR_FIELD_NUMBER: _ClassVar[int]
    REASON_FIELD_NUMBER: _ClassVar[int]
    STATE_FIELD_NUMBER: _ClassVar[int]
    MISSION_FIELD_NUMBER: _ClassVar[int]
    header: _common_pb2.Header
    id: str
    accepted: bool
    error: CommandError
    reason: str
    state: GoalState
    mission: MissionRecord
    def __init__(self, header: _Optional[_Union[_common_pb2.Header, _Mapping]] = ..., id: _Optional[str] = ..., accepted: _Optional[bool] = ..., error: _Optional[_Union[CommandError, str]] = ..., reason: _Optional[str] = ..., state: _Optional[_Union[GoalState, str]] = ..., mission: _Optional[_Union[MissionRecord, _Mapping]] = ...) -> None: ...

class MissionRecord(_message.Message):
    __slots__ = ("id", "kind", "state", "reason", "created", "updated", "goal", "replans", "proximity_explorations", "travelled", "has_goal_theta", "tolerance_xy", "tolerance_theta", "constraint", "object_ids", "cause", "started", "finished", "sequence", "queue_position", "frames_lost", "phase", "time_limit")
    ID_FIELD_NUMBER: _ClassVar[int]
    KIND_FIELD_NUMBER: _ClassVar[int]
    STATE_FIELD_NUMBER: _ClassVar[int]
    REASON_FIELD_NUMBER: _ClassVar[int]
    CREATED_FIELD_NUMBER: _ClassVar[int]
    UPDATED_FIELD_NUMBER: _ClassVar[int]
    GOAL_FIELD_NUMBER: _ClassVar[int]
    REPLANS_FIELD_NUMBER: _ClassVar[int]
    PROXIMITY_EXPLORATIONS_FIELD_NUMBER: _ClassVar[int]
    TRAVELLED_FIELD_NUMBER: _ClassVar[int]
    HAS_GOAL_THETA_FIELD_NUMBER: _ClassVar[int]
    TOLERANCE_XY_FIELD_NUMBER: _ClassVar[int]
    TOLERANCE_THETA_FIELD_NUMBER: _ClassVar[int]
    CONSTRAINT_FIELD_NUMBER: _ClassVar[int]
    OBJECT_IDS_FIELD_NUMBER: _ClassVar[int]
    CAUSE_FIELD_NUMBER: _ClassVar[int]
    STARTED_FIELD_NUMBER: _ClassVar[int]
    FINISHED_FIELD_NUMBER: _ClassVar[int]
    SEQUENCE_FIELD_NUMBER: _ClassVar[int]
    QUEUE_POSITION_FIELD_NUMBER: _ClassVar[int]
    FRAMES_LOST_FIELD_NUMBER: _ClassVar[int]
    PHASE_FIELD_NUMBER: _ClassVar[int]
    TIME_LIMIT_FIELD_NUMBER: _ClassVar[int]
    id: str
    kind: MissionKind
    state: GoalState
    reason: str
    created: _timestamp_pb2.Timestamp
    updated: _timestamp_pb2.Timestamp
    goal: _common_pb2.Pose2D
    replans: int
    proximity_explorations: int
    travelled: float
    has_goal_theta: bool
    tolerance_xy: float
    tolerance_theta: float
    constraint: _planning_pb2.FeatureConstraint
    object_ids: _containers.RepeatedScalarFieldContainer[int]
    cause: MissionCause
    started: _timestamp_pb2.Timestamp
    finished: _timestamp_pb2.Timestamp
    sequence: int
    queue_position: int
    frames_lost: int
    phase: str
    time_limit: float
    def __init__(self, id: _Optional[str] = ..., kind: _Optional[_Union[MissionKind, str]] = ..., state: _Optional[_Union[GoalState, str]] = ..., reason: _Optional[str] = ..., created: _Optional[_Union[datetime.datetime, _timestamp_pb2.Timestamp, _Mapping]] = ..., updated: _Optional[_Union[datetime.datetime, _timestamp_pb2.Timestamp, _Mapping]] = ..., goal: _Optional[_Union[_common_pb2.Pose2D, _Mapping]] = ..., replans: _Optional[int] = ..., proximity_explorations: _Optional[int] = ..., travelled: _Optional[float] = ..., has_goal_theta: _Optional[bool] = ..., tolerance_xy: _Optional[float] = ..., tolerance_theta: _Optional[float] = ..., constraint: _Optional[_Union[_planning_pb2.FeatureConstraint, _Mapping]] = ..., object_ids: _Optional[_Iterable[int]] = ..., cause: _Optional[_Union[MissionCause, str]] = ..., started: _Optional[_Union[datetime.datetime, _timestamp_pb2.Timestamp, _Mapping]] = ..., finished: _Optional[_Union[datetime.datetime, _timestamp_pb2.Timestamp, _Mapping]] = ..., sequence: _Optional[int] = ..., queue_position: _Optional[int] = ..., frames_lost: _Optional[int] = ..., phase: _Optional[str] = ..., time_limit: _Optional[float] = ...) -> None: ...

class MissionStatus(_message.Message):
    __slots__ = ("header", "active_id", "phase", "pose_map_base", "missions", "path", "estop_engaged", "queue_revision", "reason")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    ACTIVE_ID_FIELD_NUMBER: _ClassVar[int]
    PHASE_FIELD_NUMBER: _ClassVar[int]
    POSE_MAP_BASE_FIELD_NUMBER: _ClassVar[int]
    MISSIONS_FIELD_NUMBER: _ClassVar[int]
    PATH_FIELD_NUMBER: _ClassVar[int]
    ESTOP_ENGAGED_FIELD_NUMBER: _ClassVar[int]
    QUEUE_REVISION_FIELD_NUMBER: _ClassVar[int]
    REASON_FIELD_NUMBER: _ClassVar[int]
    header: _common_pb2.Header
    active_id: str
    phase: str
    pose_map_base: _common_pb2.Pose2D
    missions: _containers.RepeatedCompositeFieldContainer[MissionRecord]
    path: _planning_pb2.Path
    estop_engaged: bool
    queue_revision: int
    reason: str
    def __init__(self, header: _Optional[_Union[_common_pb2.Header, _Mapping]] = ..., active_id: _Optional[str] = ..., phase: _Optional[str] = ..., pose_map_base: _Optional[_Union[_common_pb2.Pose2D, _Mapping]] = ..., missions: _Optional[_Iterable[_Union[MissionRecord, _Mapping]]] = ..., path: _Optional[_Union[_planning_pb2.Path, _Mapping]] = ..., estop_engaged: _Optional[bool] = ..., queue_revision: _Optional[int] = ..., reason: _Optional[str] = ...) -> None: ...

class MissionQueueRequest(_message.Message):
    __slots__ = ("header", "include_finished")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    INCLUDE_FINISHED_FIELD_NUMBER: _ClassVar[int]
    header: _common_pb2.Header
    include_finished: bool
    def __init__(self, header: _Optional[_Union[_common_pb2.Header, _Mapping]] = ..., include_finished: _Optional[bool] = ...) -> None: ...

class MissionQueue(_message.Message):
    __slots__ = ("header", "missions", "active_id", "revision", "estop_engaged")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    MISSIONS_FIELD_NUMBER: _ClassVar[int]
    ACTIVE_ID_FIELD_NUMBER: _ClassVar[int]
    REVISION_FIELD_NUMBER: _ClassVar[int]
    ESTOP_ENGAGED_FIELD_NUMBER: _ClassVar[int]
    header: _common_pb2.Header
    missions: _containers.RepeatedCompositeFieldContainer[MissionRecord]
    active_id: str
    revision: int
    estop_engaged: bool
    def __init__(self, header: _Optional[_Union[_common_pb2.Header, _Mapping]] = ..., missions: _Optional[_Iterable[_Union[MissionRecord, _Mapping]]] = ..., active_id: _Optional[str] = ..., revision: _Optional[int] = ..., estop_engaged: _Optional[bool] = ...) -> None: ...

class MissionStateRequest(_message.Message):
    __slots__ = ("header", "id")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    ID_FIELD_NUMBER: _ClassVar[int]
    header: _common_pb2.Header
    id: str
    def __init__(self, header: _Optional[_Union[_common_pb2.Header, _Mapping]] = ..., id: _Optional[str] = ...) -> None: ...

class MissionStateReply(_message.Message):
    __slots__ = ("header", "id", "found", "mission", "error", "reason", "revision")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    ID_FIELD_NUMBER: _ClassVar[int]
    FOUND_FIELD_NUMBER: _ClassVar[int]
    MISSION_FIELD_NUMBER: _ClassVar[int]
    ERROR_FIELD_NUMBER: _ClassVar[int]
    REASON_FIELD_NUMBER: _ClassVar[int]
    REVISION_FIELD_NUMBER: _ClassVar[int]
    header: _common_pb2.Header
    id: str
    found: bool
    mission: MissionRecord
    error: CommandError
    reason: str
    revision: int
    def __init__(self, header: _Optional[_Union[_common_pb2.Header, _Mapping]] = ..., id: _Optional[str] = ..., found: _Optional[bool] = ..., mission: _Optional[_Union[MissionRecord, _Mapping]] = ..., error: _Optional[_Union[CommandError, str]] = ..., reason: _Optional[str] = ..., revision: _Optional[int] = ...) -> None: ...
