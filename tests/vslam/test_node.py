"""The VSLAM node on the in-process bus (wiring), and as a process over real Zenoh."""

from __future__ import annotations

import subprocess
import sys
import threading
import time

import numpy as np
import pytest
import vslam_helpers as H  # noqa: I001

import mam.convert
from runtime.bus import Hub, InProcBus, Qos, Role
from runtime.clock import to_timestamp
from runtime.msgs import common, drive, sensors, slam, system
from support.wait import wait_for
from vslam.node import VslamNode, VslamSettings


def rgbd_msg(seq, i, t0=10.0, width=None) -> sensors.RgbdFrame:
    rgb = seq.rgb[i]
    depth_mm = np.round(seq.depth[i] * 1000).astype("<u2")
    if width is not None:  # a frame of another size
        rgb = np.zeros((width * 3 // 4, width, 3), np.uint8)
        depth_mm = np.zeros(rgb.shape[:2], "<u2")
    h, w = depth_mm.shape
    m = sensors.RgbdFrame(depth_scale=0.001)
    m.header.frame_id = "camera"
    to_timestamp(t0 + i / H.RATE, m.header.stamp)
    m.color.width, m.color.height, m.color.encoding, m.color.step, m.color.data = w, h, "rgb8", w * 3, rgb.tobytes()
    m.depth.width, m.depth.height, m.depth.encoding, m.depth.step = w, h, "16UC1", w * 2
    m.depth.data = depth_mm.tobytes()
    return m


def odom_msg(seq, i, t0=10.0) -> drive.Odometry:
    m = drive.Odometry(child_frame_id="base_link")
    to_timestamp(t0 + i / H.RATE, m.header.stamp)
    x, y, th = seq.poses[i]
    m.pose_odom_base.x, m.pose_odom_base.y, m.pose_odom_base.theta = x, y, th
    return m




class Rig:
    def __init__(self, **settings):
        self.hub = Hub()
        self.node = VslamNode(InProcBus("vslam", self.hub), VslamSettings(health_period=0.2, map_period=0.2, local_ba="inline", **settings))
        self.cam = InProcBus("camera_ingest", self.hub)
        self.bridge = InProcBus("motor_bridge", self.hub)
        self.obs = InProcBus("observer", self.hub, Role.EVALUATOR)
        self.lock = threading.Lock()
        self.poses, self.tracking, self.points, self.health = [], [], [], []
        for key, t, lst in (("robot/vslam/pose", slam.VslamPose, self.poses),
                            ("robot/vslam/tracking", slam.TrackingState, self.tracking),
                            ("robot/vslam/map_points", slam.MapPoints, self.points),
                            ("robot/health/status/vslam", system.HealthStatus, self.health)):
            self.obs.subscribe(key, t, lambda m, lst=lst: self._add(lst, m), qos=Qos.RELIABLE, depth=1000)
        self.pub_rgbd = self.cam.publisher("robot/camera/rgbd", sensors.RgbdFrame)
        self.pub_odom = self.bridge.publisher("robot/drive/odom", drive.Odometry)
        self.node.start()

    def _add(self, lst, m):
        with self.lock:
            lst.append(m)

    def feed(self, seq, i, **kw):
        """One frame (with odometry), and wait until the node has tracked it."""
        n = len(self.tracking)
        self.pub_odom.put(odom_msg(seq, i))
        self.pub_rgbd.put(rgbd_msg(seq, i, **kw))
        wait_for(lambda: len(self.tracking) > n or self.node.skipped + self.node.bad_frames > self._bad, 20,
                 f"frame {i} tracked")
        self._bad = self.node.skipped + self.node.bad_frames

    _bad = 0

    def close(self):
        self.node.stop()
        for b in (self.cam, self.bridge, self.obs):
            b.close()


@pytest.fixture
def rig():
    r = Rig()
    yield r
    r.close()


def test_node_publishes_pose_tracking_and_versioned_map_points(rig):
    seq = H.corridor()
    # the snapshot goes out on the first map tick with points; the frames tracked after it change the
    # points (times visible and found), so a delta must follow however fast the frames were tracked
    for i in range(6):
        rig.feed(seq, i)
    wait_for(lambda: len(rig.points) >= 1, 10, "the first map-point message")
    for i in range(6, 12):
        rig.feed(seq, i)
    wait_for(lambda: len(rig.points) >= 2, 10, "two map-point messages")
    with rig.lock:
        tracking, poses, points = list(rig.tracking), list(rig.poses), list(rig.points)
    assert [t.state for t in tracking] == [slam.TRACKING_STATE_OK] * 12
    assert all(t.associated_map_points == t.inliers >= 100 for t in tracking)
    assert len({t.map_id for t in tracking}) == 1
    assert len(poses) == 12 and poses[0].header.frame_id == "map"
    # pose_map_base: the robot drove 0.55 m forward along x from the map origin
    p = poses[-1].pose2d_map_base
    assert p.x == pytest.approx(seq.poses[11][0] - seq.poses[0][0], abs=0.03) and abs(p.y) < 0.03
    assert poses[-1].pose_map_base.position.z == pytest.approx(0.0, abs=0.03)
    # versioned: a full snapshot first, then deltas one version apart
    assert points[0].version.full_snapshot and points[0].version.version == 1
    for a, b in zip(points, points[1:], strict=False):
        assert not b.version.full_snapshot and b.version.base_version == a.version.version == b.version.version - 1
        assert b.version.map_id == points[0].version.map_id == tracking[0].map_id
    # a receiver applying the deltas holds what the snapshot queryable gives
    held = {}
    for m in points:
        s = mam.convert.from_msg(m)
        if m.version.full_snapshot:
            held = {}
        for j, pid in enumerate(s.ids.tolist()):
            held[pid] = (tuple(s.positions[j]), int(s.n_visible[j]), int(s.n_found[j]))
        for pid in m.version.removed_ids:
            held.pop(pid, None)
    done = threading.Event()
    rig.node.bus.call_later(0.0, lambda: (rig.node._publish_map(), done.set()))  # flush pending changes
    wait_for(done.is_set, 5, "flush")
    wait_for(lambda: rig.points[-1].version.version == rig.node.version, 5, "the last delta")
    with rig.lock:
        for m in rig.points[len(points):]:
            s = mam.convert.from_msg(m)
            for j, pid in enumerate(s.ids.tolist()):
                held[pid] = (tuple(s.positions[j]), int(s.n_visible[j]), int(s.n_found[j]))
            for pid in m.version.removed_ids:
                held.pop(pid, None)
    snap = rig.obs.query("robot/vslam/map_points/snapshot", common.SnapshotRequest(), slam.MapPoints)
    assert snap.version.full_snapshot and snap.total == len(held)
    s = mam.convert.from_msg(snap)
    assert {pid: (tuple(s.positions[j]), int(s.n_visible[j]), int(s.n_found[j]))
            for j, pid in enumerate(s.ids.tolist())} == held
    from runtime import codec

    assert codec.from_ndarray(snap.descriptors).shape == (snap.total, 32)
    assert codec.from_ndarray(snap.observations).min() >= 1


def test_node_counts_bad_frames_and_says_why_in_its_health(rig):
    seq = H.corridor()
    for i in range(3):
        rig.feed(seq, i)
    rig.feed(seq, 3, width=640)  # the camera delivers 640x480, the node expects 320x240
    bad = rig.cam.publisher("robot/camera/rgbd", sensors.RgbdFrame)
    m = rgbd_msg(seq, 4)
    m.color.data = m.color.data[:-7]
    bad.put(m)
    wait_for(lambda: rig.node.bad_frames == 1, 5, "bad frame counted")
    wait_for(lambda: rig.health and rig.health[-1].counters.get("size_mismatch") == 1, 5, "health counters")
    with rig.lock:
        degraded = [h for h in rig.health if h.state == system.SERVICE_DEGRADED]
    assert degraded and "640x480" in degraded[0].reason and "ROBOT_WIDTH" in degraded[0].reason
    rig.feed(seq, 5)  # the next good frame tracks again
    assert rig.tracking[-1].state == slam.TRACKING_STATE_OK


@pytest.mark.integration
@pytest.mark.timeout(600)
def test_vslam_process_over_zenoh_tracks_and_saves_its_map(stack, tmp_path):
    seq = H.corridor()
    stack.start("vslam", ["-m", "vslam"], {"ROBOT_MAP_PERIOD": "0.5"})
    cam, obs = stack.bus("camera_ingest", Role.SERVICE), stack.bus("observer")
    got, points = [], []
    obs.subscribe("robot/vslam/tracking", slam.TrackingState, got.append, qos=Qos.RELIABLE, depth=100)
    obs.subscribe("robot/vslam/map_points", slam.MapPoints, points.append, qos=Qos.RELIABLE, depth=100)
    pub = cam.publisher("robot/camera/rgbd", sensors.RgbdFrame)
    time.sleep(0.5)
    for i in range(8):  # one at a time (camera frames are latest-wins); the first one may wait for numba's JIT
        n = len(got)
        pub.put(rgbd_msg(seq, i))
        wait_for(lambda n=n: len(got) > n, 90, f"tracking of frame {i}")
    assert len(got) == 8 and all(t.state == slam.TRACKING_STATE_OK for t in got), [t.state for t in got]
    wait_for(lambda: points, 30, "map points")
    assert points[0].version.full_snapshot and points[0].total > 100
    out = tmp_path / "saved"
    r = subprocess.run([sys.executable, "-m", "robotctl", "vslam", "save", str(out), "--connect", stack.endpoint],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stdout + r.stderr
    assert (out / "map.json").is_file() and (out / "map.npz").is_file()
    assert got[-1].map_id in r.stdout
