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

class MissionCommand(_message.Message):
    __slots__ = ("header", "id", "action", "kind", "goal", "has_goal_theta", "tolerance_xy", "tolerance_theta", "constraint", "object_ids")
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
    def __init__(self, header: _Optional[_Union[_common_pb2.Header, _Mapping]] = ..., id: _Optional[str] = ..., action: _Optional[_Union[CommandAction, str]] = ..., kind: _Optional[_Union[MissionKind, str]] = ..., goal: _Optional[_Union[_common_pb2.Pose2D, _Mapping]] = ..., has_goal_theta: _Optional[bool] = ..., tolerance_xy: _Optional[float] = ..., tolerance_theta: _Optional[float] = ..., constraint: _Optional[_Union[_planning_pb2.FeatureConstraint, _Mapping]] = ..., object_ids: _Optional[_Iterable[int]] = ...) -> None: ...

class MissionCommandReply(_message.Message):
    __slots__ = ("header", "id", "accepted", "error", "reason", "state")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    ID_FIELD_NUMBER: _ClassVar[int]
    ACCEPTED_FIELD_NUMBER: _ClassVar[int]
    ERROR_FIELD_NUMBER: _ClassVar[int]
    REASON_FIELD_NUMBER: _ClassVar[int]
    STATE_FIELD_NUMBER: _ClassVar[int]
    header: _common_pb2.Header
    id: str
    accepted: bool
    error: CommandError
    reason: str
    state: GoalState
    def __init__(self, header: _Optional[_Union[_common_pb2.Header, _Mapping]] = ..., id: _Optional[str] = ..., accepted: _Optional[bool] = ..., error: _Optional[_Union[CommandError, str]] = ..., reason: _Optional[str] = ..., state: _Optional[_Union[GoalState, str]] = ...) -> None: ...

class MissionRecord(_message.Message):
    __slots__ = ("id", "kind", "state", "reason", "created", "updated", "goal", "replans", "proximity_explorations", "travelled")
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
    def __init__(self, id: _Optional[str] = ..., kind: _Optional[_Union[MissionKind, str]] = ..., state: _Optional[_Union[GoalState, str]] = ..., reason: _Optional[str] = ..., created: _Optional[_Union[datetime.datetime, _timestamp_pb2.Timestamp, _Mapping]] = ..., updated: _Optional[_Union[datetime.datetime, _timestamp_pb2.Timestamp, _Mapping]] = ..., goal: _Optional[_Union[_common_pb2.Pose2D, _Mapping]] = ..., replans: _Optional[int] = ..., proximity_explorations: _Optional[int] = ..., travelled: _Optional[float] = ...) -> None: ...

class MissionStatus(_message.Message):
    __slots__ = ("header", "active_id", "phase", "pose_map_base", "missions", "path", "estop_engaged")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    ACTIVE_ID_FIELD_NUMBER: _ClassVar[int]
    PHASE_FIELD_NUMBER: _ClassVar[int]
    POSE_MAP_BASE_FIELD_NUMBER: _ClassVar[int]
    MISSIONS_FIELD_NUMBER: _ClassVar[int]
    PATH_FIELD_NUMBER: _ClassVar[int]
    ESTOP_ENGAGED_FIELD_NUMBER: _ClassVar[int]
    header: _common_pb2.Header
    active_id: str
    phase: str
    pose_map_base: _common_pb2.Pose2D
    missions: _containers.RepeatedCompositeFieldContainer[MissionRecord]
    path: _planning_pb2.Path
    estop_engaged: bool
    def __init__(self, header: _Optional[_Union[_common_pb2.Header, _Mapping]] = ..., active_id: _Optional[str] = ..., phase: _Optional[str] = ..., pose_map_base: _Optional[_Union[_common_pb2.Pose2D, _Mapping]] = ..., missions: _Optional[_Iterable[_Union[MissionRecord, _Mapping]]] = ..., path: _Optional[_Union[_planning_pb2.Path, _Mapping]] = ..., estop_engaged: _Optional[bool] = ...) -> None: ...
