"""Vision node: robot/camera/rgbd in; robot/vision/detections, robot/vision/objects and the debug image out.

Each frame goes through the recognizer (`vision.core`) with the body's tilt from robot/drive/imu; its
detections are published at once (in map too when the robot's pose at the frame's stamp is already known)
on robot/vision/detections, one message per frame even when empty (the lockstep simulator waits for it).
The robot's pose comes from the pose source (`pose_source`: robot/vslam/pose, or wheel odometry
robot/drive/odom); a frame whose pose has not arrived yet waits for it (up to `pose_wait` s) before its
sightings go to the tracker, so a VSLAM that finishes a frame after vision does is no problem. Tracked
objects (robot/vision/objects) are published after each frame that changed them and every
`objects_period` s. The queryable robot/vision/debug returns the last frame with outlines and labels.

Bad input (no model, no depth, over- or under-exposed, no floor in view, an undecodable frame) gives no
detections, is counted per reason, and puts the reason in the health status while it lasts.
"""

from __future__ import annotations

import time
from collections import Counter, deque
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import Field

from camera_ingest.core import downsample
from runtime.camera import CameraModel
from runtime.clock import from_timestamp
from runtime.msgs import drive, sensors, slam, system, vision
from runtime.node import Node
from runtime.settings import ServiceSettings
from vision import convert, debug
from vision.core import OK, Frame, FrameResult, Recognizer, VisionConfig
from vision.tracking import PoseBuffer, Sighting, Tracker, TrackerConfig, to_map
from vision.train import DEFAULT_MODEL, ModelError, load_model

State = system.ServiceState


class VisionSettings(ServiceSettings):
    service: str = "vision"
    model: Path = Field(DEFAULT_MODEL, description="vision model file (robotctl vision train DIR --out FILE)")
    pose_source: Literal["vslam", "odom"] = Field("vslam", description="robot pose in map: robot/vslam/pose or "
                                                  "wheel odometry robot/drive/odom")
    pose_wait: float = Field(1.0, gt=0, description="how long a frame waits for its pose [s]")
    pose_max_gap: float = Field(0.25, gt=0, description="interpolate between poses at most this far apart [s]")
    pose_sigma_xy: float = Field(0.01, ge=0, description="pose uncertainty when the source gives none [m]")
    pose_sigma_theta: float = Field(0.01, ge=0, description="heading uncertainty when the source gives none [rad]")
    process_width: int = Field(320, ge=0, description="larger frames are downsampled to this width (0: as they come)")
    use_imu_tilt: bool = Field(True, description="rotate the floor by the IMU's forward tilt (report eq. 19)")
    tilt_max_age: float = Field(0.2, gt=0, description="ignore an IMU tilt older than this [s]")
    max_range: float = Field(2.0, gt=0, description="objects farther from the camera are not recognised [m]")
    min_sightings: int = Field(3, ge=1, description="sightings before a tracked object is confirmed")
    publish_unconfirmed: bool = Field(False, description="also publish tracks not yet confirmed")
    objects_period: float = Field(1.0, gt=0, description="publish the tracked objects at least this often [s]")
    stale_after: float = Field(3.0, gt=0, description="degraded when no camera frame came for this long [s]")
    bad_frames_to_degrade: int = Field(3, ge=1, description="consecutive unusable frames before health says so")


class VisionNode(Node):
    name = "vision"

    def setup(self) -> None:
        s: VisionSettings = self.settings
        self.frames = self.detections = self.bad_frames = self.no_pose = self.placed = 0
        self.statuses: Counter[str] = Counter()
        self.tracker = Tracker(TrackerConfig(min_sightings=s.min_sightings))
        self.model_error = ""
        try:
            model = load_model(s.model)
        except ModelError as e:
            model = None
            self.model_error = str(e)
            self.set_health(State.SERVICE_DEGRADED, f"no trained colour model: {e}")
        self.recognizer = Recognizer(model, VisionConfig(max_range=s.max_range), np.random.default_rng(s.seed))
        self.poses = PoseBuffer()
        self.pending: deque[tuple[float, float, list]] = deque()  # (stamp, wall time, detections)
        self.pub_det = self.bus.publisher("robot/vision/detections", vision.Detections)
        self.pub_obj = self.bus.publisher("robot/vision/objects", vision.TrackedObjects)
        self.bus.queryable("robot/vision/debug", vision.DebugImageRequest, vision.DebugImage, self.on_debug)
        self.bus.subscribe("robot/camera/rgbd", sensors.RgbdFrame, self.on_frame)
        if s.pose_source == "vslam":
            self.bus.subscribe("robot/vslam/pose", slam.VslamPose, lambda m: self.on_pose(convert.pose_from_vslam(m)),
                               depth=50)
        else:
            self.bus.subscribe("robot/drive/odom", drive.Odometry, lambda m: self.on_pose(convert.pose_from_odom(m)),
                               depth=50)
        if s.use_imu_tilt:
            self.bus.subscribe("robot/drive/imu", sensors.Imu, self.on_imu)
        self.tilts: deque[tuple[float, float]] = deque(maxlen=64)  # (stamp, tilt) of the latest IMU readings
        self._bad_run = 0
        self._last_reason = ""
        self._last_frame_wall = time.monotonic()
        self._last_objects = -1e9
        self._last_pose_wall: float | None = None
        self._last: tuple | None = None
        self._cam_cache: dict[tuple[int, int], CameraModel] = {}
        self._warned: set[str] = set()
        self.frame_seq = 0
        self.bus.timer(0.5, self._watch)
        self.log.info("model %s, pose from %s, frames processed at %s px wide", s.model if model else "(none)",
                      s.pose_source, s.process_width or "full")

    # ---- inputs ---------------------------------------------------------------------------------
    def on_imu(self, m: sensors.Imu) -> None:
        self.tilts.append((from_timestamp(m.header.stamp), convert.tilt_from_imu(m)))

    def tilt_at(self, stamp: float) -> float:
        """The IMU tilt nearest the frame's stamp (not the newest: which reading is newest when a frame
        arrives depends on the machine's load), 0 when none is within tilt_max_age."""
        s: VisionSettings = self.settings
        if not s.use_imu_tilt or not self.tilts:
            return 0.0
        t, tilt = min(self.tilts, key=lambda st: abs(st[0] - stamp))
        return tilt if abs(t - stamp) <= s.tilt_max_age else 0.0

    def on_pose(self, p) -> None:
        stamp, pose, cov, ok = p
        if not ok:
            return  # a pose VSLAM does not trust places nothing
        s: VisionSettings = self.settings
        if cov is None:
            cov = np.diag([s.pose_sigma_xy ** 2, s.pose_sigma_xy ** 2, s.pose_sigma_theta ** 2])
        self.poses.add(stamp, pose, cov)
        self._last_pose_wall = time.monotonic()
        self._flush()

    def camera_for(self, w: int, h: int) -> CameraModel:
        if (w, h) not in self._cam_cache:
            self._cam_cache[(w, h)] = CameraModel.from_robot(self.robot.camera, w, h)
        return self._cam_cache[(w, h)]

    def on_frame(self, m: sensors.RgbdFrame) -> None:
        s: VisionSettings = self.settings
        t0 = time.perf_counter()
        self._last_frame_wall = time.monotonic()
        stamp = from_timestamp(m.header.stamp)
        self.frame_seq = m.header.seq
        try:
            rgb, depth = convert.frame_arrays(m)
            if s.process_width and rgb.shape[1] > s.process_width:
                f = rgb.shape[1] // s.process_width
                if f * s.process_width != rgb.shape[1]:
                    raise convert.FrameError(f"frame width {rgb.shape[1]} is not a multiple of process_width "
                                             f"{s.process_width}")
                rgb, depth = downsample(rgb, depth, f)
        except convert.FrameError as e:
            self.bad_frames += 1
            self._warn_once(f"bad frame: {e}")
            result = FrameResult("bad_frame", str(e), [])
            self._publish(m, stamp, result, None, t0)
            self._account(result)
            return
        tilt = self.tilt_at(stamp)
        result = self.recognizer.process(Frame(rgb, depth, self.camera_for(rgb.shape[1], rgb.shape[0]), tilt, stamp))
        self.frames += 1
        self._account(result)
        self._last = (rgb, result, m.header)
        at = self.poses.at(stamp, s.pose_max_gap, edge=s.pose_max_gap / 2) if result.detections else None
        self._publish(m, stamp, result, at, t0)
        if result.detections:
            self.pending.append((stamp, time.monotonic(), result.detections))
            self._flush()
        self._maybe_publish_objects(stamp, changed=False)

    # ---- tracking ----------------------------------------------------------------------------------
    def _flush(self) -> None:
        """Place the pending frames whose pose is known in map and update the tracker; a frame whose pose
        will not come (the poses went past it, or it waited `pose_wait` s) takes the nearest pose within
        half a gap, or is dropped and counted."""
        s: VisionSettings = self.settings
        changed = False
        while self.pending:
            stamp, wall, dets = self.pending[0]
            at = self.poses.at(stamp, s.pose_max_gap)
            if at is None:
                newest = self.poses.newest
                if not ((newest is not None and newest > stamp + s.pose_max_gap)
                        or time.monotonic() - wall > s.pose_wait):
                    break  # its pose may still come
                at = self.poses.at(stamp, s.pose_max_gap, edge=s.pose_max_gap / 2)
            self.pending.popleft()
            if at is None:
                self.no_pose += 1
                continue
            pose, cov = at
            sightings = []
            for d in dets:
                pos, c = to_map(d.position_base, d.covariance_base, pose, cov)
                sightings.append(Sighting(pos, c, d.colour_probabilities, d.shape_probabilities, pose, stamp))
            self.tracker.update(sightings, stamp)
            self.placed += len(sightings)
            changed = True
        if changed:
            self._maybe_publish_objects(self.poses.newest or 0.0, changed=True)

    def _maybe_publish_objects(self, stamp: float, changed: bool) -> None:
        now = time.monotonic()
        if not changed and now - self._last_objects < self.settings.objects_period:
            return
        self._last_objects = now
        msg = vision.TrackedObjects(header=self.header("map", stamp), frame_seq=self.frame_seq)
        for t in self.tracker.objects(confirmed_only=not self.settings.publish_unconfirmed):
            msg.objects.append(convert.tracked_msg(t))
        self.pub_obj.put(msg)

    # ---- outputs -------------------------------------------------------------------------------------
    def _publish(self, m: sensors.RgbdFrame, stamp: float, result: FrameResult, at, t0: float) -> None:
        out = vision.Detections(header=self.header("base_link", stamp), frame_seq=m.header.seq, status=result.status,
                                reason=result.reason)
        for d in result.detections:
            if at is not None:
                pose, cov = at
                pos, c = to_map(d.position_base, d.covariance_base, pose, cov)
                out.detections.append(convert.detection_msg(d, 0, pos, c, pose))
            else:
                out.detections.append(convert.detection_msg(d))
        out.process_time = time.perf_counter() - t0
        self.detections += len(result.detections)
        self.pub_det.put(out)

    def on_debug(self, req: vision.DebugImageRequest) -> vision.DebugImage:
        if self._last is None:
            return vision.DebugImage(ok=False, message="no frame processed yet")
        rgb, result, header = self._last
        rep = vision.DebugImage(header=self.header("camera", from_timestamp(header.stamp)), ok=True,
                                frame_seq=header.seq)
        convert.image_msg(debug.draw(rgb, result), rep.image)
        return rep

    # ---- health ---------------------------------------------------------------------------------------
    def _account(self, result: FrameResult) -> None:
        self.statuses[result.status] += 1
        if result.status == OK:
            self._bad_run = 0
            self._last_reason = ""
        else:
            self._bad_run += 1
            self._last_reason = result.reason
            self._warn_once(f"{result.status}: frames give no detections ({result.reason})", key=result.status)
        self._update_health()

    def _update_health(self) -> None:
        s: VisionSettings = self.settings
        if self.recognizer.model is None:
            self.set_health(State.SERVICE_DEGRADED, f"no trained colour model: {self.model_error}")
            return
        idle = time.monotonic() - self._last_frame_wall
        if idle > s.stale_after:
            self.set_health(State.SERVICE_DEGRADED, f"no camera frames on robot/camera/rgbd for {idle:.0f} s")
            return
        if self._bad_run >= s.bad_frames_to_degrade:
            self.set_health(State.SERVICE_DEGRADED, self._last_reason)
            return
        if self.frames and (self._last_pose_wall is None or time.monotonic() - self._last_pose_wall > s.stale_after):
            key = "robot/vslam/pose" if s.pose_source == "vslam" else "robot/drive/odom"
            self.set_health(State.SERVICE_DEGRADED, f"no trusted pose on {key}: objects are not placed in map")
            return
        self.set_health(State.SERVICE_OK)

    def _watch(self) -> None:
        self._flush()
        self._update_health()

    def _warn_once(self, text: str, key: str | None = None) -> None:
        k = key or text
        if k not in self._warned:
            self._warned.add(k)
            self.log.warning("%s (further ones only counted)", text)

    def counters(self) -> dict[str, int]:
        out = {"frames": self.frames, "detections": self.detections, "bad_frames": self.bad_frames,
               "no_pose": self.no_pose, "sightings_placed": self.placed, "tracks": len(self.tracker.tracks),
               "objects": sum(1 for t in self.tracker.tracks if t.confirmed)}
        for k, v in self.statuses.items():
            if k != OK:
                out[f"frames_{k}"] = v
        return out
