from robot.common.v1 import common_pb2 as _common_pb2
from google.protobuf.internal import containers as _containers
from google.protobuf.internal import enum_type_wrapper as _enum_type_wrapper
from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from collections.abc import Iterable as _Iterable, Mapping as _Mapping
from typing import ClassVar as _ClassVar, Optional as _Optional, Union as _Union

DESCRIPTOR: _descriptor.FileDescriptor

class PlanError(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    PLAN_ERROR_UNSPECIFIED: _ClassVar[PlanError]
    PLAN_OK: _ClassVar[PlanError]
    PLAN_PARTIAL: _ClassVar[PlanError]
    PLAN_START_OCCUPIED: _ClassVar[PlanError]
    PLAN_GOAL_OCCUPIED: _ClassVar[PlanError]
    PLAN_NO_VALID_PATH: _ClassVar[PlanError]
    PLAN_TIMEOUT: _ClassVar[PlanError]
    PLAN_INVALID_REQUEST: _ClassVar[PlanError]
    PLAN_NO_MAP: _ClassVar[PlanError]
    PLAN_START_LOW_FEATURES: _ClassVar[PlanError]
    PLAN_INTERNAL_ERROR: _ClassVar[PlanError]

class Motion(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    MOTION_UNSPECIFIED: _ClassVar[Motion]
    MOTION_START: _ClassVar[Motion]
    MOTION_TURN: _ClassVar[Motion]
    MOTION_FORWARD: _ClassVar[Motion]
    MOTION_BACKWARD: _ClassVar[Motion]

class RouteTarget(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    ROUTE_TARGET_UNSPECIFIED: _ClassVar[RouteTarget]
    ROUTE_TARGET_POINT: _ClassVar[RouteTarget]
    ROUTE_TARGET_UNKNOWN: _ClassVar[RouteTarget]
PLAN_ERROR_UNSPECIFIED: PlanError
PLAN_OK: PlanError
PLAN_PARTIAL: PlanError
PLAN_START_OCCUPIED: PlanError
PLAN_GOAL_OCCUPIED: PlanError
PLAN_NO_VALID_PATH: PlanError
PLAN_TIMEOUT: PlanError
PLAN_INVALID_REQUEST: PlanError
PLAN_NO_MAP: PlanError
PLAN_START_LOW_FEATURES: PlanError
PLAN_INTERNAL_ERROR: PlanError
MOTION_UNSPECIFIED: Motion
MOTION_START: Motion
MOTION_TURN: Motion
MOTION_FORWARD: Motion
MOTION_BACKWARD: Motion
ROUTE_TARGET_UNSPECIFIED: RouteTarget
ROUTE_TARGET_POINT: RouteTarget
ROUTE_TARGET_UNKNOWN: RouteTarget

class PathState(_message.Message):
    __slots__ = ("pose", "predicted_map_points", "clearance", "cost", "motion", "turn", "segment_min_map_points")
    POSE_FIELD_NUMBER: _ClassVar[int]
    PREDICTED_MAP_POINTS_FIELD_NUMBER: _ClassVar[int]
    CLEARANCE_FIELD_NUMBER: _ClassVar[int]
    COST_FIELD_NUMBER: _ClassVar[int]
    MOTION_FIELD_NUMBER: _ClassVar[int]
    TURN_FIELD_NUMBER: _ClassVar[int]
    SEGMENT_MIN_MAP_POINTS_FIELD_NUMBER: _ClassVar[int]
    pose: _common_pb2.Pose2D
    predicted_map_points: int
    clearance: float
    cost: int
    motion: Motion
    turn: float
    segment_min_map_points: int
    def __init__(self, pose: _Optional[_Union[_common_pb2.Pose2D, _Mapping]] = ..., predicted_map_points: _Optional[int] = ..., clearance: _Optional[float] = ..., cost: _Optional[int] = ..., motion: _Optional[_Union[Motion, str]] = ..., turn: _Optional[float] = ..., segment_min_map_points: _Optional[int] = ...) -> None: ...

class Path(_message.Message):
    __slots__ = ("header", "states", "length", "reaches_goal", "rotation", "distance_to_goal", "min_map_points", "check_step", "check_angle_step")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    STATES_FIELD_NUMBER: _ClassVar[int]
    LENGTH_FIELD_NUMBER: _ClassVar[int]
    REACHES_GOAL_FIELD_NUMBER: _ClassVar[int]
    ROTATION_FIELD_NUMBER: _ClassVar[int]
    DISTANCE_TO_GOAL_FIELD_NUMBER: _ClassVar[int]
    MIN_MAP_POINTS_FIELD_NUMBER: _ClassVar[int]
    CHECK_STEP_FIELD_NUMBER: _ClassVar[int]
    CHECK_ANGLE_STEP_FIELD_NUMBER: _ClassVar[int]
    header: _common_pb2.Header
    states: _containers.RepeatedCompositeFieldContainer[PathState]
    length: float
    reaches_goal: bool
    rotation: float
    distance_to_goal: float
    min_map_points: int
    check_step: float
    check_angle_step: float
    def __init__(self, header: _Optional[_Union[_common_pb2.Header, _Mapping]] = ..., states: _Optional[_Iterable[_Union[PathState, _Mapping]]] = ..., length: _Optional[float] = ..., reaches_goal: _Optional[bool] = ..., rotation: _Optional[float] = ..., distance_to_goal: _Optional[float] = ..., min_map_points: _Optional[int] = ..., check_step: _Optional[float] = ..., check_angle_step: _Optional[float] = ...) -> None: ...

class FeatureConstraint(_message.Message):
    __slots__ = ("min_map_points",)
    MIN_MAP_POINTS_FIELD_NUMBER: _ClassVar[int]
    min_map_points: int
    def __init__(self, min_map_points: _Optional[int] = ...) -> None: ...

class PlanRequest(_message.Message):
    __slots__ = ("header", "id", "start", "goal", "tolerance_xy", "tolerance_theta", "constraint", "planner", "time_budget", "iteration_budget", "seed", "allow_partial", "min_grid_version", "min_map_points_version", "prefer_optimistic_route", "route_places")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    ID_FIELD_NUMBER: _ClassVar[int]
    START_FIELD_NUMBER: _ClassVar[int]
    GOAL_FIELD_NUMBER: _ClassVar[int]
    TOLERANCE_XY_FIELD_NUMBER: _ClassVar[int]
    TOLERANCE_THETA_FIELD_NUMBER: _ClassVar[int]
    CONSTRAINT_FIELD_NUMBER: _ClassVar[int]
    PLANNER_FIELD_NUMBER: _ClassVar[int]
    TIME_BUDGET_FIELD_NUMBER: _ClassVar[int]
    ITERATION_BUDGET_FIELD_NUMBER: _ClassVar[int]
    SEED_FIELD_NUMBER: _ClassVar[int]
    ALLOW_PARTIAL_FIELD_NUMBER: _ClassVar[int]
    MIN_GRID_VERSION_FIELD_NUMBER: _ClassVar[int]
    MIN_MAP_POINTS_VERSION_FIELD_NUMBER: _ClassVar[int]
    PREFER_OPTIMISTIC_ROUTE_FIELD_NUMBER: _ClassVar[int]
    ROUTE_PLACES_FIELD_NUMBER: _ClassVar[int]
    header: _common_pb2.Header
    id: str
    start: _common_pb2.Pose2D
    goal: _common_pb2.Pose2D
    tolerance_xy: float
    tolerance_theta: float
    constraint: FeatureConstraint
    planner: str
    time_budget: float
    iteration_budget: int
    seed: int
    allow_partial: bool
    min_grid_version: int
    min_map_points_version: int
    prefer_optimistic_route: bool
    route_places: _containers.RepeatedCompositeFieldContainer[_common_pb2.Point2D]
    def __init__(self, header: _Optional[_Union[_common_pb2.Header, _Mapping]] = ..., id: _Optional[str] = ..., start: _Optional[_Union[_common_pb2.Pose2D, _Mapping]] = ..., goal: _Optional[_Union[_common_pb2.Pose2D, _Mapping]] = ..., tolerance_xy: _Optional[float] = ..., tolerance_theta: _Optional[float] = ..., constraint: _Optional[_Union[FeatureConstraint, _Mapping]] = ..., planner: _Optional[str] = ..., time_budget: _Optional[float] = ..., iteration_budget: _Optional[int] = ..., seed: _Optional[int] = ..., allow_partial: _Optional[bool] = ..., min_grid_version: _Optional[int] = ..., min_map_points_version: _Optional[int] = ..., prefer_optimistic_route: _Optional[bool] = ..., route_places: _Optional[_Iterable[_Union[_common_pb2.Point2D, _Mapping]]] = ...) -> None: ...

class PlanReply(_message.Message):
    __slots__ = ("header", "id", "error", "message", "path", "planning_time", "iterations", "first_solution_time", "map_id", "grid_version", "map_points_version", "route_from_start", "route_from_end", "route_place_distances")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    ID_FIELD_NUMBER: _ClassVar[int]
    ERROR_FIELD_NUMBER: _ClassVar[int]
    MESSAGE_FIELD_NUMBER: _ClassVar[int]
    PATH_FIELD_NUMBER: _ClassVar[int]
    PLANNING_TIME_FIELD_NUMBER: _ClassVar[int]
    ITERATIONS_FIELD_NUMBER: _ClassVar[int]
    FIRST_SOLUTION_TIME_FIELD_NUMBER: _ClassVar[int]
    MAP_ID_FIELD_NUMBER: _ClassVar[int]
    GRID_VERSION_FIELD_NUMBER: _ClassVar[int]
    MAP_POINTS_VERSION_FIELD_NUMBER: _ClassVar[int]
    ROUTE_FROM_START_FIELD_NUMBER: _ClassVar[int]
    ROUTE_FROM_END_FIELD_NUMBER: _ClassVar[int]
    ROUTE_PLACE_DISTANCES_FIELD_NUMBER: _ClassVar[int]
    header: _common_pb2.Header
    id: str
    error: PlanError
    message: str
    path: Path
    planning_time: float
    iterations: int
    first_solution_time: float
    map_id: str
    grid_version: int
    map_points_version: int
    route_from_start: OptimisticRoute
    route_from_end: OptimisticRoute
    route_place_distances: _containers.RepeatedScalarFieldContainer[float]
    def __init__(self, header: _Optional[_Union[_common_pb2.Header, _Mapping]] = ..., id: _Optional[str] = ..., error: _Optional[_Union[PlanError, str]] = ..., message: _Optional[str] = ..., path: _Optional[_Union[Path, _Mapping]] = ..., planning_time: _Optional[float] = ..., iterations: _Optional[int] = ..., first_solution_time: _Optional[float] = ..., map_id: _Optional[str] = ..., grid_version: _Optional[int] = ..., map_points_version: _Optional[int] = ..., route_from_start: _Optional[_Union[OptimisticRoute, _Mapping]] = ..., route_from_end: _Optional[_Union[OptimisticRoute, _Mapping]] = ..., route_place_distances: _Optional[_Iterable[float]] = ...) -> None: ...

class OptimisticRoute(_message.Message):
    __slots__ = ("distance_to_goal", "entry")
    DISTANCE_TO_GOAL_FIELD_NUMBER: _ClassVar[int]
    ENTRY_FIELD_NUMBER: _ClassVar[int]
    distance_to_goal: float
    entry: _common_pb2.Point2D
    def __init__(self, distance_to_goal: _Optional[float] = ..., entry: _Optional[_Union[_common_pb2.Point2D, _Mapping]] = ...) -> None: ...

class RouteRequest(_message.Message):
    __slots__ = ("header", "id", "start", "goal", "target", "tolerance_xy")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    ID_FIELD_NUMBER: _ClassVar[int]
    START_FIELD_NUMBER: _ClassVar[int]
    GOAL_FIELD_NUMBER: _ClassVar[int]
    TARGET_FIELD_NUMBER: _ClassVar[int]
    TOLERANCE_XY_FIELD_NUMBER: _ClassVar[int]
    header: _common_pb2.Header
    id: str
    start: _common_pb2.Pose2D
    goal: _common_pb2.Point2D
    target: RouteTarget
    tolerance_xy: float
    def __init__(self, header: _Optional[_Union[_common_pb2.Header, _Mapping]] = ..., id: _Optional[str] = ..., start: _Optional[_Union[_common_pb2.Pose2D, _Mapping]] = ..., goal: _Optional[_Union[_common_pb2.Point2D, _Mapping]] = ..., target: _Optional[_Union[RouteTarget, str]] = ..., tolerance_xy: _Optional[float] = ...) -> None: ...

class RouteReply(_message.Message):
    __slots__ = ("header", "id", "error", "message", "path")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    ID_FIELD_NUMBER: _ClassVar[int]
    ERROR_FIELD_NUMBER: _ClassVar[int]
    MESSAGE_FIELD_NUMBER: _ClassVar[int]
    PATH_FIELD_NUMBER: _ClassVar[int]
    header: _common_pb2.Header
    id: str
    error: PlanError
    message: str
    path: Path
    def __init__(self, header: _Optional[_Union[_common_pb2.Header, _Mapping]] = ..., id: _Optional[str] = ..., error: _Optional[_Union[PlanError, str]] = ..., message: _Optional[str] = ..., path: _Optional[_Union[Path, _Mapping]] = ...) -> None: ...

class TspRequest(_message.Message):
    __slots__ = ("header", "id", "points", "distances", "solver", "start_index", "return_to_start", "use_grid", "seed")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    ID_FIELD_NUMBER: _ClassVar[int]
    POINTS_FIELD_NUMBER: _ClassVar[int]
    DISTANCES_FIELD_NUMBER: _ClassVar[int]
    SOLVER_FIELD_NUMBER: _ClassVar[int]
    START_INDEX_FIELD_NUMBER: _ClassVar[int]
    RETURN_TO_START_FIELD_NUMBER: _ClassVar[int]
    USE_GRID_FIELD_NUMBER: _ClassVar[int]
    SEED_FIELD_NUMBER: _ClassVar[int]
    header: _common_pb2.Header
    id: str
    points: _containers.RepeatedCompositeFieldContainer[_common_pb2.Point2D]
    distances: _common_pb2.NdArray
    solver: str
    start_index: int
    return_to_start: bool
    use_grid: bool
    seed: int
    def __init__(self, header: _Optional[_Union[_common_pb2.Header, _Mapping]] = ..., id: _Optional[str] = ..., points: _Optional[_Iterable[_Union[_common_pb2.Point2D, _Mapping]]] = ..., distances: _Optional[_Union[_common_pb2.NdArray, _Mapping]] = ..., solver: _Optional[str] = ..., start_index: _Optional[int] = ..., return_to_start: _Optional[bool] = ..., use_grid: _Optional[bool] = ..., seed: _Optional[int] = ...) -> None: ...

class TspReply(_message.Message):
    __slots__ = ("header", "id", "error", "message", "order", "length", "solver", "optimal")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    ID_FIELD_NUMBER: _ClassVar[int]
    ERROR_FIELD_NUMBER: _ClassVar[int]
    MESSAGE_FIELD_NUMBER: _ClassVar[int]
    ORDER_FIELD_NUMBER: _ClassVar[int]
    LENGTH_FIELD_NUMBER: _ClassVar[int]
    SOLVER_FIELD_NUMBER: _ClassVar[int]
    OPTIMAL_FIELD_NUMBER: _ClassVar[int]
    header: _common_pb2.Header
    id: str
    error: PlanError
    message: str
    order: _containers.RepeatedScalarFieldContainer[int]
    length: float
    solver: str
    optimal: bool
    def __init__(self, header: _Optional[_Union[_common_pb2.Header, _Mapping]] = ..., id: _Optional[str] = ..., error: _Optional[_Union[PlanError, str]] = ..., message: _Optional[str] = ..., order: _Optional[_Iterable[int]] = ..., length: _Optional[float] = ..., solver: _Optional[str] = ..., optimal: _Optional[bool] = ...) -> None: ...
