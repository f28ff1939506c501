import datetime

from google.protobuf import timestamp_pb2 as _timestamp_pb2
from robot.common.v1 import common_pb2 as _common_pb2
from google.protobuf.internal import containers as _containers
from google.protobuf.internal import enum_type_wrapper as _enum_type_wrapper
from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from collections.abc import Mapping as _Mapping
from typing import ClassVar as _ClassVar, Optional as _Optional, Union as _Union

DESCRIPTOR: _descriptor.FileDescriptor

class ServiceState(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    SERVICE_STATE_UNSPECIFIED: _ClassVar[ServiceState]
    SERVICE_STARTING: _ClassVar[ServiceState]
    SERVICE_OK: _ClassVar[ServiceState]
    SERVICE_DEGRADED: _ClassVar[ServiceState]
    SERVICE_STOPPING: _ClassVar[ServiceState]
    SERVICE_ERROR: _ClassVar[ServiceState]
SERVICE_STATE_UNSPECIFIED: ServiceState
SERVICE_STARTING: ServiceState
SERVICE_OK: ServiceState
SERVICE_DEGRADED: ServiceState
SERVICE_STOPPING: ServiceState
SERVICE_ERROR: ServiceState

class HealthStatus(_message.Message):
    __slots__ = ("header", "service", "state", "reason", "pid", "host", "uptime", "counters", "version")
    class CountersEntry(_message.Message):
        __slots__ = ("key", "value")
        KEY_FIELD_NUMBER: _ClassVar[int]
        VALUE_FIELD_NUMBER: _ClassVar[int]
        key: str
        value: int
        def __init__(self, key: _Optional[str] = ..., value: _Optional[int] = ...) -> None: ...
    HEADER_FIELD_NUMBER: _ClassVar[int]
    SERVICE_FIELD_NUMBER: _ClassVar[int]
    STATE_FIELD_NUMBER: _ClassVar[int]
    REASON_FIELD_NUMBER: _ClassVar[int]
    PID_FIELD_NUMBER: _ClassVar[int]
    HOST_FIELD_NUMBER: _ClassVar[int]
    UPTIME_FIELD_NUMBER: _ClassVar[int]
    COUNTERS_FIELD_NUMBER: _ClassVar[int]
    VERSION_FIELD_NUMBER: _ClassVar[int]
    header: _common_pb2.Header
    service: str
    state: ServiceState
    reason: str
    pid: int
    host: str
    uptime: float
    counters: _containers.ScalarMap[str, int]
    version: str
    def __init__(self, header: _Optional[_Union[_common_pb2.Header, _Mapping]] = ..., service: _Optional[str] = ..., state: _Optional[_Union[ServiceState, str]] = ..., reason: _Optional[str] = ..., pid: _Optional[int] = ..., host: _Optional[str] = ..., uptime: _Optional[float] = ..., counters: _Optional[_Mapping[str, int]] = ..., version: _Optional[str] = ...) -> None: ...

class Clock(_message.Message):
    __slots__ = ("time", "rate", "paused", "source")
    TIME_FIELD_NUMBER: _ClassVar[int]
    RATE_FIELD_NUMBER: _ClassVar[int]
    PAUSED_FIELD_NUMBER: _ClassVar[int]
    SOURCE_FIELD_NUMBER: _ClassVar[int]
    time: _timestamp_pb2.Timestamp
    rate: float
    paused: bool
    source: str
    def __init__(self, time: _Optional[_Union[datetime.datetime, _timestamp_pb2.Timestamp, _Mapping]] = ..., rate: _Optional[float] = ..., paused: _Optional[bool] = ..., source: _Optional[str] = ...) -> None: ...
