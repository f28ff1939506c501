"""Camera ingest node: driver -> processing (core) -> robot/camera/rgbd and robot/camera/info."""

from __future__ import annotations

import time
from typing import Literal

import numpy as np
from pydantic import Field, field_validator

from camera_ingest import core
from camera_ingest.drivers import DRIVERS, DeviceUnavailable, Driver, RawFrame
from runtime.camera import CameraModel
from runtime.clock import from_timestamp
from runtime.msgs import sensors, system
from runtime.node import Node
from runtime.settings import ServiceSettings


class CameraIngestSettings(ServiceSettings):
    service: str = "camera_ingest"
    driver: Literal["replay", "openni2", "realsense"] = "replay"
    downsample: int = Field(1, description="integer downsampling factor: 1, 2 or 4")
    max_rate: float = Field(0.0, ge=0, description="publish at most this many frames/s (0: every frame)")
    retry_period: float = Field(2.0, gt=0, description="seconds between attempts to open a missing device")
    stale_after: float = Field(2.0, gt=0, description="degraded when no frame came for this long [s]")
    # Depth camera offset from the colour camera along x_optical [m], for devices that deliver
    # unregistered depth (Kinect-like baseline); used only when a frame says it is unregistered.
    depth_baseline: float = -0.025

    @field_validator("downsample")
    @classmethod
    def _factor(cls, v: int) -> int:
        if v not in (1, 2, 4):
            raise ValueError("must be 1, 2 or 4")
        return v


class ReplayDriver(Driver):
    """The stand-in: device-level frames on hw/camera/raw from the replay service."""

    name = "replay"

    def __init__(self, bus, log):
        self.bus, self.log = bus, log
        self.invalid = 0

    def start(self, on_frame) -> None:
        def on_raw(m: sensors.RawRgbdFrame) -> None:
            c, d = m.color, m.depth
            ch = {"rgb8": 3, "bgr8": 3, "mono8": 1}.get(c.encoding)
            problem = ""
            if ch is None or d.encoding != "16UC1":
                problem = f"unsupported encodings {c.encoding!r}/{d.encoding!r} (rgb8|bgr8|mono8, 16UC1)"
            elif len(c.data) != c.width * c.height * ch or len(d.data) != d.width * d.height * 2:
                problem = f"image sizes do not match {c.width}x{c.height} / {d.width}x{d.height}"
            if problem:
                self.invalid += 1
                if self.invalid == 1:
                    self.log.warning("hw/camera/raw: dropping frame: %s (further ones only counted)", problem)
                return
            shape = (c.height, c.width, 3) if ch == 3 else (c.height, c.width)
            colour = np.frombuffer(c.data, np.uint8).reshape(shape)
            depth = np.frombuffer(d.data, "<u2").reshape(d.height, d.width)
            on_frame(RawFrame(colour, c.encoding, depth, m.depth_unit_m or 0.001, m.depth_registered,
                              from_timestamp(m.header.stamp), m.device_time, m.device or "replay"))

        self.bus.subscribe("hw/camera/raw", sensors.RawRgbdFrame, on_raw)


class CameraIngestNode(Node):
    name = "camera_ingest"

    def setup(self) -> None:
        s: CameraIngestSettings = self.settings
        cam = self.robot.camera
        self.cfg = core.ProcessConfig(cam.depth_min, cam.depth_max, s.downsample)
        self.K = CameraModel.from_robot(cam)
        self.limiter = core.RateLimiter(s.max_rate)
        self.pub_rgbd = self.bus.publisher("robot/camera/rgbd", sensors.RgbdFrame)
        self.pub_info = self.bus.publisher("robot/camera/info", sensors.CameraInfo)
        self.frames_in = self.frames_out = self.rate_limited = self.bad_frames = 0
        self._last_frame = time.monotonic()
        self._warned: set[str] = set()
        self.driver: Driver | None = None
        self._open_driver()
        self.bus.timer(0.5, self._watch)

    def _open_driver(self) -> None:
        s: CameraIngestSettings = self.settings
        drv = ReplayDriver(self.bus, self.log) if s.driver == "replay" else DRIVERS[s.driver](self.K.width, self.K.height)
        try:
            drv.start(self._on_frame)
        except DeviceUnavailable as e:
            self.set_health(system.SERVICE_DEGRADED, f"no device: {e}")
            self.bus.call_later(s.retry_period, self._open_driver)
            return
        self.driver = drv
        self._last_frame = time.monotonic()
        self.log.info("driver %s started", drv.name)

    def _watch(self) -> None:
        if self.driver is None:
            return
        idle = time.monotonic() - self._last_frame
        if idle > self.settings.stale_after:
            self.set_health(system.SERVICE_DEGRADED, f"no frames from the {self.driver.name} driver for {idle:.0f} s")

    def _on_frame(self, f: RawFrame) -> None:
        self.frames_in += 1
        self._last_frame = time.monotonic()
        stamp = f.stamp or self.clock.now()
        if not self.limiter.admit(stamp):
            self.rate_limited += 1
            return
        try:
            rgb, depth_mm = self.process(f)
        except ValueError as e:
            self.bad_frames += 1
            if str(e) not in self._warned:  # once per reason, then only counted
                self._warned.add(str(e))
                self.log.warning("dropping frame from %s: %s (further ones only counted)", f.device, e)
            return
        self.publish(rgb, depth_mm, stamp)
        if self.health[0] != system.SERVICE_OK:
            self.set_health(system.SERVICE_OK)

    def process(self, f: RawFrame) -> tuple[np.ndarray, np.ndarray]:
        rgb = core.to_rgb(f.colour, f.colour_encoding)
        depth_mm = core.depth_to_mm(f.depth, f.depth_unit_m, self.cfg.depth_min, self.cfg.depth_max)
        if (rgb.shape[1], rgb.shape[0]) != (self.K.width, self.K.height):
            raise ValueError(f"colour is {rgb.shape[1]}x{rgb.shape[0]}, the robot description says "
                             f"{self.K.width}x{self.K.height}")
        if not f.depth_registered:
            T = np.eye(4)
            T[0, 3] = -self.settings.depth_baseline  # colour <- depth
            K_d = CameraModel(self.K.fx, self.K.fy, self.K.cx, self.K.cy, depth_mm.shape[1], depth_mm.shape[0])
            depth_mm = core.register_depth(depth_mm, K_d, self.K, T)
        elif depth_mm.shape != rgb.shape[:2]:
            raise ValueError(f"registered depth {depth_mm.shape} does not match colour {rgb.shape[:2]}")
        return core.downsample(rgb, depth_mm, self.cfg.downsample)

    def publish(self, rgb: np.ndarray, depth_mm: np.ndarray, stamp: float) -> None:
        h, w = depth_mm.shape
        header = self.header("camera", stamp)
        m = sensors.RgbdFrame(header=header, depth_scale=0.001)
        m.color.width, m.color.height, m.color.encoding, m.color.step = w, h, "rgb8", w * 3
        m.color.data = np.ascontiguousarray(rgb).tobytes()
        m.depth.width, m.depth.height, m.depth.encoding, m.depth.step = w, h, "16UC1", w * 2
        m.depth.data = depth_mm.astype("<u2").tobytes()
        self.pub_rgbd.put(m)
        self.pub_info.put(self.camera_info(stamp))
        self.frames_out += 1

    def camera_info(self, stamp: float) -> sensors.CameraInfo:
        K = self.K.downsampled(self.cfg.downsample)
        cam = self.robot.camera
        info = sensors.CameraInfo(header=self.header("camera", stamp), width=K.width, height=K.height, fx=K.fx,
                                  fy=K.fy, cx=K.cx, cy=K.cy, distortion_model="none", depth_scale=0.001,
                                  depth_min=cam.depth_min, depth_max=cam.depth_max)
        T = cam.T_base_camera()
        p = info.pose_base_camera
        p.position.x, p.position.y, p.position.z = T[:3, 3]
        qw, qx, qy, qz = _quat(T[:3, :3])
        p.orientation.w, p.orientation.x, p.orientation.y, p.orientation.z = qw, qx, qy, qz
        return info

    def shutdown(self) -> None:
        if self.driver is not None:
            self.driver.stop()

    def counters(self) -> dict[str, int]:
        invalid = getattr(self.driver, "invalid", 0)
        return {"frames_in": self.frames_in, "frames_out": self.frames_out, "rate_limited": self.rate_limited,
                "bad_frames": self.bad_frames + invalid}


def _quat(R: np.ndarray) -> tuple[float, float, float, float]:
    """Rotation matrix to unit quaternion (w, x, y, z)."""
    w = np.sqrt(max(0.0, 1.0 + R[0, 0] + R[1, 1] + R[2, 2])) / 2
    x = np.sqrt(max(0.0, 1.0 + R[0, 0] - R[1, 1] - R[2, 2])) / 2
    y = np.sqrt(max(0.0, 1.0 - R[0, 0] + R[1, 1] - R[2, 2])) / 2
    z = np.sqrt(max(0.0, 1.0 - R[0, 0] - R[1, 1] + R[2, 2])) / 2
    x = float(np.copysign(x, R[2, 1] - R[1, 2]))
    y = float(np.copysign(y, R[0, 2] - R[2, 0]))
    z = float(np.copysign(z, R[1, 0] - R[0, 1]))
    return float(w), x, y, z
