from robot.common.v1 import common_pb2 as _common_pb2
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
    __slots__ = ("id", "shape", "colour", "label", "probability", "shape_probabilities", "colour_probabilities", "bbox_x", "bbox_y", "bbox_width", "bbox_height", "position_map", "position_base", "seen_from")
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
    def __init__(self, id: _Optional[int] = ..., shape: _Optional[str] = ..., colour: _Optional[str] = ..., label: _Optional[str] = ..., probability: _Optional[float] = ..., shape_probabilities: _Optional[_Iterable[_Union[ClassProbability, _Mapping]]] = ..., colour_probabilities: _Optional[_Iterable[_Union[ClassProbability, _Mapping]]] = ..., bbox_x: _Optional[int] = ..., bbox_y: _Optional[int] = ..., bbox_width: _Optional[int] = ..., bbox_height: _Optional[int] = ..., position_map: _Optional[_Union[_common_pb2.Vector3, _Mapping]] = ..., position_base: _Optional[_Union[_common_pb2.Vector3, _Mapping]] = ..., seen_from: _Optional[_Union[_common_pb2.Pose2D, _Mapping]] = ...) -> None: ...

class Detections(_message.Message):
    __slots__ = ("header", "detections", "frame_seq")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    DETECTIONS_FIELD_NUMBER: _ClassVar[int]
    FRAME_SEQ_FIELD_NUMBER: _ClassVar[int]
    header: _common_pb2.Header
    detections: _containers.RepeatedCompositeFieldContainer[Detection]
    frame_seq: int
    def __init__(self, header: _Optional[_Union[_common_pb2.Header, _Mapping]] = ..., detections: _Optional[_Iterable[_Union[Detection, _Mapping]]] = ..., frame_seq: _Optional[int] = ...) -> None: ...
