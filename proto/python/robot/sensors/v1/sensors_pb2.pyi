from robot.common.v1 import common_pb2 as _common_pb2
from google.protobuf.internal import containers as _containers
from google.protobuf.internal import enum_type_wrapper as _enum_type_wrapper
from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from collections.abc import Iterable as _Iterable, Mapping as _Mapping
from typing import ClassVar as _ClassVar, Optional as _Optional, Union as _Union

DESCRIPTOR: _descriptor.FileDescriptor

class RangeStatus(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    RANGE_STATUS_UNSPECIFIED: _ClassVar[RangeStatus]
    RANGE_STATUS_OK: _ClassVar[RangeStatus]
    RANGE_STATUS_TOO_NEAR: _ClassVar[RangeStatus]
    RANGE_STATUS_TOO_FAR: _ClassVar[RangeStatus]
    RANGE_STATUS_INVALID: _ClassVar[RangeStatus]
RANGE_STATUS_UNSPECIFIED: RangeStatus
RANGE_STATUS_OK: RangeStatus
RANGE_STATUS_TOO_NEAR: RangeStatus
RANGE_STATUS_TOO_FAR: RangeStatus
RANGE_STATUS_INVALID: RangeStatus

class Image(_message.Message):
    __slots__ = ("width", "height", "encoding", "step", "data")
    WIDTH_FIELD_NUMBER: _ClassVar[int]
    HEIGHT_FIELD_NUMBER: _ClassVar[int]
    ENCODING_FIELD_NUMBER: _ClassVar[int]
    STEP_FIELD_NUMBER: _ClassVar[int]
    DATA_FIELD_NUMBER: _ClassVar[int]
    width: int
    height: int
    encoding: str
    step: int
    data: bytes
    def __init__(self, width: _Optional[int] = ..., height: _Optional[int] = ..., encoding: _Optional[str] = ..., step: _Optional[int] = ..., data: _Optional[bytes] = ...) -> None: ...

class RawRgbdFrame(_message.Message):
    __slots__ = ("header", "device_time", "color", "depth", "depth_unit_m", "depth_registered", "device")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    DEVICE_TIME_FIELD_NUMBER: _ClassVar[int]
    COLOR_FIELD_NUMBER: _ClassVar[int]
    DEPTH_FIELD_NUMBER: _ClassVar[int]
    DEPTH_UNIT_M_FIELD_NUMBER: _ClassVar[int]
    DEPTH_REGISTERED_FIELD_NUMBER: _ClassVar[int]
    DEVICE_FIELD_NUMBER: _ClassVar[int]
    header: _common_pb2.Header
    device_time: float
    color: Image
    depth: Image
    depth_unit_m: float
    depth_registered: bool
    device: str
    def __init__(self, header: _Optional[_Union[_common_pb2.Header, _Mapping]] = ..., device_time: _Optional[float] = ..., color: _Optional[_Union[Image, _Mapping]] = ..., depth: _Optional[_Union[Image, _Mapping]] = ..., depth_unit_m: _Optional[float] = ..., depth_registered: _Optional[bool] = ..., device: _Optional[str] = ...) -> None: ...

class RgbdFrame(_message.Message):
    __slots__ = ("header", "color", "depth", "depth_scale")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    COLOR_FIELD_NUMBER: _ClassVar[int]
    DEPTH_FIELD_NUMBER: _ClassVar[int]
    DEPTH_SCALE_FIELD_NUMBER: _ClassVar[int]
    header: _common_pb2.Header
    color: Image
    depth: Image
    depth_scale: float
    def __init__(self, header: _Optional[_Union[_common_pb2.Header, _Mapping]] = ..., color: _Optional[_Union[Image, _Mapping]] = ..., depth: _Optional[_Union[Image, _Mapping]] = ..., depth_scale: _Optional[float] = ...) -> None: ...

class CameraInfo(_message.Message):
    __slots__ = ("header", "width", "height", "fx", "fy", "cx", "cy", "distortion_model", "distortion", "depth_scale", "depth_min", "depth_max", "pose_base_camera")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    WIDTH_FIELD_NUMBER: _ClassVar[int]
    HEIGHT_FIELD_NUMBER: _ClassVar[int]
    FX_FIELD_NUMBER: _ClassVar[int]
    FY_FIELD_NUMBER: _ClassVar[int]
    CX_FIELD_NUMBER: _ClassVar[int]
    CY_FIELD_NUMBER: _ClassVar[int]
    DISTORTION_MODEL_FIELD_NUMBER: _ClassVar[int]
    DISTORTION_FIELD_NUMBER: _ClassVar[int]
    DEPTH_SCALE_FIELD_NUMBER: _ClassVar[int]
    DEPTH_MIN_FIELD_NUMBER: _ClassVar[int]
    DEPTH_MAX_FIELD_NUMBER: _ClassVar[int]
    POSE_BASE_CAMERA_FIELD_NUMBER: _ClassVar[int]
    header: _common_pb2.Header
    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    distortion_model: str
    distortion: _containers.RepeatedScalarFieldContainer[float]
    depth_scale: float
    depth_min: float
    depth_max: float
    pose_base_camera: _common_pb2.Pose
    def __init__(self, header: _Optional[_Union[_common_pb2.Header, _Mapping]] = ..., width: _Optional[int] = ..., height: _Optional[int] = ..., fx: _Optional[float] = ..., fy: _Optional[float] = ..., cx: _Optional[float] = ..., cy: _Optional[float] = ..., distortion_model: _Optional[str] = ..., distortion: _Optional[_Iterable[float]] = ..., depth_scale: _Optional[float] = ..., depth_min: _Optional[float] = ..., depth_max: _Optional[float] = ..., pose_base_camera: _Optional[_Union[_common_pb2.Pose, _Mapping]] = ...) -> None: ...

class IrRange(_message.Message):
    __slots__ = ("name", "model", "adc", "voltage", "status", "range", "range_filtered", "variance", "min_range", "max_range")
    NAME_FIELD_NUMBER: _ClassVar[int]
    MODEL_FIELD_NUMBER: _ClassVar[int]
    ADC_FIELD_NUMBER: _ClassVar[int]
    VOLTAGE_FIELD_NUMBER: _ClassVar[int]
    STATUS_FIELD_NUMBER: _ClassVar[int]
    RANGE_FIELD_NUMBER: _ClassVar[int]
    RANGE_FILTERED_FIELD_NUMBER: _ClassVar[int]
    VARIANCE_FIELD_NUMBER: _ClassVar[int]
    MIN_RANGE_FIELD_NUMBER: _ClassVar[int]
    MAX_RANGE_FIELD_NUMBER: _ClassVar[int]
    name: str
    model: str
    adc: int
    voltage: float
    status: RangeStatus
    range: float
    range_filtered: float
    variance: float
    min_range: float
    max_range: float
    def __init__(self, name: _Optional[str] = ..., model: _Optional[str] = ..., adc: _Optional[int] = ..., voltage: _Optional[float] = ..., status: _Optional[_Union[RangeStatus, str]] = ..., range: _Optional[float] = ..., range_filtered: _Optional[float] = ..., variance: _Optional[float] = ..., min_range: _Optional[float] = ..., max_range: _Optional[float] = ...) -> None: ...

class IrRanges(_message.Message):
    __slots__ = ("header", "ranges")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    RANGES_FIELD_NUMBER: _ClassVar[int]
    header: _common_pb2.Header
    ranges: _containers.RepeatedCompositeFieldContainer[IrRange]
    def __init__(self, header: _Optional[_Union[_common_pb2.Header, _Mapping]] = ..., ranges: _Optional[_Iterable[_Union[IrRange, _Mapping]]] = ...) -> None: ...

class Imu(_message.Message):
    __slots__ = ("header", "angular_velocity", "linear_acceleration", "tilt", "present", "temperature")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    ANGULAR_VELOCITY_FIELD_NUMBER: _ClassVar[int]
    LINEAR_ACCELERATION_FIELD_NUMBER: _ClassVar[int]
    TILT_FIELD_NUMBER: _ClassVar[int]
    PRESENT_FIELD_NUMBER: _ClassVar[int]
    TEMPERATURE_FIELD_NUMBER: _ClassVar[int]
    header: _common_pb2.Header
    angular_velocity: _common_pb2.Vector3
    linear_acceleration: _common_pb2.Vector3
    tilt: float
    present: bool
    temperature: float
    def __init__(self, header: _Optional[_Union[_common_pb2.Header, _Mapping]] = ..., angular_velocity: _Optional[_Union[_common_pb2.Vector3, _Mapping]] = ..., linear_acceleration: _Optional[_Union[_common_pb2.Vector3, _Mapping]] = ..., tilt: _Optional[float] = ..., present: _Optional[bool] = ..., temperature: _Optional[float] = ...) -> None: ...
