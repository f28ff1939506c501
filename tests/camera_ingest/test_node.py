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


def put_until(pub, msg, seen, what: str, every: float = 1.0) -> None:
    """Put `msg` until `seen()` holds, again every `every` s.

    hw/camera/raw is latest-wins (congestion control DROP, as a real camera's frames): on a loaded machine
    Zenoh may drop a 1.5 MB frame's fragments, so a test that needs one frame through sends it again.
    """
    last = [-every]

    def attempt():
        if seen():
            return True
        if time.monotonic() - last[0] >= every:
            last[0] = time.monotonic()
            pub.put(msg) if not isinstance(msg, bytes) else pub.put_bytes(msg)
        return False

    wait_for(attempt, 20, what)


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
    put_until(pub, b"\x0a\xff\xff", lambda: counter("decode_error:hw/camera/raw") >= 1,
              "the garbage counted as a decode error")  # garbage first: counted, dropped
    bad = raw_frame(0)
    bad.color.data = bad.color.data[:-5]  # wrong size: counted, dropped
    put_until(pub, bad, lambda: counter("bad_frames") >= 1, "the short frame counted as bad")
    # one frame at a time, each once the last came out (latest-wins: a slow consumer skips frames)
    for i in range(1, 6):
        put_until(pub, raw_frame(i), lambda i=i: any(g.color.data[0] == i for g in got),
                  f"processed frame {i} (got {len(got)})")
    with lock:
        firsts = [g.color.data[0] for g in got]
    assert set(firsts) == {1, 2, 3, 4, 5}  # nothing of the bad frame (0) came out
    m = got[-1]
    assert (m.header.frame_id, m.color.width, m.color.height, m.depth.encoding) == ("camera", 320, 240, "16UC1")
    assert m.header.stamp.seconds == 100
    depth = np.frombuffer(m.depth.data, "<u2").reshape(240, 320)
    assert (depth[:, :5] == 0).all() and (depth[:, -5:] == 0).all() and (depth[:, 10:-10] == 1500).all()
    rgb = np.frombuffer(m.color.data, np.uint8).reshape(240, 320, 3)
    assert rgb[0, 0, 0] == 5
    wait_for(lambda: infos, what="camera info")
    info = infos[-1]
    assert (info.width, info.fx, info.depth_scale) == (320, 262.5, 0.001)
    assert info.pose_base_camera.position.z == pytest.approx(0.29)

    n = len(statuses)
    wait_for(lambda: len(statuses) > n, what="a health report after the frames")
    assert counter("decode_error:hw/camera/raw") >= 1 and counter("bad_frames") >= 1  # sent again if dropped
    assert statuses[-1].state == system.SERVICE_OK


def test_missing_device_is_degraded_with_what_to_install(stack):
    stack.start("camera_ingest", ["-m", "camera_ingest"], {"ROBOT_DRIVER": "openni2", "ROBOT_RETRY_PERIOD": "0.5"})
    obs = stack.bus("observer")
    statuses = []
    obs.subscribe("robot/health/status/camera_ingest", system.HealthStatus, statuses.append)
    wait_for(lambda: statuses, what="a health report")
    s = statuses[-1]
    assert s.state == system.SERVICE_DEGRADED
    assert s.reason.startswith("no device:") and "openni" in s.reason
    assert "robot/health/camera_ingest" in obs.alive("robot/health/*")  # still running, retrying
