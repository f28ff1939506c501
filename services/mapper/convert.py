"""Messages <-> mapper core types, and `GridMirror`, the receiving side of the versioned grid.

Grid messages (robot.map.v1.OccupancyGrid) carry a MapVersion: a full snapshot has every layer; a delta
has patches (rectangles that overwrite part of a layer) and base_version = version - 1. A receiver
applies a delta only on top of base_version; on a gap it asks robot/map/grid/snapshot for a full
snapshot (`GridMirror.apply` returns False then). Layers travel zstd-compressed (NdArray.compression).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from mapper.core import LAYERS, BadInput, IrReading, Mapper
from mapper.frontiers import Cluster
from runtime import codec
from runtime.camera import CameraModel
from runtime.msgs import common, map, sensors, slam

GRID_FRAME = "map"


# ---- inputs -----------------------------------------------------------------------------------------
def depth_m(frame: sensors.RgbdFrame) -> np.ndarray:
    """The depth image of an RgbdFrame in metres (float32; 0 where the device had no return).

    16UC1 (device units times depth_scale, the contract) and 32FC1 (metres) are accepted; anything else,
    or a size that does not match the bytes, raises BadInput('bad_frame')."""
    d = frame.depth
    if d.width == 0 or d.height == 0:
        raise BadInput("bad_frame", "frame has no depth image")
    if d.encoding == "16UC1":
        if len(d.data) != d.width * d.height * 2:
            raise BadInput("bad_frame", f"16UC1 depth of {d.width}x{d.height} needs {d.width * d.height * 2} bytes, "
                                        f"got {len(d.data)}")
        scale = frame.depth_scale or 0.001
        if not (math.isfinite(scale) and scale > 0):
            raise BadInput("bad_frame", f"depth_scale {frame.depth_scale!r} is not a positive number")
        return np.frombuffer(d.data, "<u2").reshape(d.height, d.width).astype(np.float32) * np.float32(scale)
    if d.encoding == "32FC1":
        if len(d.data) != d.width * d.height * 4:
            raise BadInput("bad_frame", f"32FC1 depth of {d.width}x{d.height} needs {d.width * d.height * 4} bytes, "
                                        f"got {len(d.data)}")
        return np.frombuffer(d.data, "<f4").reshape(d.height, d.width)
    raise BadInput("bad_frame", f"depth encoding {d.encoding!r} is not 16UC1 or 32FC1")


def quat_to_R(q: common.Quaternion) -> np.ndarray:
    w, x, y, z = q.w, q.x, q.y, q.z
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if not (math.isfinite(n) and n > 1e-6):
        raise BadInput("bad_pose", "orientation quaternion is zero or not finite")
    w, x, y, z = w / n, x / n, y / n, z / n
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def pose_to_T(p: common.Pose) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = quat_to_R(p.orientation)
    T[:3, 3] = (p.position.x, p.position.y, p.position.z)
    if not np.all(np.isfinite(T)):
        raise BadInput("bad_pose", "pose position is not finite")
    return T


def vslam_T_map_camera(msg: slam.VslamPose, T_base_camera: np.ndarray) -> np.ndarray:
    """The optical frame in map from a VslamPose: pose_map_camera when set, else base pose x mount."""
    if msg.HasField("pose_map_camera"):
        return pose_to_T(msg.pose_map_camera)
    if msg.HasField("pose_map_base"):
        return pose_to_T(msg.pose_map_base) @ T_base_camera
    if msg.HasField("pose2d_map_base"):
        p = msg.pose2d_map_base
        return planar_T(p.x, p.y, p.theta) @ T_base_camera
    raise BadInput("bad_pose", "VslamPose carries no pose")


def planar_T(x: float, y: float, theta: float) -> np.ndarray:
    if not all(math.isfinite(v) for v in (x, y, theta)):
        raise BadInput("bad_pose", "planar pose is not finite")
    c, s = math.cos(theta), math.sin(theta)
    T = np.eye(4)
    T[:2, :2] = [[c, -s], [s, c]]
    T[0, 3], T[1, 3] = x, y
    return T


def base_pose2d(T_map_camera: np.ndarray, T_base_camera: np.ndarray) -> tuple[float, float, float]:
    """(x, y, theta) of base_link in map from the optical frame's pose."""
    Tb = T_map_camera @ np.linalg.inv(T_base_camera)
    return float(Tb[0, 3]), float(Tb[1, 3]), math.atan2(Tb[1, 0], Tb[0, 0])


def ir_readings(msg: sensors.IrRanges, robot, free_fraction: float = 0.9) -> tuple[list[IrReading], int]:
    """IR beams of an IrRanges message with the sensors' poses from the robot description.

    OK: a hit at the filtered range (the raw range if the filter has none), unless beyond free_fraction of the
    maximum range (then as TOO_FAR); TOO_FAR: free up to free_fraction of the sensor's maximum range; TOO_NEAR, INVALID, unknown sensors: left out.
    Returns (readings, number left out)."""
    poses = {s.name: s for s in robot.ir_sensors}
    out: list[IrReading] = []
    skipped = 0
    for r in msg.ranges:
        s = poses.get(r.name)
        if s is None:
            skipped += 1
            continue
        max_r = r.max_range if r.max_range > 0 else s.max_range
        if r.status == sensors.RANGE_STATUS_OK:
            rng = r.range_filtered if r.range_filtered > 0 else r.range
            if not (math.isfinite(rng) and 0 < rng <= max_r * 1.5):
                skipped += 1
                continue
            if rng > max_r * free_fraction:
                # at the end of its range the sensor's voltage is mostly noise: an "obstacle" there is as likely
                # nothing (it drew false walls 0.8 m ahead in open space); such a beam only clears space
                out.append(IrReading(s.x, s.y, s.yaw, math.nan, False, float(max_r * free_fraction)))
                continue
            out.append(IrReading(s.x, s.y, s.yaw, float(rng), True, float(max_r)))
        elif r.status == sensors.RANGE_STATUS_TOO_FAR:
            out.append(IrReading(s.x, s.y, s.yaw, math.nan, False, float(max_r * free_fraction)))
        else:
            skipped += 1
    return out, skipped


def camera_for(frame_w: int, frame_h: int, robot, cache: dict) -> CameraModel:
    """The robot description's camera rescaled to the frame's size (cached per size)."""
    key = (frame_w, frame_h)
    cam = cache.get(key)
    if cam is None:
        cam = CameraModel.from_robot(robot.camera, frame_w, frame_h)
        cache[key] = cam
    return cam


# ---- outputs --------------------------------------------------------------------------------------------
def _grid_header(m: Mapper, msg: map.OccupancyGrid) -> None:
    H, W = m.shape
    msg.resolution = m.res
    msg.width, msg.height = W, H
    msg.origin.x, msg.origin.y = m.origin
    msg.origin.theta = 0.0
    msg.thick_occupied_at = m.config.thick.threshold
    msg.cost_model = m.config.cost.model


def snapshot(m: Mapper, header: common.Header, map_id: str, version: int, source_map_id: str = "",
             compression: str = "zstd") -> map.OccupancyGrid:
    """A full snapshot of every layer at `version`."""
    msg = map.OccupancyGrid(header=header, source_map_id=source_map_id)
    msg.version.map_id, msg.version.version, msg.version.full_snapshot = map_id, version, True
    _grid_header(m, msg)
    for name in LAYERS:
        layer = msg.layers.add(name=name)
        codec.to_ndarray(np.ascontiguousarray(m.layer(name)), layer.data, compression)
    return msg


def delta(m: Mapper, r0: int, r1: int, c0: int, c1: int, header: common.Header, map_id: str, version: int,
          source_map_id: str = "", compression: str = "zstd") -> map.OccupancyGrid:
    """A delta from version - 1 to `version`: every layer's rows r0:r1, cols c0:c1 as patches."""
    msg = map.OccupancyGrid(header=header, source_map_id=source_map_id)
    msg.version.map_id, msg.version.version, msg.version.base_version = map_id, version, version - 1
    _grid_header(m, msg)
    if r1 > r0 and c1 > c0:
        for name in LAYERS:
            p = msg.patches.add(layer=name, row=r0, col=c0)
            codec.to_ndarray(np.ascontiguousarray(m.layer(name)[r0:r1, c0:c1]), p.data, compression)
    return msg


def clusters_msg(clusters: list[Cluster], header: common.Header, map_id: str, grid_version: int,
                 blacklisted: int = 0) -> map.FrontierClusters:
    msg = map.FrontierClusters(header=header, grid_version=grid_version, map_id=map_id, blacklisted=blacklisted)
    for i, c in enumerate(clusters, start=1):
        fc = msg.clusters.add(id=i, size_cells=c.size, reachable=c.reachable)
        fc.centroid.x, fc.centroid.y = c.centroid
        fc.target.x, fc.target.y = c.target
        codec.to_ndarray(np.ascontiguousarray(c.cells, dtype="<i4"), fc.cells)
    return msg


# ---- the receiving side -------------------------------------------------------------------------------
@dataclass
class GridMirror:
    """A receiver's copy of the grid: apply snapshots and deltas in order.

    `apply(msg)` returns True when the message was applied, False when it cannot be (a delta whose
    base_version is not the version held, or of another map id): the caller then fetches a snapshot
    (robot/map/grid/snapshot) and applies it. Malformed messages raise codec.DecodeError.
    """

    map_id: str = ""
    version: int = 0
    resolution: float = 0.0
    origin: tuple[float, float] = (0.0, 0.0)
    thick_occupied_at: int = 0
    source_map_id: str = ""
    layers: dict[str, np.ndarray] = field(default_factory=dict)
    gaps: int = 0

    @property
    def shape(self) -> tuple[int, int]:
        a = self.layers.get("occupancy")
        return a.shape if a is not None else (0, 0)

    def apply(self, msg: map.OccupancyGrid) -> bool:
        v = msg.version
        if v.full_snapshot:
            layers = {}
            for layer in msg.layers:
                a = codec.from_ndarray(layer.data)
                if a.shape != (msg.height, msg.width):
                    raise codec.DecodeError(f"layer {layer.name!r} is {a.shape}, grid is {msg.height}x{msg.width}")
                layers[layer.name] = a.copy()
            self.layers = layers
            self._header(msg)
            return True
        if v.map_id != self.map_id or v.base_version != self.version or not self.layers:
            self.gaps += 1
            return False
        if (msg.height, msg.width) != self.shape:
            self.gaps += 1  # the grid grew: deltas never resize, the publisher sends a snapshot
            return False
        for p in msg.patches:
            a = codec.from_ndarray(p.data)
            tgt = self.layers.get(p.layer)
            if tgt is None or a.ndim != 2 or p.row + a.shape[0] > tgt.shape[0] or p.col + a.shape[1] > tgt.shape[1]:
                raise codec.DecodeError(f"patch of layer {p.layer!r} at ({p.row}, {p.col}) size {a.shape} "
                                        f"does not fit the grid {tgt.shape if tgt is not None else '?'}")
            tgt[p.row:p.row + a.shape[0], p.col:p.col + a.shape[1]] = a
        self._header(msg)
        return True

    def _header(self, msg: map.OccupancyGrid) -> None:
        self.map_id, self.version = msg.version.map_id, msg.version.version
        self.resolution = msg.resolution
        self.origin = (msg.origin.x, msg.origin.y)
        self.thick_occupied_at = msg.thick_occupied_at
        self.source_map_id = msg.source_map_id

    def cell_of(self, x: float, y: float) -> tuple[int, int]:
        return (int(math.floor((y - self.origin[1]) / self.resolution)),
                int(math.floor((x - self.origin[0]) / self.resolution)))
