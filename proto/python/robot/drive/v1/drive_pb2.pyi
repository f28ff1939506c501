from robot.common.v1 import common_pb2 as _common_pb2
from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from collections.abc import Mapping as _Mapping
from typing import ClassVar as _ClassVar, Optional as _Optional, Union as _Union

DESCRIPTOR: _descriptor.FileDescriptor

class VelocityCommand(_message.Message):
    __slots__ = ("header", "linear", "angular", "source")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    LINEAR_FIELD_NUMBER: _ClassVar[int]
    ANGULAR_FIELD_NUMBER: _ClassVar[int]
    SOURCE_FIELD_NUMBER: _ClassVar[int]
    header: _common_pb2.Header
    linear: float
    angular: float
    source: str
    def __init__(self, header: _Optional[_Union[_common_pb2.Header, _Mapping]] = ..., linear: _Optional[float] = ..., angular: _Optional[float] = ..., source: _Optional[str] = ...) -> None: ...

class Odometry(_message.Message):
    __slots__ = ("header", "child_frame_id", "pose_odom_base", "linear", "angular", "ticks_left", "ticks_right", "wheel_speed_left", "wheel_speed_right", "last_command_seq", "board_flags")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    CHILD_FRAME_ID_FIELD_NUMBER: _ClassVar[int]
    POSE_ODOM_BASE_FIELD_NUMBER: _ClassVar[int]
    LINEAR_FIELD_NUMBER: _ClassVar[int]
    ANGULAR_FIELD_NUMBER: _ClassVar[int]
    TICKS_LEFT_FIELD_NUMBER: _ClassVar[int]
    TICKS_RIGHT_FIELD_NUMBER: _ClassVar[int]
    WHEEL_SPEED_LEFT_FIELD_NUMBER: _ClassVar[int]
    WHEEL_SPEED_RIGHT_FIELD_NUMBER: _ClassVar[int]
    LAST_COMMAND_SEQ_FIELD_NUMBER: _ClassVar[int]
    BOARD_FLAGS_FIELD_NUMBER: _ClassVar[int]
    header: _common_pb2.Header
    child_frame_id: str
    pose_odom_base: _common_pb2.Pose2D
    linear: float
    angular: float
    ticks_left: int
    ticks_right: int
    wheel_speed_left: float
    wheel_speed_right: float
    last_command_seq: int
    board_flags: int
    def __init__(self, header: _Optional[_Union[_common_pb2.Header, _Mapping]] = ..., child_frame_id: _Optional[str] = ..., pose_odom_base: _Optional[_Union[_common_pb2.Pose2D, _Mapping]] = ..., linear: _Optional[float] = ..., angular: _Optional[float] = ..., ticks_left: _Optional[int] = ..., ticks_right: _Optional[int] = ..., wheel_speed_left: _Optional[float] = ..., wheel_speed_right: _Optional[float] = ..., last_command_seq: _Optional[int] = ..., board_flags: _Optional[int] = ...) -> None: ...

class EStop(_message.Message):
    __slots__ = ("header", "engaged", "source", "reason")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    ENGAGED_FIELD_NUMBER: _ClassVar[int]
    SOURCE_FIELD_NUMBER: _ClassVar[int]
    REASON_FIELD_NUMBER: _ClassVar[int]
    header: _common_pb2.Header
    engaged: bool
    source: str
    reason: str
    def __init__(self, header: _Optional[_Union[_common_pb2.Header, _Mapping]] = ..., engaged: _Optional[bool] = ..., source: _Optional[str] = ..., reason: _Optional[str] = ...) -> None: ...
