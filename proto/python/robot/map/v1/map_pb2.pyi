from robot.common.v1 import common_pb2 as _common_pb2
from google.protobuf.internal import containers as _containers
from google.protobuf.internal import enum_type_wrapper as _enum_type_wrapper
from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from collections.abc import Iterable as _Iterable, Mapping as _Mapping
from typing import ClassVar as _ClassVar, Optional as _Optional, Union as _Union

DESCRIPTOR: _descriptor.FileDescriptor

class CellState(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    CELL_UNEXPLORED: _ClassVar[CellState]
    CELL_FREE: _ClassVar[CellState]
    CELL_OCCUPIED: _ClassVar[CellState]
    CELL_FRONTIER: _ClassVar[CellState]

class RawEvidence(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    RAW_NONE: _ClassVar[RawEvidence]
    RAW_DEPTH_OCCUPIED: _ClassVar[RawEvidence]
    RAW_IR_OCCUPIED: _ClassVar[RawEvidence]
    RAW_SLICE_OCCUPIED: _ClassVar[RawEvidence]
    RAW_DEPTH_FREE: _ClassVar[RawEvidence]
    RAW_IR_FREE: _ClassVar[RawEvidence]
    RAW_SLICE_FREE: _ClassVar[RawEvidence]
    RAW_SWEPT: _ClassVar[RawEvidence]
    RAW_PRIOR: _ClassVar[RawEvidence]
CELL_UNEXPLORED: CellState
CELL_FREE: CellState
CELL_OCCUPIED: CellState
CELL_FRONTIER: CellState
RAW_NONE: RawEvidence
RAW_DEPTH_OCCUPIED: RawEvidence
RAW_IR_OCCUPIED: RawEvidence
RAW_SLICE_OCCUPIED: RawEvidence
RAW_DEPTH_FREE: RawEvidence
RAW_IR_FREE: RawEvidence
RAW_SLICE_FREE: RawEvidence
RAW_SWEPT: RawEvidence
RAW_PRIOR: RawEvidence

class GridLayer(_message.Message):
    __slots__ = ("name", "data")
    NAME_FIELD_NUMBER: _ClassVar[int]
    DATA_FIELD_NUMBER: _ClassVar[int]
    name: str
    data: _common_pb2.NdArray
    def __init__(self, name: _Optional[str] = ..., data: _Optional[_Union[_common_pb2.NdArray, _Mapping]] = ...) -> None: ...

class GridPatch(_message.Message):
    __slots__ = ("layer", "row", "col", "data")
    LAYER_FIELD_NUMBER: _ClassVar[int]
    ROW_FIELD_NUMBER: _ClassVar[int]
    COL_FIELD_NUMBER: _ClassVar[int]
    DATA_FIELD_NUMBER: _ClassVar[int]
    layer: str
    row: int
    col: int
    data: _common_pb2.NdArray
    def __init__(self, layer: _Optional[str] = ..., row: _Optional[int] = ..., col: _Optional[int] = ..., data: _Optional[_Union[_common_pb2.NdArray, _Mapping]] = ...) -> None: ...

class OccupancyGrid(_message.Message):
    __slots__ = ("header", "version", "resolution", "width", "height", "origin", "layers", "patches", "thick_occupied_at", "cost_model", "source_map_id")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    VERSION_FIELD_NUMBER: _ClassVar[int]
    RESOLUTION_FIELD_NUMBER: _ClassVar[int]
    WIDTH_FIELD_NUMBER: _ClassVar[int]
    HEIGHT_FIELD_NUMBER: _ClassVar[int]
    ORIGIN_FIELD_NUMBER: _ClassVar[int]
    LAYERS_FIELD_NUMBER: _ClassVar[int]
    PATCHES_FIELD_NUMBER: _ClassVar[int]
    THICK_OCCUPIED_AT_FIELD_NUMBER: _ClassVar[int]
    COST_MODEL_FIELD_NUMBER: _ClassVar[int]
    SOURCE_MAP_ID_FIELD_NUMBER: _ClassVar[int]
    header: _common_pb2.Header
    version: _common_pb2.MapVersion
    resolution: float
    width: int
    height: int
    origin: _common_pb2.Pose2D
    layers: _containers.RepeatedCompositeFieldContainer[GridLayer]
    patches: _containers.RepeatedCompositeFieldContainer[GridPatch]
    thick_occupied_at: int
    cost_model: str
    source_map_id: str
    def __init__(self, header: _Optional[_Union[_common_pb2.Header, _Mapping]] = ..., version: _Optional[_Union[_common_pb2.MapVersion, _Mapping]] = ..., resolution: _Optional[float] = ..., width: _Optional[int] = ..., height: _Optional[int] = ..., origin: _Optional[_Union[_common_pb2.Pose2D, _Mapping]] = ..., layers: _Optional[_Iterable[_Union[GridLayer, _Mapping]]] = ..., patches: _Optional[_Iterable[_Union[GridPatch, _Mapping]]] = ..., thick_occupied_at: _Optional[int] = ..., cost_model: _Optional[str] = ..., source_map_id: _Optional[str] = ...) -> None: ...

class FrontierCluster(_message.Message):
    __slots__ = ("id", "centroid", "size_cells", "cells", "target", "reachable")
    ID_FIELD_NUMBER: _ClassVar[int]
    CENTROID_FIELD_NUMBER: _ClassVar[int]
    SIZE_CELLS_FIELD_NUMBER: _ClassVar[int]
    CELLS_FIELD_NUMBER: _ClassVar[int]
    TARGET_FIELD_NUMBER: _ClassVar[int]
    REACHABLE_FIELD_NUMBER: _ClassVar[int]
    id: int
    centroid: _common_pb2.Point2D
    size_cells: int
    cells: _common_pb2.NdArray
    target: _common_pb2.Point2D
    reachable: bool
    def __init__(self, id: _Optional[int] = ..., centroid: _Optional[_Union[_common_pb2.Point2D, _Mapping]] = ..., size_cells: _Optional[int] = ..., cells: _Optional[_Union[_common_pb2.NdArray, _Mapping]] = ..., target: _Optional[_Union[_common_pb2.Point2D, _Mapping]] = ..., reachable: _Optional[bool] = ...) -> None: ...

class FrontierClusters(_message.Message):
    __slots__ = ("header", "grid_version", "clusters", "map_id", "blacklisted")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    GRID_VERSION_FIELD_NUMBER: _ClassVar[int]
    CLUSTERS_FIELD_NUMBER: _ClassVar[int]
    MAP_ID_FIELD_NUMBER: _ClassVar[int]
    BLACKLISTED_FIELD_NUMBER: _ClassVar[int]
    header: _common_pb2.Header
    grid_version: int
    clusters: _containers.RepeatedCompositeFieldContainer[FrontierCluster]
    map_id: str
    blacklisted: int
    def __init__(self, header: _Optional[_Union[_common_pb2.Header, _Mapping]] = ..., grid_version: _Optional[int] = ..., clusters: _Optional[_Iterable[_Union[FrontierCluster, _Mapping]]] = ..., map_id: _Optional[str] = ..., blacklisted: _Optional[int] = ...) -> None: ...

class FrontierBlacklist(_message.Message):
    __slots__ = ("header", "points", "radius")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    POINTS_FIELD_NUMBER: _ClassVar[int]
    RADIUS_FIELD_NUMBER: _ClassVar[int]
    header: _common_pb2.Header
    points: _containers.RepeatedCompositeFieldContainer[_common_pb2.Point2D]
    radius: float
    def __init__(self, header: _Optional[_Union[_common_pb2.Header, _Mapping]] = ..., points: _Optional[_Iterable[_Union[_common_pb2.Point2D, _Mapping]]] = ..., radius: _Optional[float] = ...) -> None: ...
