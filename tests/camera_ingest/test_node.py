"""Camera ingest as a process: frames from the stand-in (hw/camera/raw) over real Zenoh."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from runtime.bus import Role
from runtime.clock import to_timestamp
from runtime.msgs import sensors, system
from support.wait import wait_for

pytestmark = pytest.mark.integration


def raw_frame(i: int) -> sensors.RawRgbdFrame:
    m = sensors.RawRgbdFrame(depth_unit_m=0.001, depth_registered=True, device="test", device_time=i / 30)
    to_timestamp(100.0 + i / 30, m.header.stamp)
    rgb = np.zeros((480, 640, 3), np.uint8)
    rgb[..., 0] = i
    depth = np.full((480, 640), 1500, np.uint16)
    depth[:, :10] = 100  # too near: invalid
    depth[:, -10:] = 6000  # too far: invalid
    m.color.width, m.color.height, m.color.encoding, m.color.step, m.color.data = 640, 480, "rgb8", 1920, rgb.tobytes()
    m.depth.width, m.depth.height, m.depth.encoding, m.depth.step, m.depth.data = 640, 480, "16UC1", 1280, depth.tobytes()
    return m


def wait(pred, t=8.0):
    end = time.monotonic() + t
    while time.monotonic() < end and not pred():
        time.sleep(0.02)
    return pred()


def test_publishes_processed_frames_from_the_stand_in(stack):
    stack.start("camera_ingest", ["-m", "camera_ingest"], {"ROBOT_DOWNSAMPLE": "2", "ROBOT_HEALTH_PERIOD": "0.2"})
    replay, obs = stack.bus("replay", Role.SERVICE), stack.bus("observer")
    got, infos, lock = [], [], threading.Lock()

    def on_rgbd(m):
        with lock:
            got.append(m)

    obs.subscribe("robot/camera/rgbd", sensors.RgbdFrame, on_rgbd, depth=10)
    obs.subscribe("robot/camera/info", sensors.CameraInfo, lambda m: infos.append(m))
    statuses = []
    obs.subscribe("robot/health/status/camera_ingest", system.HealthStatus, statuses.append)
    counter = lambda name: statuses[-1].counters.get(name, 0) if statuses else 0  # noqa: E731
    pub = replay.publisher("hw/camera/raw", sensors.RawRgbdFrame)
    wait_for(pub.matched, what="camera ingest's hw/camera/raw subscription")
    pub.put_bytes(b"\x0a\xff\xff")  # garbage first: counted, dropped
    wait_for(lambda: counter("decode_error:hw/camera/raw") == 1, what="the garbage counted as a decode error")
    bad = raw_frame(0)
    bad.color.data = bad.color.data[:-5]  # wrong size: counted, dropped
    pub.put(bad)
    wait_for(lambda: counter("bad_frames") >= 1, what="the short frame counted as bad")
    # hw/camera/raw is latest-wins (a slow consumer skips frames, as from a real camera): one frame at a
    # time, each once the last came out, so all five are processed whatever the machine's load
    for i in range(1, 6):
        pub.put(raw_frame(i))
        wait_for(lambda i=i: len(got) >= i, what=f"processed frame {i} (got {len(got)})")
    m = got[-1]
    assert (m.header.frame_id, m.color.width, m.color.height, m.depth.encoding) == ("camera", 320, 240, "16UC1")
    assert m.header.stamp.seconds == 100
    depth = np.frombuffer(m.depth.data, "<u2").reshape(240, 320)
    assert (depth[:, :5] == 0).all() and (depth[:, -5:] == 0).all() and (depth[:, 10:-10] == 1500).all()
    rgb = np.frombuffer(m.color.data, np.uint8).reshape(240, 320, 3)
    assert rgb[0, 0, 0] == 5
    assert wait(lambda: len(infos) > 0)
    info = infos[-1]
    assert (info.width, info.fx, info.depth_scale) == (320, 262.5, 0.001)
    assert info.pose_base_camera.position.z == pytest.approx(0.29)

    n = len(statuses)
    wait_for(lambda: len(statuses) > n, what="a health report after the frames")
    assert counter("decode_error:hw/camera/raw") == 1 and counter("bad_frames") == 1
    assert statuses[-1].state == system.SERVICE_OK


def test_missing_device_is_degraded_with_what_to_install(stack):
    stack.start("camera_ingest", ["-m", "camera_ingest"], {"ROBOT_DRIVER": "openni2", "ROBOT_RETRY_PERIOD": "0.5"})
    obs = stack.bus("observer")
    statuses = []
    obs.subscribe("robot/health/status/camera_ingest", system.HealthStatus, statuses.append)
    assert wait(lambda: bool(statuses), 4)
    s = statuses[-1]
    assert s.state == system.SERVICE_DEGRADED
    assert s.reason.startswith("no device:") and "openni" in s.reason
    assert "robot/health/camera_ingest" in obs.alive("robot/health/*")  # still running, retrying
