from robot.common.v1 import common_pb2 as _common_pb2
from google.protobuf.internal import containers as _containers
from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from collections.abc import Iterable as _Iterable, Mapping as _Mapping
from typing import ClassVar as _ClassVar, Optional as _Optional, Union as _Union

DESCRIPTOR: _descriptor.FileDescriptor

class TruePose(_message.Message):
    __slots__ = ("header", "pose_world_base", "pose_world_camera", "linear", "angular")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    POSE_WORLD_BASE_FIELD_NUMBER: _ClassVar[int]
    POSE_WORLD_CAMERA_FIELD_NUMBER: _ClassVar[int]
    LINEAR_FIELD_NUMBER: _ClassVar[int]
    ANGULAR_FIELD_NUMBER: _ClassVar[int]
    header: _common_pb2.Header
    pose_world_base: _common_pb2.Pose2D
    pose_world_camera: _common_pb2.Pose
    linear: float
    angular: float
    def __init__(self, header: _Optional[_Union[_common_pb2.Header, _Mapping]] = ..., pose_world_base: _Optional[_Union[_common_pb2.Pose2D, _Mapping]] = ..., pose_world_camera: _Optional[_Union[_common_pb2.Pose, _Mapping]] = ..., linear: _Optional[float] = ..., angular: _Optional[float] = ...) -> None: ...

class Collision(_message.Message):
    __slots__ = ("header", "pose_world_base", "what", "contact_world")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    POSE_WORLD_BASE_FIELD_NUMBER: _ClassVar[int]
    WHAT_FIELD_NUMBER: _ClassVar[int]
    CONTACT_WORLD_FIELD_NUMBER: _ClassVar[int]
    header: _common_pb2.Header
    pose_world_base: _common_pb2.Pose2D
    what: str
    contact_world: _common_pb2.Point2D
    def __init__(self, header: _Optional[_Union[_common_pb2.Header, _Mapping]] = ..., pose_world_base: _Optional[_Union[_common_pb2.Pose2D, _Mapping]] = ..., what: _Optional[str] = ..., contact_world: _Optional[_Union[_common_pb2.Point2D, _Mapping]] = ...) -> None: ...

class TrueObject(_message.Message):
    __slots__ = ("id", "kind", "colour", "pose_world", "size", "name", "hollow")
    ID_FIELD_NUMBER: _ClassVar[int]
    KIND_FIELD_NUMBER: _ClassVar[int]
    COLOUR_FIELD_NUMBER: _ClassVar[int]
    POSE_WORLD_FIELD_NUMBER: _ClassVar[int]
    SIZE_FIELD_NUMBER: _ClassVar[int]
    NAME_FIELD_NUMBER: _ClassVar[int]
    HOLLOW_FIELD_NUMBER: _ClassVar[int]
    id: int
    kind: str
    colour: str
    pose_world: _common_pb2.Pose2D
    size: float
    name: str
    hollow: bool
    def __init__(self, id: _Optional[int] = ..., kind: _Optional[str] = ..., colour: _Optional[str] = ..., pose_world: _Optional[_Union[_common_pb2.Pose2D, _Mapping]] = ..., size: _Optional[float] = ..., name: _Optional[str] = ..., hollow: _Optional[bool] = ...) -> None: ...

class TrueWorld(_message.Message):
    __slots__ = ("header", "world", "occupancy", "resolution", "origin", "objects", "start_world")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    WORLD_FIELD_NUMBER: _ClassVar[int]
    OCCUPANCY_FIELD_NUMBER: _ClassVar[int]
    RESOLUTION_FIELD_NUMBER: _ClassVar[int]
    ORIGIN_FIELD_NUMBER: _ClassVar[int]
    OBJECTS_FIELD_NUMBER: _ClassVar[int]
    START_WORLD_FIELD_NUMBER: _ClassVar[int]
    header: _common_pb2.Header
    world: str
    occupancy: _common_pb2.NdArray
    resolution: float
    origin: _common_pb2.Pose2D
    objects: _containers.RepeatedCompositeFieldContainer[TrueObject]
    start_world: _common_pb2.Pose2D
    def __init__(self, header: _Optional[_Union[_common_pb2.Header, _Mapping]] = ..., world: _Optional[str] = ..., occupancy: _Optional[_Union[_common_pb2.NdArray, _Mapping]] = ..., resolution: _Optional[float] = ..., origin: _Optional[_Union[_common_pb2.Pose2D, _Mapping]] = ..., objects: _Optional[_Iterable[_Union[TrueObject, _Mapping]]] = ..., start_world: _Optional[_Union[_common_pb2.Pose2D, _Mapping]] = ...) -> None: ...

class SimControl(_message.Message):
    __slots__ = ("header", "action", "value")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    ACTION_FIELD_NUMBER: _ClassVar[int]
    VALUE_FIELD_NUMBER: _ClassVar[int]
    header: _common_pb2.Header
    action: str
    value: float
    def __init__(self, header: _Optional[_Union[_common_pb2.Header, _Mapping]] = ..., action: _Optional[str] = ..., value: _Optional[float] = ...) -> None: ...

class SimControlReply(_message.Message):
    __slots__ = ("ok", "message", "sim_time")
    OK_FIELD_NUMBER: _ClassVar[int]
    MESSAGE_FIELD_NUMBER: _ClassVar[int]
    SIM_TIME_FIELD_NUMBER: _ClassVar[int]
    ok: bool
    message: str
    sim_time: float
    def __init__(self, ok: _Optional[bool] = ..., message: _Optional[str] = ..., sim_time: _Optional[float] = ...) -> None: ...
