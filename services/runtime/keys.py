"""The key registry: every key expression of the bus, its message type and its one publisher.

The bus refuses to publish, subscribe or query a key that is not registered here, or with
another type; services may not subscribe to `sim/**` (ground truth is for evaluation only).
A key pattern may contain one `{service}` chunk, filled with the publishing service's name.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

from google.protobuf.message import Message

from runtime import msgs


class Kind(StrEnum):
    TOPIC = "topic"  # put/subscribe
    QUERYABLE = "queryable"  # request/reply
    LIVELINESS = "liveliness"  # a token, no payload


class Qos(StrEnum):
    LATEST = "latest"  # a late sample replaces an unread one (camera frames, poses)
    RELIABLE = "reliable"  # never dropped silently (commands, map deltas)


@dataclass(frozen=True)
class KeySpec:
    pattern: str
    kind: Kind
    msg_type: type[Message] | None
    publisher: str  # service name, or "{service}" for per-service keys
    qos: Qos = Qos.LATEST
    reply_type: type[Message] | None = None
    # Operator tools (robotctl, gateway) may also publish here: teleop, e-stop.
    operator: bool = False
    doc: str = ""

    @property
    def sim_only(self) -> bool:
        return self.pattern.startswith("sim/")


SERVICE = "{service}"

_S = msgs
REGISTRY: tuple[KeySpec, ...] = (
    # hardware boundary (replay stands in for the camera device)
    KeySpec("hw/camera/raw", Kind.TOPIC, _S.sensors.RawRgbdFrame, "replay", doc="device-level RGB-D frames"),
    # camera ingest
    KeySpec("robot/camera/rgbd", Kind.TOPIC, _S.sensors.RgbdFrame, "camera_ingest", doc="registered RGB-D, depth mm"),
    KeySpec("robot/camera/info", Kind.TOPIC, _S.sensors.CameraInfo, "camera_ingest", doc="intrinsics and mounting"),
    # vslam
    KeySpec("robot/vslam/pose", Kind.TOPIC, _S.slam.VslamPose, "vslam", doc="camera and base pose in map"),
    KeySpec("robot/vslam/tracking", Kind.TOPIC, _S.slam.TrackingState, "vslam", doc="tracking state, associated points"),
    KeySpec("robot/vslam/map_points", Kind.TOPIC, _S.slam.MapPoints, "vslam", Qos.RELIABLE, doc="versioned map points"),
    KeySpec(
        "robot/vslam/map_points/snapshot", Kind.QUERYABLE, _S.common.SnapshotRequest, "vslam",
        Qos.RELIABLE, reply_type=_S.slam.MapPoints, doc="full map-point snapshot on a version gap",
    ),
    KeySpec(
        "robot/vslam/save", Kind.QUERYABLE, _S.slam.SaveMapRequest, "vslam", Qos.RELIABLE,
        reply_type=_S.slam.SaveMapReply, operator=True, doc="save the map to a folder (robotctl vslam save)",
    ),
    # mapper
    KeySpec("robot/map/grid", Kind.TOPIC, _S.map.OccupancyGrid, "mapper", Qos.RELIABLE, doc="versioned layered grid"),
    KeySpec(
        "robot/map/grid/snapshot", Kind.QUERYABLE, _S.common.SnapshotRequest, "mapper",
        Qos.RELIABLE, reply_type=_S.map.OccupancyGrid, doc="full grid snapshot on a version gap",
    ),
    KeySpec("robot/map/frontiers", Kind.TOPIC, _S.map.FrontierClusters, "mapper", doc="frontier clusters"),
    KeySpec("robot/map/frontier_blacklist", Kind.TOPIC, _S.map.FrontierBlacklist, "executive", Qos.RELIABLE,
            doc="frontier targets the executive gave up on"),
    # planner (queryables)
    KeySpec("robot/planner/plan", Kind.QUERYABLE, _S.planning.PlanRequest, "planner", Qos.RELIABLE,
            reply_type=_S.planning.PlanReply, doc="feature-constrained RRT*"),
    KeySpec("robot/planner/route", Kind.QUERYABLE, _S.planning.RouteRequest, "planner", Qos.RELIABLE,
            reply_type=_S.planning.RouteReply, doc="grid route to a point or to unknown space"),
    KeySpec("robot/planner/tsp", Kind.QUERYABLE, _S.planning.TspRequest, "planner", Qos.RELIABLE,
            reply_type=_S.planning.TspReply, doc="visiting order of objects"),
    # drive
    KeySpec("robot/drive/cmd_vel", Kind.TOPIC, _S.drive.VelocityCommand, "executive", Qos.RELIABLE, operator=True,
            doc="velocity command (base_link)"),
    KeySpec("robot/drive/odom", Kind.TOPIC, _S.drive.Odometry, "motor_bridge", doc="wheel odometry"),
    KeySpec("robot/drive/ir", Kind.TOPIC, _S.sensors.IrRanges, "motor_bridge", doc="IR ranges"),
    KeySpec("robot/drive/imu", Kind.TOPIC, _S.sensors.Imu, "motor_bridge", doc="IMU with tilt"),
    KeySpec("robot/safety/estop", Kind.TOPIC, _S.drive.EStop, "gateway", Qos.RELIABLE, operator=True,
            doc="e-stop, bypasses the executive"),
    # vision
    KeySpec("robot/vision/detections", Kind.TOPIC, _S.vision.Detections, "vision", Qos.RELIABLE,
            doc="objects recognised in one frame"),
    KeySpec("robot/vision/objects", Kind.TOPIC, _S.vision.TrackedObjects, "vision", Qos.RELIABLE,
            doc="tracked objects in map: label, position, uncertainty, first seen"),
    KeySpec("robot/vision/debug", Kind.QUERYABLE, _S.vision.DebugImageRequest, "vision", Qos.RELIABLE,
            reply_type=_S.vision.DebugImage, doc="the last frame with outlines and labels drawn"),
    # mission
    KeySpec("robot/mission/command", Kind.QUERYABLE, _S.mission.MissionCommand, "executive", Qos.RELIABLE,
            reply_type=_S.mission.MissionCommandReply, operator=True, doc="submit / cancel, accept or reject"),
    KeySpec("robot/mission/status", Kind.TOPIC, _S.mission.MissionStatus, "executive",
            doc="phase, pose, path, active and queued missions, queue revision"),
    KeySpec("robot/mission/queue", Kind.QUERYABLE, _S.mission.MissionQueueRequest, "executive", Qos.RELIABLE,
            reply_type=_S.mission.MissionQueue, doc="the whole mission queue (and history)"),
    KeySpec("robot/mission/state", Kind.QUERYABLE, _S.mission.MissionStateRequest, "executive", Qos.RELIABLE,
            reply_type=_S.mission.MissionStateReply, doc="one mission's state by id"),
    # health and time
    KeySpec("robot/health/{service}", Kind.LIVELINESS, None, SERVICE, doc="liveliness token per service"),
    KeySpec("robot/health/status/{service}", Kind.TOPIC, _S.system.HealthStatus, SERVICE, Qos.RELIABLE,
            doc="starting / ok / degraded with a reason, counters; 1 Hz and on change"),
    KeySpec("robot/clock", Kind.TOPIC, _S.system.Clock, "replay", doc="simulated or recorded time"),
    # ground truth: evaluation only
    KeySpec("sim/truth/pose", Kind.TOPIC, _S.sim.TruePose, "replay"),
    KeySpec("sim/truth/collision", Kind.TOPIC, _S.sim.Collision, "replay", Qos.RELIABLE),
    KeySpec("sim/truth/world", Kind.TOPIC, _S.sim.TrueWorld, "replay", Qos.RELIABLE),
    KeySpec("sim/control", Kind.QUERYABLE, _S.sim.SimControl, "replay", Qos.RELIABLE,
            reply_type=_S.sim.SimControlReply, operator=True),
)


class RegistryError(LookupError):
    """A key is not registered, or is used with another type, kind or publisher."""


def _chunks_match(pattern: str, key: str) -> str | None:
    """Match a concrete key against a pattern with at most one `{service}` chunk.

    Returns the service chunk ("" if the pattern has none) or None if no match.
    """
    p, k = pattern.split("/"), key.split("/")
    if len(p) != len(k):
        return None
    svc = ""
    for pc, kc in zip(p, k, strict=True):
        if pc == SERVICE:
            if not kc or "$" in kc or (("*" in kc) and kc != "*"):
                return None
            svc = kc
        elif pc != kc:
            return None
    return svc


def lookup(key: str) -> tuple[KeySpec, str]:
    """The spec of a concrete key and its `{service}` chunk; RegistryError if unregistered."""
    for spec in REGISTRY:
        svc = _chunks_match(spec.pattern, key)
        if svc is not None:
            return spec, svc
    raise RegistryError(f"key {key!r} is not registered in runtime/keys.py")


def check(key: str, msg_type: type[Message] | None, kind: Kind) -> KeySpec:
    """The spec of `key`, checking its kind and type; RegistryError with the reason otherwise."""
    spec, _ = lookup(key)
    if spec.kind is not kind:
        raise RegistryError(f"key {key!r} is a {spec.kind.value}, not a {kind.value}")
    if msg_type is not None and spec.msg_type is not msg_type:
        want = spec.msg_type.DESCRIPTOR.full_name if spec.msg_type else "no payload"
        raise RegistryError(f"key {key!r} carries {want}, not {msg_type.DESCRIPTOR.full_name}")
    return spec


def matches(spec: KeySpec, key: str) -> bool:
    """True if the concrete `key` is an instance of `spec`'s pattern."""
    return _chunks_match(spec.pattern, key) is not None


def publisher_of(key: str) -> str:
    spec, svc = lookup(key)
    return svc if spec.publisher == SERVICE else spec.publisher


def health_key(service: str) -> str:
    return f"robot/health/{service}"


def health_status_key(service: str) -> str:
    return f"robot/health/status/{service}"


def type_for_key(key: str) -> type[Message] | None:
    """Message type of a concrete key (the request type for queryables), None if unknown."""
    try:
        return lookup(key)[0].msg_type
    except RegistryError:
        return None
