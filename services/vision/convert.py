"""Messages <-> the vision core's types."""

from __future__ import annotations

import math

import numpy as np

from runtime.clock import from_timestamp, to_timestamp
from runtime.msgs import common, drive, sensors, slam, vision
from vision.core import Detection
from vision.tracking import TrackSummary


class FrameError(ValueError):
    """An RGB-D frame that cannot be used; the message says why."""


def frame_arrays(m: sensors.RgbdFrame) -> tuple[np.ndarray, np.ndarray]:
    """(rgb (H, W, 3) uint8, depth (H, W) float32 [m], 0 = no return) of a robot/camera/rgbd frame."""
    c, d = m.color, m.depth
    if c.encoding not in ("rgb8", "bgr8"):
        raise FrameError(f"colour encoding {c.encoding!r} (rgb8 or bgr8)")
    if d.encoding != "16UC1":
        raise FrameError(f"depth encoding {d.encoding!r} (16UC1)")
    if c.width == 0 or c.height == 0 or len(c.data) != c.width * c.height * 3:
        raise FrameError(f"colour data is {len(c.data)} bytes for {c.width}x{c.height} rgb8")
    if (d.width, d.height) != (c.width, c.height):
        raise FrameError(f"depth {d.width}x{d.height} is not registered to colour {c.width}x{c.height}")
    if len(d.data) != d.width * d.height * 2:
        raise FrameError(f"depth data is {len(d.data)} bytes for {d.width}x{d.height} 16UC1")
    rgb = np.frombuffer(c.data, np.uint8).reshape(c.height, c.width, 3)
    if c.encoding == "bgr8":
        rgb = rgb[..., ::-1]
    scale = m.depth_scale or 0.001
    depth = np.frombuffer(d.data, "<u2").reshape(d.height, d.width).astype(np.float32) * np.float32(scale)
    return np.ascontiguousarray(rgb), depth


def pose_from_vslam(m: slam.VslamPose) -> tuple[float, tuple[float, float, float], np.ndarray | None, bool]:
    """(stamp, (x, y, theta) of base in map, 3x3 covariance of (x, y, yaw) or None, trusted)."""
    p = m.pose2d_map_base
    cov = None
    if len(m.covariance) == 36:
        C = np.array(m.covariance, float).reshape(6, 6)
        idx = [0, 1, 5]
        cov = C[np.ix_(idx, idx)]
        if not np.all(np.isfinite(cov)):
            cov = None
    ok = m.state in (slam.TRACKING_STATE_OK, slam.TRACKING_STATE_RELOCALIZED)
    return from_timestamp(m.header.stamp), (p.x, p.y, p.theta), cov, ok


def pose_from_odom(m: drive.Odometry) -> tuple[float, tuple[float, float, float], None, bool]:
    p = m.pose_odom_base
    return from_timestamp(m.header.stamp), (p.x, p.y, p.theta), None, True


def _probs(field, probs: dict[str, float]) -> None:
    for k, v in sorted(probs.items(), key=lambda kv: -kv[1]):
        field.add(label=k, probability=float(v))


def _vec(v: common.Vector3, p) -> None:
    v.x, v.y, v.z = (float(x) for x in p)


def detection_msg(d: Detection, track_id: int = 0, position_map=None, covariance_map=None,
                  pose=None) -> vision.Detection:
    x, y, w, h = d.bbox
    m = vision.Detection(id=track_id, track_id=track_id, shape=d.shape, colour=d.colour, label=d.label,
                         probability=float(d.probability), bbox_x=x, bbox_y=y, bbox_width=w, bbox_height=h,
                         hollow=d.hollow, hollow_probability=float(d.hollow_probability), range=float(d.range),
                         depth_points=d.depth_points, depth_coverage=float(d.coverage), partial=d.partial)
    _probs(m.shape_probabilities, d.shape_probabilities)
    _probs(m.colour_probabilities, d.colour_probabilities)
    _vec(m.position_base, d.position_base)
    if position_map is not None and pose is not None:
        m.in_map = True
        _vec(m.position_map, position_map)
        m.position_covariance.extend(float(v) for v in np.asarray(covariance_map).ravel())
        m.seen_from.x, m.seen_from.y, m.seen_from.theta = pose
    m.contour.extend(int(v) for v in np.asarray(d.contour).ravel())
    return m


def tracked_msg(t: TrackSummary) -> vision.TrackedObject:
    m = vision.TrackedObject(id=t.id, label=t.label, colour=t.colour, shape=t.shape, hollow=t.hollow,
                             probability=float(t.probability), hollow_probability=float(t.hollow_probability),
                             position_sigma=float(t.sigma), sightings=t.sightings, confirmed=t.confirmed)
    _probs(m.colour_probabilities, t.colour_probabilities)
    _probs(m.shape_probabilities, t.shape_probabilities)
    _vec(m.position_map, t.position)
    m.position_covariance.extend(float(v) for v in np.asarray(t.covariance).ravel())
    m.first_seen_from.x, m.first_seen_from.y, m.first_seen_from.theta = t.first_seen_from
    m.last_seen_from.x, m.last_seen_from.y, m.last_seen_from.theta = t.last_seen_from
    to_timestamp(t.first_seen, m.first_seen)
    to_timestamp(t.last_seen, m.last_seen)
    return m


def image_msg(rgb: np.ndarray, out: sensors.Image) -> None:
    h, w = rgb.shape[:2]
    out.width, out.height, out.encoding, out.step = w, h, "rgb8", w * 3
    out.data = np.ascontiguousarray(rgb).tobytes()


def tilt_from_imu(m: sensors.Imu) -> float:
    """The body's forward tilt [rad] of an IMU message (report eq. 18), 0 when absent or not finite."""
    return float(m.tilt) if m.present and math.isfinite(m.tilt) else 0.0
