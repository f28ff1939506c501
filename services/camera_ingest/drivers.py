"""RGB-D drivers behind one small interface: OpenNI2, RealSense, and the replay stand-in.

A driver delivers `RawFrame`s to a callback. A missing device or library raises
`DeviceUnavailable` with what to install or plug in; the node reports "degraded: no device" and
retries.
"""

from __future__ import annotations

import threading
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np


@dataclass
class RawFrame:
    colour: np.ndarray  # (H, W, 3) uint8 or (H, W) mono
    colour_encoding: str  # rgb8 / bgr8 / mono8
    depth: np.ndarray  # (H, W) device units
    depth_unit_m: float
    depth_registered: bool
    stamp: float  # robot clock [s] at capture; 0 = unknown
    device_time: float
    device: str


class DeviceUnavailable(RuntimeError):
    """No device, or no library to talk to it; the message says what to install or plug in."""


class Driver(ABC):
    """An RGB-D source: `start` delivers RawFrames to `on_frame` until `stop`."""

    name = "driver"

    @abstractmethod
    def start(self, on_frame: Callable[[RawFrame], None]) -> None:
        """Open the device and start delivering; DeviceUnavailable if it cannot be opened."""

    def stop(self) -> None:  # noqa: B027 (optional: drivers without resources need nothing)
        """Stop delivering and release the device."""


class _ThreadedDriver(Driver):
    """A device polled in a thread of its own, at the given resolution and frame rate."""

    def __init__(self, width: int = 640, height: int = 480, fps: int = 30) -> None:
        self.width, self.height, self.fps = width, height, fps
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    @abstractmethod
    def _open(self) -> None:
        """Open the device (DeviceUnavailable with what to install or plug in)."""

    @abstractmethod
    def _read(self) -> RawFrame | None:
        """Block for the next frame (None on a timeout)."""

    def _close(self) -> None:  # noqa: B027 (optional hook)
        """Release the device."""

    def start(self, on_frame: Callable[[RawFrame], None]) -> None:
        self._open()
        self._stop.clear()

        def loop() -> None:
            while not self._stop.is_set():
                f = self._read()
                if f is not None:
                    on_frame(f)
            self._close()

        self._thread = threading.Thread(target=loop, name=f"camera-{self.name}", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=1.0)


class OpenNI2Driver(_ThreadedDriver):
    """PrimeSense / Kinect / Xtion through OpenNI2 (`openni` bindings + Debian's libopenni2-0)."""

    name = "openni2"

    def _open(self) -> None:
        try:
            from openni import openni2  # type: ignore[import-not-found]
        except ImportError:
            raise DeviceUnavailable("OpenNI2 Python bindings missing: `pip install openni` and "
                                    "`apt-get install libopenni2-0`") from None
        try:
            openni2.initialize()
            self._dev = openni2.Device.open_any()
        except Exception as e:
            raise DeviceUnavailable(f"no OpenNI2 device ({e}): plug in the PrimeSense/Kinect/Xtion, "
                                    f"check `lsusb` and udev permissions") from None
        self._openni2 = openni2
        self._depth = self._dev.create_depth_stream()
        self._colour = self._dev.create_color_stream()
        self._dev.set_image_registration_mode(openni2.IMAGE_REGISTRATION_DEPTH_TO_COLOR)
        self._depth.start()
        self._colour.start()

    def _read(self) -> RawFrame | None:
        d = self._depth.read_frame()
        c = self._colour.read_frame()
        depth = np.frombuffer(d.get_buffer_as_uint16(), np.uint16).reshape(d.height, d.width)
        colour = np.frombuffer(c.get_buffer_as_uint8(), np.uint8).reshape(c.height, c.width, 3)
        return RawFrame(colour.copy(), "rgb8", depth.copy(), 0.001, True, 0.0, d.timestamp * 1e-6, "openni2")

    def _close(self) -> None:
        for s in (self._depth, self._colour):
            s.stop()
        self._openni2.unload()


class RealSenseDriver(_ThreadedDriver):
    """Intel RealSense through `pyrealsense2` (aligned to colour by the SDK)."""

    name = "realsense"

    def _open(self) -> None:
        try:
            import pyrealsense2 as rs  # type: ignore[import-not-found]
        except ImportError:
            raise DeviceUnavailable("RealSense SDK missing: `pip install pyrealsense2`") from None
        self._rs = rs
        self._pipe = rs.pipeline()
        cfg = rs.config()
        cfg.enable_stream(rs.stream.depth, self.width, self.height, rs.format.z16, self.fps)
        cfg.enable_stream(rs.stream.color, self.width, self.height, rs.format.rgb8, self.fps)
        try:
            prof = self._pipe.start(cfg)
        except Exception as e:
            raise DeviceUnavailable(f"no RealSense device ({e}): plug it into a USB 3 port") from None
        self._scale = prof.get_device().first_depth_sensor().get_depth_scale()
        self._align = rs.align(rs.stream.color)

    def _read(self) -> RawFrame | None:
        frames = self._align.process(self._pipe.wait_for_frames(1000))
        d, c = frames.get_depth_frame(), frames.get_color_frame()
        if not d or not c:
            return None
        return RawFrame(np.asanyarray(c.get_data()).copy(), "rgb8", np.asanyarray(d.get_data()).copy(),
                        self._scale, True, 0.0, d.get_timestamp() * 1e-3, "realsense")

    def _close(self) -> None:
        self._pipe.stop()


DRIVERS = {"openni2": OpenNI2Driver, "realsense": RealSenseDriver}
