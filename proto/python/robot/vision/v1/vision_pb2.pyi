import datetime

from google.protobuf import timestamp_pb2 as _timestamp_pb2
from robot.common.v1 import common_pb2 as _common_pb2
from robot.sensors.v1 import sensors_pb2 as _sensors_pb2
from google.protobuf.internal import containers as _containers
from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from collections.abc import Iterable as _Iterable, Mapping as _Mapping
from typing import ClassVar as _ClassVar, Optional as _Optional, Union as _Union

DESCRIPTOR: _descriptor.FileDescriptor

class ClassProbability(_message.Message):
    __slots__ = ("label", "probability")
    LABEL_FIELD_NUMBER: _ClassVar[int]
    PROBABILITY_FIELD_NUMBER: _ClassVar[int]
    label: str
    probability: float
    def __init__(self, label: _Optional[str] = ..., probability: _Optional[float] = ...) -> None: ...

class Detection(_message.Message):
    __slots__ = ("id", "shape", "colour", "label", "probability", "shape_probabilities", "colour_probabilities", "bbox_x", "bbox_y", "bbox_width", "bbox_height", "position_map", "position_base", "seen_from", "hollow", "hollow_probability", "position_covariance", "in_map", "track_id", "range", "depth_points", "depth_coverage", "partial", "contour")
    ID_FIELD_NUMBER: _ClassVar[int]
    SHAPE_FIELD_NUMBER: _ClassVar[int]
    COLOUR_FIELD_NUMBER: _ClassVar[int]
    LABEL_FIELD_NUMBER: _ClassVar[int]
    PROBABILITY_FIELD_NUMBER: _ClassVar[int]
    SHAPE_PROBABILITIES_FIELD_NUMBER: _ClassVar[int]
    COLOUR_PROBABILITIES_FIELD_NUMBER: _ClassVar[int]
    BBOX_X_FIELD_NUMBER: _ClassVar[int]
    BBOX_Y_FIELD_NUMBER: _ClassVar[int]
    BBOX_WIDTH_FIELD_NUMBER: _ClassVar[int]
    BBOX_HEIGHT_FIELD_NUMBER: _ClassVar[int]
    POSITION_MAP_FIELD_NUMBER: _ClassVar[int]
    POSITION_BASE_FIELD_NUMBER: _ClassVar[int]
    SEEN_FROM_FIELD_NUMBER: _ClassVar[int]
    HOLLOW_FIELD_NUMBER: _ClassVar[int]
    HOLLOW_PROBABILITY_FIELD_NUMBER: _ClassVar[int]
    POSITION_COVARIANCE_FIELD_NUMBER: _ClassVar[int]
    IN_MAP_FIELD_NUMBER: _ClassVar[int]
    TRACK_ID_FIELD_NUMBER: _ClassVar[int]
    RANGE_FIELD_NUMBER: _ClassVar[int]
    DEPTH_POINTS_FIELD_NUMBER: _ClassVar[int]
    DEPTH_COVERAGE_FIELD_NUMBER: _ClassVar[int]
    PARTIAL_FIELD_NUMBER: _ClassVar[int]
    CONTOUR_FIELD_NUMBER: _ClassVar[int]
    id: int
    shape: str
    colour: str
    label: str
    probability: float
    shape_probabilities: _containers.RepeatedCompositeFieldContainer[ClassProbability]
    colour_probabilities: _containers.RepeatedCompositeFieldContainer[ClassProbability]
    bbox_x: int
    bbox_y: int
    bbox_width: int
    bbox_height: int
    position_map: _common_pb2.Vector3
    position_base: _common_pb2.Vector3
    seen_from: _common_pb2.Pose2D
    hollow: bool
    hollow_probability: float
    position_covariance: _containers.RepeatedScalarFieldContainer[float]
    in_map: bool
    track_id: int
    range: float
    depth_points: int
    depth_coverage: float
    partial: bool
    contour: _containers.RepeatedScalarFieldContainer[int]
    def __init__(self, id: _Optional[int] = ..., shape: _Optional[str] = ..., colour: _Optional[str] = ..., label: _Optional[str] = ..., probability: _Optional[float] = ..., shape_probabilities: _Optional[_Iterable[_Union[ClassProbability, _Mapping]]] = ..., colour_probabilities: _Optional[_Iterable[_Union[ClassProbability, _Mapping]]] = ..., bbox_x: _Optional[int] = ..., bbox_y: _Optional[int] = ..., bbox_width: _Optional[int] = ..., bbox_height: _Optional[int] = ..., position_map: _Optional[_Union[_common_pb2.Vector3, _Mapping]] = ..., position_base: _Optional[_Union[_common_pb2.Vector3, _Mapping]] = ..., seen_from: _Optional[_Union[_common_pb2.Pose2D, _Mapping]] = ..., hollow: _Optional[bool] = ..., hollow_probability: _Optional[float] = ..., position_covariance: _Optional[_Iterable[float]] = ..., in_map: _Optional[bool] = ..., track_id: _Optional[int] = ..., range: _Optional[float] = ..., depth_points: _Optional[int] = ..., depth_coverage: _Optional[float] = ..., partial: _Optional[bool] = ..., contour: _Optional[_Iterable[int]] = ...) -> None: ...

class Detections(_message.Message):
    __slots__ = ("header", "detections", "frame_seq", "status", "reason", "process_time")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    DETECTIONS_FIELD_NUMBER: _ClassVar[int]
    FRAME_SEQ_FIELD_NUMBER: _ClassVar[int]
    STATUS_FIELD_NUMBER: _ClassVar[int]
    REASON_FIELD_NUMBER: _ClassVar[int]
    PROCESS_TIME_FIELD_NUMBER: _ClassVar[int]
    header: _common_pb2.Header
    detections: _containers.RepeatedCompositeFieldContainer[Detection]
    frame_seq: int
    status: str
    reason: str
    process_time: float
    def __init__(self, header: _Optional[_Union[_common_pb2.Header, _Mapping]] = ..., detections: _Optional[_Iterable[_Union[Detection, _Mapping]]] = ..., frame_seq: _Optional[int] = ..., status: _Optional[str] = ..., reason: _Optional[str] = ..., process_time: _Optional[float] = ...) -> None: ...

class TrackedObject(_message.Message):
    __slots__ = ("id", "label", "colour", "shape", "hollow", "probability", "colour_probabilities", "shape_probabilities", "hollow_probability", "position_map", "position_covariance", "position_sigma", "first_seen_from", "first_seen", "last_seen_from", "last_seen", "sightings", "confirmed")
    ID_FIELD_NUMBER: _ClassVar[int]
    LABEL_FIELD_NUMBER: _ClassVar[int]
    COLOUR_FIELD_NUMBER: _ClassVar[int]
    SHAPE_FIELD_NUMBER: _ClassVar[int]
    HOLLOW_FIELD_NUMBER: _ClassVar[int]
    PROBABILITY_FIELD_NUMBER: _ClassVar[int]
    COLOUR_PROBABILITIES_FIELD_NUMBER: _ClassVar[int]
    SHAPE_PROBABILITIES_FIELD_NUMBER: _ClassVar[int]
    HOLLOW_PROBABILITY_FIELD_NUMBER: _ClassVar[int]
    POSITION_MAP_FIELD_NUMBER: _ClassVar[int]
    POSITION_COVARIANCE_FIELD_NUMBER: _ClassVar[int]
    POSITION_SIGMA_FIELD_NUMBER: _ClassVar[int]
    FIRST_SEEN_FROM_FIELD_NUMBER: _ClassVar[int]
    FIRST_SEEN_FIELD_NUMBER: _ClassVar[int]
    LAST_SEEN_FROM_FIELD_NUMBER: _ClassVar[int]
    LAST_SEEN_FIELD_NUMBER: _ClassVar[int]
    SIGHTINGS_FIELD_NUMBER: _ClassVar[int]
    CONFIRMED_FIELD_NUMBER: _ClassVar[int]
    id: int
    label: str
    colour: str
    shape: str
    hollow: bool
    probability: float
    colour_probabilities: _containers.RepeatedCompositeFieldContainer[ClassProbability]
    shape_probabilities: _containers.RepeatedCompositeFieldContainer[ClassProbability]
    hollow_probability: float
    position_map: _common_pb2.Vector3
    position_covariance: _containers.RepeatedScalarFieldContainer[float]
    position_sigma: float
    first_seen_from: _common_pb2.Pose2D
    first_seen: _timestamp_pb2.Timestamp
    last_seen_from: _common_pb2.Pose2D
    last_seen: _timestamp_pb2.Timestamp
    sightings: int
    confirmed: bool
    def __init__(self, id: _Optional[int] = ..., label: _Optional[str] = ..., colour: _Optional[str] = ..., shape: _Optional[str] = ..., hollow: _Optional[bool] = ..., probability: _Optional[float] = ..., colour_probabilities: _Optional[_Iterable[_Union[ClassProbability, _Mapping]]] = ..., shape_probabilities: _Optional[_Iterable[_Union[ClassProbability, _Mapping]]] = ..., hollow_probability: _Optional[float] = ..., position_map: _Optional[_Union[_common_pb2.Vector3, _Mapping]] = ..., position_covariance: _Optional[_Iterable[float]] = ..., position_sigma: _Optional[float] = ..., first_seen_from: _Optional[_Union[_common_pb2.Pose2D, _Mapping]] = ..., first_seen: _Optional[_Union[datetime.datetime, _timestamp_pb2.Timestamp, _Mapping]] = ..., last_seen_from: _Optional[_Union[_common_pb2.Pose2D, _Mapping]] = ..., last_seen: _Optional[_Union[datetime.datetime, _timestamp_pb2.Timestamp, _Mapping]] = ..., sightings: _Optional[int] = ..., confirmed: _Optional[bool] = ...) -> None: ...

class TrackedObjects(_message.Message):
    __slots__ = ("header", "objects", "frame_seq")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    OBJECTS_FIELD_NUMBER: _ClassVar[int]
    FRAME_SEQ_FIELD_NUMBER: _ClassVar[int]
    header: _common_pb2.Header
    objects: _containers.RepeatedCompositeFieldContainer[TrackedObject]
    frame_seq: int
    def __init__(self, header: _Optional[_Union[_common_pb2.Header, _Mapping]] = ..., objects: _Optional[_Iterable[_Union[TrackedObject, _Mapping]]] = ..., frame_seq: _Optional[int] = ...) -> None: ...

class DebugImageRequest(_message.Message):
    __slots__ = ("header",)
    HEADER_FIELD_NUMBER: _ClassVar[int]
    header: _common_pb2.Header
    def __init__(self, header: _Optional[_Union[_common_pb2.Header, _Mapping]] = ...) -> None: ...

class DebugImage(_message.Message):
    __slots__ = ("header", "ok", "message", "image", "frame_seq")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    OK_FIELD_NUMBER: _ClassVar[int]
    MESSAGE_FIELD_NUMBER: _ClassVar[int]
    IMAGE_FIELD_NUMBER: _ClassVar[int]
    FRAME_SEQ_FIELD_NUMBER: _ClassVar[int]
    header: _common_pb2.Header
    ok: bool
    message: str
    image: _sensors_pb2.Image
    frame_seq: int
    def __init__(self, header: _Optional[_Union[_common_pb2.Header, _Mapping]] = ..., ok: _Optional[bool] = ..., message: _Optional[str] = ..., image: _Optional[_Union[_sensors_pb2.Image, _Mapping]] = ..., frame_seq: _Optional[int] = ...) -> None: ...
