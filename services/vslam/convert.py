"""Tracker results and the map <-> robot.slam.v1 messages (pose, tracking state, map points)."""

from __future__ import annotations

import numpy as np

import mam.convert
from mam.types import MapPointSet
from replay.tum import rot_to_quat
from runtime import codec
from runtime.clock import to_timestamp
from runtime.msgs import common, slam
from vslam.geometry import to_planar
from vslam.map import Map
from vslam.tracker import TrackResult


def fill_pose(T: np.ndarray, out: common.Pose) -> None:
    out.position.x, out.position.y, out.position.z = (float(v) for v in T[:3, 3])
    qx, qy, qz, qw = rot_to_quat(T[:3, :3])
    out.orientation.x, out.orientation.y, out.orientation.z, out.orientation.w = qx, qy, qz, qw


def pose_msg(res: TrackResult, T_base_camera: np.ndarray, header: common.Header) -> slam.VslamPose:
    """VslamPose of a trusted result: camera (optical frame) and base_link in map."""
    assert res.T_map_camera is not None
    m = slam.VslamPose(header=header, state=int(res.state))
    fill_pose(res.T_map_camera, m.pose_map_camera)
    T_mb = res.T_map_camera @ np.linalg.inv(T_base_camera)
    fill_pose(T_mb, m.pose_map_base)
    x, y, th = to_planar(T_mb)
    m.pose2d_map_base.x, m.pose2d_map_base.y, m.pose2d_map_base.theta = x, y, th
    return m


def tracking_msg(res: TrackResult, header: common.Header, map_id: str, relocalizations: int,
                 skipped: int) -> slam.TrackingState:
    return slam.TrackingState(header=header, state=int(res.state), associated_map_points=res.associated,
                              inliers=res.associated, features=res.features, keyframes=res.keyframes,
                              map_points=res.map_points, map_id=map_id, frames_lost=res.frames_lost,
                              track_time=res.track_time, matches=res.matches, relocalizations=relocalizations,
                              frames_skipped=skipped, keyframe=res.keyframe_inserted)


def point_set(m: Map, ids: np.ndarray | None = None) -> tuple[MapPointSet, np.ndarray, np.ndarray, np.ndarray]:
    """The good points (or the given ids, good ones only) as a MapPointSet, with observations (N,),
    descriptors (N, 32) and levels (N,)."""
    ids = m.good if ids is None else np.asarray(ids, np.int64)
    ids = ids[~m.bad[ids]] if len(ids) else ids
    n_obs = np.array([len(m.obs[i]) for i in ids.tolist()], np.int64)
    normals = m.normal[ids]
    # a normal is a mean of unit vectors, never zero for an observed point; keep the set valid regardless
    z = np.linalg.norm(normals, axis=1) < 1e-9 if len(ids) else np.zeros(0, bool)
    if z.any():
        normals = normals.copy()
        normals[z] = (0.0, 0.0, 1.0)
    pts = MapPointSet(ids.astype(np.uint64), m.pos[ids], normals, m.dmin[ids], m.dmax[ids],
                      np.minimum(m.n_visible[ids], 0xFFFFFFFF), np.minimum(m.n_found[ids], 0xFFFFFFFF),
                      m.vis_decay[ids], m.found_decay[ids])
    return pts, n_obs, m.desc[ids], m.level[ids]


def map_points_msg(m: Map, header: common.Header, version: int, full: bool, ids: np.ndarray | None = None,
                   removed: list[int] | None = None) -> slam.MapPoints:
    """A versioned MapPoints message: the full map, or a delta of `ids` (added or updated) and `removed`."""
    pts, n_obs, desc, levels = point_set(m, None if full else ids)
    msg = mam.convert.to_msg(pts)
    msg.header.CopyFrom(header)
    codec.to_ndarray(n_obs.astype("<u4"), msg.observations)
    codec.to_ndarray(np.ascontiguousarray(desc, np.uint8), msg.descriptors)
    codec.to_ndarray(levels.astype(np.uint8), msg.levels)
    msg.version.map_id = m.map_id
    msg.version.version = version
    msg.version.full_snapshot = full
    msg.version.base_version = 0 if full else version - 1
    if removed and not full:
        msg.version.removed_ids.extend(int(i) for i in removed)
    msg.total = m.n_points()
    return msg


def stamp_header(header: common.Header, t: float) -> common.Header:
    to_timestamp(t, header.stamp)
    return header
