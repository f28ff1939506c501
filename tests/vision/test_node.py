"""The vision node on the in-process bus: rendered frames and poses in, detections and tracked objects out."""

from __future__ import annotations

import math
import threading

import numpy as np
import pytest
from vision_helpers import CAM, ROBOT, capture, obj, world

from runtime.bus import Hub, InProcBus, Qos, Role
from runtime.clock import to_timestamp
from runtime.msgs import sensors, slam, system, vision
from support.wait import wait_for
from vision.node import VisionNode, VisionSettings

POSE_MAP = (1.0, 2.0, 0.5)  # the robot in map; the world frame of the rendered scene is base-aligned




def rgbd_msg(rgb, depth_m, stamp, seq) -> sensors.RgbdFrame:
    m = sensors.RgbdFrame(depth_scale=0.001)
    to_timestamp(stamp, m.header.stamp)
    m.header.seq, m.header.frame_id = seq, "camera"
    h, w = depth_m.shape
    mm = np.clip(np.round(depth_m * 1000), 0, 65535).astype("<u2")
    m.color.width, m.color.height, m.color.encoding, m.color.step, m.color.data = w, h, "rgb8", w * 3, rgb.tobytes()
    m.depth.width, m.depth.height, m.depth.encoding, m.depth.step, m.depth.data = w, h, "16UC1", w * 2, mm.tobytes()
    return m


def pose_msg(stamp, pose) -> slam.VslamPose:
    m = slam.VslamPose(state=slam.TRACKING_STATE_OK)
    to_timestamp(stamp, m.header.stamp)
    m.pose2d_map_base.x, m.pose2d_map_base.y, m.pose2d_map_base.theta = pose
    return m


class Rig:
    def __init__(self, **settings):
        self.hub = Hub()
        self.node = VisionNode(InProcBus("vision", self.hub), VisionSettings(health_period=0.1, **settings), robot=ROBOT)
        self.cam_bus = InProcBus("camera_ingest", self.hub)
        self.vslam = InProcBus("vslam", self.hub)
        self.obs = InProcBus("observer", self.hub, Role.EVALUATOR)
        self.lock = threading.Lock()
        self.dets: list[vision.Detections] = []
        self.objs: list[vision.TrackedObjects] = []
        self.health: list[system.HealthStatus] = []
        for key, t, lst in (("robot/vision/detections", vision.Detections, self.dets),
                            ("robot/vision/objects", vision.TrackedObjects, self.objs),
                            ("robot/health/status/vision", system.HealthStatus, self.health)):
            self.obs.subscribe(key, t, lambda m, lst=lst: self._add(lst, m), qos=Qos.RELIABLE)
        self.frames = self.cam_bus.publisher("robot/camera/rgbd", sensors.RgbdFrame)
        self.poses = self.vslam.publisher("robot/vslam/pose", slam.VslamPose)
        self.node.start()

    def _add(self, lst, m):
        with self.lock:
            lst.append(m)

    def send(self, m: sensors.RgbdFrame) -> vision.Detections:
        """Publish a frame and wait for its detections (robot/camera/rgbd is latest-wins: pace like a camera)."""
        n = len(self.dets)
        self.frames.put(m)
        wait_for(lambda: len(self.dets) > n, what=f"the detections of frame {m.header.seq}")
        return self.dets[-1]

    def close(self):
        self.node.stop()
        for b in (self.cam_bus, self.vslam, self.obs):
            b.close()


@pytest.fixture
def rig():
    r = Rig()
    yield r
    r.close()


def test_frames_become_detections_and_one_tracked_object_in_map(rig):
    w = world([obj("cube", "red", 0.6, 0.05)])
    for i in range(5):
        stamp = 10.0 + 0.1 * i
        rgb, depth = capture(w, seed=i)
        rig.poses.put(pose_msg(stamp - 0.05, POSE_MAP))
        rig.send(rgbd_msg(rgb, depth, stamp, i + 1))
        rig.poses.put(pose_msg(stamp + 0.05, POSE_MAP))  # the pose after the frame: it can be placed
    d = rig.dets[-1]
    assert d.status == "ok" and d.frame_seq == 5 and d.header.stamp.seconds == 10
    assert [x.label for x in d.detections] == ["red_cube"]
    x = d.detections[0]
    assert x.in_map and len(x.position_covariance) == 4
    c, s = math.cos(POSE_MAP[2]), math.sin(POSE_MAP[2])
    tx, ty = POSE_MAP[0] + c * 0.6 - s * 0.05, POSE_MAP[1] + s * 0.6 + c * 0.05
    wait_for(lambda: rig.objs and rig.objs[-1].objects and rig.objs[-1].objects[0].sightings == 5,
             what="a tracked object seen 5 times")
    objs = rig.objs[-1].objects
    assert len(objs) == 1
    o = objs[0]
    assert (o.label, o.colour, o.shape, o.hollow, o.confirmed) == ("red_cube", "red", "cube", False, True)
    assert o.sightings == 5 and o.probability > 0.5
    assert math.hypot(o.position_map.x - tx, o.position_map.y - ty) < 0.02
    assert 0 < o.position_sigma < 0.02 and len(o.position_covariance) == 4
    assert (o.first_seen_from.x, o.first_seen_from.y) == pytest.approx(POSE_MAP[:2])
    assert o.first_seen.seconds == 10 and rig.objs[-1].header.frame_id == "map"


def test_a_frame_waits_for_its_pose():
    """VSLAM may finish a frame after vision: the sighting is placed once the pose after it arrives. (A frame
    waits `pose_wait` of wall time; a loaded machine took more than the default 1 s over the three frames
    and dropped the first, so the wait here is long.)"""
    rig = Rig(pose_wait=60.0)
    try:
        w = world([obj("ball", "blue", 0.7, 0.0)])
        for i in range(3):
            rgb, depth = capture(w, seed=i)
            rig.send(rgbd_msg(rgb, depth, 20.0 + 0.1 * i, i + 1))
        assert not any(x.in_map for m in rig.dets for x in m.detections)  # no pose yet
        assert rig.node.tracker.tracks == []
        for t in (19.95, 20.05, 20.15, 20.25):
            rig.poses.put(pose_msg(t, POSE_MAP))
        wait_for(lambda: rig.objs and rig.objs[-1].objects, what="the object once poses came")
        assert rig.objs[-1].objects[0].label == "blue_ball" and rig.objs[-1].objects[0].sightings == 3
        assert rig.node.no_pose == 0
    finally:
        rig.close()


def test_a_frame_whose_pose_never_comes_is_dropped_and_counted():
    rig = Rig(pose_wait=0.2)
    try:
        rgb, depth = capture(world([obj("ball", "blue", 0.7, 0.0)]))
        rig.send(rgbd_msg(rgb, depth, 30.0, 1))
        wait_for(lambda: rig.node.no_pose == 1, what="the frame dropped for want of a pose")
        assert rig.node.tracker.tracks == [] and not rig.node.pending
    finally:
        rig.close()


def test_bad_frames_are_counted_reported_and_lose_nothing(rig):
    w = world([obj("cube", "red", 0.6, 0.05)])
    rgb, depth = capture(w)
    bad = rgbd_msg(rgb, depth, 5.0, 1)
    bad.depth.data = bad.depth.data[:-10]
    rig.send(bad)
    for i in range(3):  # frames without any depth
        rig.send(rgbd_msg(rgb, np.zeros_like(depth), 5.1 + 0.1 * i, 2 + i))
    assert rig.dets[0].status == "bad_frame" and "depth data" in rig.dets[0].reason
    assert [m.status for m in rig.dets[1:4]] == ["no_depth"] * 3
    assert all(len(m.detections) == 0 for m in rig.dets)
    wait_for(lambda: rig.health and rig.health[-1].state == system.SERVICE_DEGRADED
             and "no depth" in rig.health[-1].reason and rig.health[-1].counters.get("frames_no_depth") == 3,
             what="degraded: no depth")
    h = rig.health[-1]
    assert h.counters["bad_frames"] == 1 and h.counters["frames_no_depth"] == 3
    rig.poses.put(pose_msg(5.45, POSE_MAP))
    for i in range(3):  # good frames again: health recovers
        rig.send(rgbd_msg(rgb, depth, 5.5 + 0.1 * i, 10 + i))
        rig.poses.put(pose_msg(5.55 + 0.1 * i, POSE_MAP))
    wait_for(lambda: rig.health[-1].state == system.SERVICE_OK, what="ok again")
    assert rig.dets[-1].detections[0].label == "red_cube"


@pytest.mark.parametrize("case,status,reason", [("over", "over_exposed", "over-exposed"),
                                                 ("under", "under_exposed", "under-exposed"),
                                                 ("wall", "no_floor", "floor not in view")])
def test_unusable_images_put_the_reason_in_the_health_status(rig, case, status, reason):
    """Blown-out or dark pictures, a camera facing a wall: no detections, the reason in the health status."""
    if case == "wall":
        rgb, depth = capture(world([], wall_at=0.45))
    else:
        rgb, depth = capture(world([obj("cube", "red", 0.6, 0.05)]))
        rgb = np.full_like(rgb, 255) if case == "over" else (rgb // 20).astype(np.uint8)
    for i in range(3):
        rig.poses.put(pose_msg(3.0 + 0.1 * i, POSE_MAP))
        m = rig.send(rgbd_msg(rgb, depth, 3.0 + 0.1 * i, i + 1))
        assert (m.status, len(m.detections)) == (status, 0) and reason in m.reason
    wait_for(lambda: rig.health and rig.health[-1].state == system.SERVICE_DEGRADED
             and reason in rig.health[-1].reason and rig.health[-1].counters.get(f"frames_{status}") == 3,
             what=f"degraded: {reason}")
    assert rig.node.tracker.tracks == []


def test_the_debug_image_on_request(rig):
    q = InProcBus("robotctl", rig.hub, Role.TOOL)
    rep = q.query("robot/vision/debug", vision.DebugImageRequest(), vision.DebugImage, timeout=2.0)
    assert not rep.ok and "no frame" in rep.message
    rgb, depth = capture(world([obj("cylinder", "orange", 0.6, 0.0)]))
    rig.send(rgbd_msg(rgb, depth, 1.0, 7))
    rep = q.query("robot/vision/debug", vision.DebugImageRequest(), vision.DebugImage, timeout=2.0)
    assert rep.ok and rep.frame_seq == 7 and rep.image.encoding == "rgb8"
    img = np.frombuffer(rep.image.data, np.uint8).reshape(rep.image.height, rep.image.width, 3)
    assert img.shape == (480, 640, 3)
    # the outline is drawn (magenta) around the object
    assert ((img[..., 0] == 255) & (img[..., 1] == 0) & (img[..., 2] == 255)).sum() > 50
    q.close()


def test_a_missing_model_is_degraded_and_gives_no_detections(tmp_path):
    r = Rig(model=tmp_path / "none.json")
    try:
        wait_for(lambda: r.health and r.health[-1].state == system.SERVICE_DEGRADED, what="degraded")
        assert "no trained colour model" in r.health[-1].reason
        rgb, depth = capture(world([obj("cube", "red", 0.6, 0.05)]))
        r.send(rgbd_msg(rgb, depth, 1.0, 1))
        assert r.dets[0].status == "no_model" and not r.dets[0].detections
    finally:
        r.close()


def test_full_size_frames_are_downsampled(rig):
    from runtime.camera import CameraModel

    cam640 = CameraModel.from_robot(ROBOT.camera)
    rgb, depth = capture(world([obj("cube", "green", 0.6, -0.05)]), camera=cam640)
    rig.send(rgbd_msg(rgb, depth, 1.0, 1))
    assert [x.label for x in rig.dets[0].detections] == ["green_cube"]
    assert rig.dets[0].detections[0].bbox_x < CAM.width
