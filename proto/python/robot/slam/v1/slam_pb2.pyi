from robot.common.v1 import common_pb2 as _common_pb2
from google.protobuf.internal import containers as _containers
from google.protobuf.internal import enum_type_wrapper as _enum_type_wrapper
from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from collections.abc import Iterable as _Iterable, Mapping as _Mapping
from typing import ClassVar as _ClassVar, Optional as _Optional, Union as _Union

DESCRIPTOR: _descriptor.FileDescriptor

class TrackingStateCode(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    TRACKING_STATE_UNSPECIFIED: _ClassVar[TrackingStateCode]
    TRACKING_STATE_NOT_INITIALIZED: _ClassVar[TrackingStateCode]
    TRACKING_STATE_OK: _ClassVar[TrackingStateCode]
    TRACKING_STATE_LOST: _ClassVar[TrackingStateCode]
    TRACKING_STATE_RELOCALIZED: _ClassVar[TrackingStateCode]
TRACKING_STATE_UNSPECIFIED: TrackingStateCode
TRACKING_STATE_NOT_INITIALIZED: TrackingStateCode
TRACKING_STATE_OK: TrackingStateCode
TRACKING_STATE_LOST: TrackingStateCode
TRACKING_STATE_RELOCALIZED: TrackingStateCode

class VslamPose(_message.Message):
    __slots__ = ("header", "pose_map_camera", "pose_map_base", "pose2d_map_base", "state", "covariance")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    POSE_MAP_CAMERA_FIELD_NUMBER: _ClassVar[int]
    POSE_MAP_BASE_FIELD_NUMBER: _ClassVar[int]
    POSE2D_MAP_BASE_FIELD_NUMBER: _ClassVar[int]
    STATE_FIELD_NUMBER: _ClassVar[int]
    COVARIANCE_FIELD_NUMBER: _ClassVar[int]
    header: _common_pb2.Header
    pose_map_camera: _common_pb2.Pose
    pose_map_base: _common_pb2.Pose
    pose2d_map_base: _common_pb2.Pose2D
    state: TrackingStateCode
    covariance: _containers.RepeatedScalarFieldContainer[float]
    def __init__(self, header: _Optional[_Union[_common_pb2.Header, _Mapping]] = ..., pose_map_camera: _Optional[_Union[_common_pb2.Pose, _Mapping]] = ..., pose_map_base: _Optional[_Union[_common_pb2.Pose, _Mapping]] = ..., pose2d_map_base: _Optional[_Union[_common_pb2.Pose2D, _Mapping]] = ..., state: _Optional[_Union[TrackingStateCode, str]] = ..., covariance: _Optional[_Iterable[float]] = ...) -> None: ...

class TrackingState(_message.Message):
    __slots__ = ("header", "state", "associated_map_points", "inliers", "features", "keyframes", "map_points", "map_id", "frames_lost", "track_time", "matches", "relocalizations", "frames_skipped", "keyframe")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    STATE_FIELD_NUMBER: _ClassVar[int]
    ASSOCIATED_MAP_POINTS_FIELD_NUMBER: _ClassVar[int]
    INLIERS_FIELD_NUMBER: _ClassVar[int]
    FEATURES_FIELD_NUMBER: _ClassVar[int]
    KEYFRAMES_FIELD_NUMBER: _ClassVar[int]
    MAP_POINTS_FIELD_NUMBER: _ClassVar[int]
    MAP_ID_FIELD_NUMBER: _ClassVar[int]
    FRAMES_LOST_FIELD_NUMBER: _ClassVar[int]
    TRACK_TIME_FIELD_NUMBER: _ClassVar[int]
    MATCHES_FIELD_NUMBER: _ClassVar[int]
    RELOCALIZATIONS_FIELD_NUMBER: _ClassVar[int]
    FRAMES_SKIPPED_FIELD_NUMBER: _ClassVar[int]
    KEYFRAME_FIELD_NUMBER: _ClassVar[int]
    header: _common_pb2.Header
    state: TrackingStateCode
    associated_map_points: int
    inliers: int
    features: int
    keyframes: int
    map_points: int
    map_id: str
    frames_lost: int
    track_time: float
    matches: int
    relocalizations: int
    frames_skipped: int
    keyframe: bool
    def __init__(self, header: _Optional[_Union[_common_pb2.Header, _Mapping]] = ..., state: _Optional[_Union[TrackingStateCode, str]] = ..., associated_map_points: _Optional[int] = ..., inliers: _Optional[int] = ..., features: _Optional[int] = ..., keyframes: _Optional[int] = ..., map_points: _Optional[int] = ..., map_id: _Optional[str] = ..., frames_lost: _Optional[int] = ..., track_time: _Optional[float] = ..., matches: _Optional[int] = ..., relocalizations: _Optional[int] = ..., frames_skipped: _Optional[int] = ..., keyframe: _Optional[bool] = ...) -> None: ...

class MapPoints(_message.Message):
    __slots__ = ("header", "version", "ids", "positions", "normals", "min_distance", "max_distance", "n_visible", "n_found", "observations", "total", "descriptors", "levels", "visible_decayed", "found_decayed")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    VERSION_FIELD_NUMBER: _ClassVar[int]
    IDS_FIELD_NUMBER: _ClassVar[int]
    POSITIONS_FIELD_NUMBER: _ClassVar[int]
    NORMALS_FIELD_NUMBER: _ClassVar[int]
    MIN_DISTANCE_FIELD_NUMBER: _ClassVar[int]
    MAX_DISTANCE_FIELD_NUMBER: _ClassVar[int]
    N_VISIBLE_FIELD_NUMBER: _ClassVar[int]
    N_FOUND_FIELD_NUMBER: _ClassVar[int]
    OBSERVATIONS_FIELD_NUMBER: _ClassVar[int]
    TOTAL_FIELD_NUMBER: _ClassVar[int]
    DESCRIPTORS_FIELD_NUMBER: _ClassVar[int]
    LEVELS_FIELD_NUMBER: _ClassVar[int]
    VISIBLE_DECAYED_FIELD_NUMBER: _ClassVar[int]
    FOUND_DECAYED_FIELD_NUMBER: _ClassVar[int]
    header: _common_pb2.Header
    version: _common_pb2.MapVersion
    ids: _common_pb2.NdArray
    positions: _common_pb2.NdArray
    normals: _common_pb2.NdArray
    min_distance: _common_pb2.NdArray
    max_distance: _common_pb2.NdArray
    n_visible: _common_pb2.NdArray
    n_found: _common_pb2.NdArray
    observations: _common_pb2.NdArray
    total: int
    descriptors: _common_pb2.NdArray
    levels: _common_pb2.NdArray
    visible_decayed: _common_pb2.NdArray
    found_decayed: _common_pb2.NdArray
    def __init__(self, header: _Optional[_Union[_common_pb2.Header, _Mapping]] = ..., version: _Optional[_Union[_common_pb2.MapVersion, _Mapping]] = ..., ids: _Optional[_Union[_common_pb2.NdArray, _Mapping]] = ..., positions: _Optional[_Union[_common_pb2.NdArray, _Mapping]] = ..., normals: _Optional[_Union[_common_pb2.NdArray, _Mapping]] = ..., min_distance: _Optional[_Union[_common_pb2.NdArray, _Mapping]] = ..., max_distance: _Optional[_Union[_common_pb2.NdArray, _Mapping]] = ..., n_visible: _Optional[_Union[_common_pb2.NdArray, _Mapping]] = ..., n_found: _Optional[_Union[_common_pb2.NdArray, _Mapping]] = ..., observations: _Optional[_Union[_common_pb2.NdArray, _Mapping]] = ..., total: _Optional[int] = ..., descriptors: _Optional[_Union[_common_pb2.NdArray, _Mapping]] = ..., levels: _Optional[_Union[_common_pb2.NdArray, _Mapping]] = ..., visible_decayed: _Optional[_Union[_common_pb2.NdArray, _Mapping]] = ..., found_decayed: _Optional[_Union[_common_pb2.NdArray, _Mapping]] = ...) -> None: ...

class SaveMapRequest(_message.Message):
    __slots__ = ("header", "path")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    PATH_FIELD_NUMBER: _ClassVar[int]
    header: _common_pb2.Header
    path: str
    def __init__(self, header: _Optional[_Union[_common_pb2.Header, _Mapping]] = ..., path: _Optional[str] = ...) -> None: ...

class SaveMapReply(_message.Message):
    __slots__ = ("header", "ok", "message", "path", "map_id", "keyframes", "map_points")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    OK_FIELD_NUMBER: _ClassVar[int]
    MESSAGE_FIELD_NUMBER: _ClassVar[int]
    PATH_FIELD_NUMBER: _ClassVar[int]
    MAP_ID_FIELD_NUMBER: _ClassVar[int]
    KEYFRAMES_FIELD_NUMBER: _ClassVar[int]
    MAP_POINTS_FIELD_NUMBER: _ClassVar[int]
    header: _common_pb2.Header
    ok: bool
    message: str
    path: str
    map_id: str
    keyframes: int
    map_points: int
    def __init__(self, header: _Optional[_Union[_common_pb2.Header, _Mapping]] = ..., ok: _Optional[bool] = ..., message: _Optional[str] = ..., path: _Optional[str] = ..., map_id: _Optional[str] = ..., keyframes: _Optional[int] = ..., map_points: _Optional[int] = ...) -> None: ...
