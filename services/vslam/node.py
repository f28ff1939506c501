"""VSLAM node: robot/camera/rgbd (+ robot/drive/odom) -> robot/vslam/pose, tracking, map_points.

Tracking runs on the bus's dispatcher thread, one frame at a time (a late frame replaces an unread
one: latest-wins). The pose is published only when it is trusted (OK or RELOCALIZED); the tracking
state with every tracked frame. Map points go out every `map_period` as versioned deltas (the first
one a full snapshot) on a reliable key; robot/vslam/map_points/snapshot answers with the full map.
"""

from __future__ import annotations

import bisect
import math
import threading
import time
from collections import deque
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import Field

from runtime.camera import CameraModel
from runtime.clock import from_timestamp
from runtime.msgs import common, drive, sensors, slam, system
from runtime.node import Node
from runtime.settings import ServiceSettings
from vslam import convert
from vslam.config import VslamConfig
from vslam.persist import load_map, save_map
from vslam.tracker import FrameInput, State, Tracker


class VslamSettings(ServiceSettings):
    service: str = "vslam"
    width: int = Field(320, gt=0, description="image width the camera delivers on robot/camera/rgbd [px]; the "
                                               "intrinsics are the robot description's scaled to it")
    n_features: int = Field(1000, ge=50, description="ORB features per frame")
    lost_threshold: int = Field(30, ge=1, description="LOST below this many associated map points")
    use_odometry: bool = Field(True, description="wheel odometry (robot/drive/odom) as the motion prior")
    odom_max_age: float = Field(0.25, gt=0, description="odometry farther than this from a frame's stamp is unused [s]")
    odom_prior_weight: float = Field(1.0, ge=0, description="weight of the wheel odometry's motion since the last "
                                                            "frame as a prior term of the pose optimisation (its "
                                                            "information times this; 0: odometry only predicts)")
    keyframe_peak: float = Field(0.0, ge=0, description="the keyframe test's reference count is at least this "
                                                         "times the most inliers of a frame since the last keyframe "
                                                         "(0: ORB-SLAM's count alone)")
    keyframe_drop: float = Field(0.5, ge=0, lt=1, description="a frame whose inliers fall under this fraction of "
                                                               "the last frame's makes a keyframe (0: off)")
    ratio_forget: float = Field(0.95, gt=0, le=1, description="forgetting factor of the map points' "
                                                             "found/visible counts the MAM weighs points by, per "
                                                             "sighting (1: cumulative, ORB-SLAM's found ratio)")
    planar_prior_weight: float = Field(0.0, ge=0, description="weight of the absolute planar-motion prior (camera "
                                                              "height, roll, pitch over the flat floor) in pose "
                                                              "optimisation and local BA (0: off)")
    map_period: float = Field(1.0, gt=0, le=10, description="seconds between map-point deltas")
    load_map: Path | None = Field(None, description="a folder saved by `robotctl vslam save` to continue in")
    stale_after: float = Field(3.0, gt=0, description="degraded when no frame came for this long [s]")
    local_ba: Literal["process", "inline", "off"] = Field(
        "process", description="local bundle adjustment: in a worker process beside tracking, inline at each "
                               "keyframe (deterministic: lockstep runs), or off")


class VslamNode(Node):
    name = "vslam"

    def setup(self) -> None:
        s: VslamSettings = self.settings
        self.camera = CameraModel.from_robot(self.robot.camera, s.width)
        self.config = VslamConfig(n_features=s.n_features, lost_threshold=s.lost_threshold,
                                  depth_min=self.camera.depth_min, depth_max=self.camera.depth_max,
                                  odom_prior_weight=s.odom_prior_weight, keyframe_peak=s.keyframe_peak,
                                  keyframe_drop=s.keyframe_drop,
                                  ratio_forget=s.ratio_forget,
                                  planar_prior_weight=s.planar_prior_weight)
        m = None
        if s.load_map is not None:
            m, meta = load_map(s.load_map)
            self.log.info("loaded map %s from %s: %d keyframes, %d map points", m.map_id, s.load_map,
                          len(m.keyframes), m.n_points())
        self.tracker = Tracker(self.camera, self.config, m, s.local_ba)
        self.lock = threading.RLock()  # the map, shared with saving and (later) local BA
        self.pub_pose = self.bus.publisher("robot/vslam/pose", slam.VslamPose)
        self.pub_tracking = self.bus.publisher("robot/vslam/tracking", slam.TrackingState)
        self.pub_points = self.bus.publisher("robot/vslam/map_points", slam.MapPoints)
        self.version = 0
        self.frames = self.bad_frames = self.skipped = 0
        self._warned: set[str] = set()
        self._odom: deque[tuple[float, float, float, float]] = deque(maxlen=400)
        self.bus.subscribe("robot/camera/rgbd", sensors.RgbdFrame, self._on_frame)
        if s.use_odometry:
            self.bus.subscribe("robot/drive/odom", drive.Odometry, self._on_odom, depth=50)
        self.bus.queryable("robot/vslam/map_points/snapshot", common.SnapshotRequest, slam.MapPoints, self._snapshot)
        self.bus.queryable("robot/vslam/save", slam.SaveMapRequest, slam.SaveMapReply, self._save)
        self.every(s.map_period, self._publish_map)
        self.bus.timer(1.0, self._watch)
        self._last_frame_wall = time.monotonic()

    # ---- inputs -----------------------------------------------------------------------
    def _on_odom(self, m: drive.Odometry) -> None:
        t = from_timestamp(m.header.stamp)
        p = m.pose_odom_base
        if self._odom and t <= self._odom[-1][0]:
            return
        self._odom.append((t, p.x, p.y, p.theta))

    def odom_at(self, t: float) -> tuple[float, float, float] | None:
        """Odometry pose interpolated at t (None if no sample lies within odom_max_age of t)."""
        o = self._odom
        if not o:
            return None
        ts = [s[0] for s in o]
        i = bisect.bisect_left(ts, t)
        age = self.settings.odom_max_age
        if i < len(o) and i > 0:
            a, b = o[i - 1], o[i]
            if b[0] - a[0] > 2 * age:
                return None
            f = (t - a[0]) / (b[0] - a[0]) if b[0] > a[0] else 0.0
            dth = math.remainder(b[3] - a[3], 2 * math.pi)
            return (a[1] + f * (b[1] - a[1]), a[2] + f * (b[2] - a[2]), a[3] + f * dth)
        s = o[min(i, len(o) - 1)]
        return (s[1], s[2], s[3]) if abs(s[0] - t) <= age else None

    def _decode(self, m: sensors.RgbdFrame) -> tuple[np.ndarray, np.ndarray | None]:
        c, d = m.color, m.depth
        ch = {"rgb8": 3, "bgr8": 3, "mono8": 1}.get(c.encoding)
        if ch is None:
            raise ValueError(f"colour encoding {c.encoding!r} (rgb8, bgr8, mono8)")
        if len(c.data) != c.width * c.height * ch or c.width == 0:
            raise ValueError(f"colour of {len(c.data)} bytes is not {c.width}x{c.height}x{ch}")
        img = np.frombuffer(c.data, np.uint8).reshape((c.height, c.width, 3) if ch == 3 else (c.height, c.width))
        if c.encoding == "bgr8":
            img = np.ascontiguousarray(img[..., ::-1])
        depth = None
        if d.data:
            if d.encoding != "16UC1" or len(d.data) != d.width * d.height * 2:
                raise ValueError(f"depth {d.encoding!r} of {len(d.data)} bytes is not 16UC1 {d.width}x{d.height}")
            scale = m.depth_scale or 0.001
            depth = np.frombuffer(d.data, "<u2").reshape(d.height, d.width).astype(np.float32) * np.float32(scale)
        return img, depth

    def _warn_once(self, key: str, msg: str, *args) -> None:
        if key not in self._warned:
            self._warned.add(key)
            self.log.warning(msg + " (further ones only counted)", *args)

    def _on_frame(self, m: sensors.RgbdFrame) -> None:
        self._last_frame_wall = time.monotonic()
        stamp = from_timestamp(m.header.stamp)
        try:
            img, depth = self._decode(m)
        except ValueError as e:
            self.bad_frames += 1
            self._warn_once(f"bad:{e}", "dropping frame: %s", e)
            return
        odom = self.odom_at(stamp) if self.settings.use_odometry else None
        with self.lock:
            res = self.tracker.track(FrameInput(stamp, img, depth, odom))
        self.frames += 1
        if res.skipped:
            self.skipped += 1
            if res.skipped == "size_mismatch":
                why = (f"frames are {img.shape[1]}x{img.shape[0]}, the camera is {self.camera.width}x"
                       f"{self.camera.height} (setting width / ROBOT_WIDTH)")
                self.set_health(system.SERVICE_DEGRADED, why)
            self._warn_once(f"skip:{res.skipped}", "skipping frame at %.3f: %s", stamp, res.skipped)
            return
        for p in res.problems:
            self._warn_once(f"problem:{p}", "frame at %.3f: %s", stamp, p)
        tr = self.tracker
        if res.T_map_camera is not None:  # the pose first: a consumer of both has it when the state comes
            self.pub_pose.put(convert.pose_msg(res, self.camera.T_base_camera, self.header("map", stamp)))
        self.pub_tracking.put(convert.tracking_msg(res, self.header("camera", stamp), tr.map.map_id,
                                                   tr.counters["relocalizations"], self.skipped))
        if res.state == State.LOST:
            self.set_health(system.SERVICE_DEGRADED,
                            f"tracking lost ({res.associated} associated map points < {self.config.lost_threshold})")
        elif res.state == State.NOT_INITIALIZED:
            self.set_health(system.SERVICE_DEGRADED, "not initialised: too few features with depth")
        else:
            self.set_health(system.SERVICE_OK)

    def _watch(self) -> None:
        idle = time.monotonic() - self._last_frame_wall
        if idle > self.settings.stale_after:
            self.set_health(system.SERVICE_DEGRADED, f"no frames on robot/camera/rgbd for {idle:.0f} s")

    # ---- map points ----------------------------------------------------------------------
    def _publish_map(self) -> None:
        with self.lock:
            m = self.tracker.map
            if self.version == 0:
                if m.n_points() == 0:
                    return
                self.version = 1
                msg = convert.map_points_msg(m, self.header("map"), self.version, True)
            else:
                if not m.changed and not m.removed:
                    return
                self.version += 1
                msg = convert.map_points_msg(m, self.header("map"), self.version, False,
                                             np.array(sorted(m.changed), np.int64), list(m.removed))
            m.changed.clear()
            m.removed.clear()
        self.pub_points.put(msg)

    def _snapshot(self, req: common.SnapshotRequest) -> slam.MapPoints:
        with self.lock:
            m = self.tracker.map
            return convert.map_points_msg(m, self.header("map"), self.version, True)

    def _save(self, req: slam.SaveMapRequest) -> slam.SaveMapReply:
        if not req.path:
            return slam.SaveMapReply(header=self.header("map"), ok=False, message="no path given")
        try:
            with self.lock:
                m = self.tracker.map
                out = save_map(m, req.path, {"width": self.camera.width, "height": self.camera.height,
                                             "fx": self.camera.fx, "fy": self.camera.fy, "cx": self.camera.cx,
                                             "cy": self.camera.cy})
                n_kf, n_pts, mid = len(m.keyframes), m.n_points(), m.map_id
        except OSError as e:
            return slam.SaveMapReply(header=self.header("map"), ok=False, message=f"cannot save to {req.path}: {e}")
        self.log.info("saved map %s to %s (%d keyframes, %d points)", mid, out, n_kf, n_pts)
        return slam.SaveMapReply(header=self.header("map"), ok=True, message="saved", path=str(out.resolve()), map_id=mid, keyframes=n_kf,
                                 map_points=n_pts)

    def shutdown(self) -> None:
        self.tracker.close()

    def counters(self) -> dict[str, int]:
        c = {"frames": self.frames, "bad_frames": self.bad_frames, "frames_skipped": self.skipped,
             "map_version": self.version}
        c.update({k: int(v) for k, v in self.tracker.counters.items()})
        c["ba_failed"] = self.tracker.ba.failed
        return c
