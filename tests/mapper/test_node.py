"""The mapper node on the in-process bus: frames and poses in, versioned grid and frontiers out (wiring)."""

from __future__ import annotations

import functools
import math
import threading
import time

import numpy as np
import pytest
from mapper_helpers import CAM, T_BC, box_scan, planar  # noqa: I001 (tests/mapper on sys.path)

from mapper.convert import GridMirror
from mapper.core import CellState
from mapper.node import LevelledMapperSettings, MapperNode, MapperSettings
from runtime.bus import Hub, InProcBus, Qos, Role
from runtime.clock import to_timestamp
from runtime.msgs import common, drive, map, sensors, slam, system
from runtime.robot import load_robot
from support.wait import wait_for as _wait_for

ROBOT = load_robot()

wait_for = functools.partial(_wait_for, timeout=30.0)  # octree integration is slow under load




def rgbd(t: float, depth_m: np.ndarray, metres: bool = False) -> sensors.RgbdFrame:
    """A frame with 16UC1 millimetres (the contract) or, with `metres`, 32FC1 metres (NaN possible)."""
    h, w = depth_m.shape
    m = sensors.RgbdFrame(depth_scale=0.001)
    to_timestamp(t, m.header.stamp)
    if metres:
        m.depth.width, m.depth.height, m.depth.encoding, m.depth.step = w, h, "32FC1", 4 * w
        m.depth.data = np.asarray(depth_m, "<f4").tobytes()
    else:
        m.depth.width, m.depth.height, m.depth.encoding, m.depth.step = w, h, "16UC1", 2 * w
        m.depth.data = np.round(depth_m * 1000).astype("<u2").tobytes()
    return m


def vpose(t: float, T: np.ndarray, state=slam.TRACKING_STATE_OK) -> slam.VslamPose:
    from replay.tum import rot_to_quat

    m = slam.VslamPose(state=state)
    to_timestamp(t, m.header.stamp)
    p = m.pose_map_camera
    p.position.x, p.position.y, p.position.z = T[:3, 3]
    q = rot_to_quat(T[:3, :3])  # x, y, z, w
    p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w = q
    return m


class Rig:
    def __init__(self, settings_cls=MapperSettings, **settings):
        self.hub = Hub()
        s = settings_cls(health_period=0.2, publish_period=0.1, map_id_wait=0.0, **settings)
        self.node = MapperNode(InProcBus("mapper", self.hub), s, robot=ROBOT)
        self.vslam = InProcBus("vslam", self.hub)
        self.cam = InProcBus("camera_ingest", self.hub)
        self.bridge = InProcBus("motor_bridge", self.hub)
        self.exec = InProcBus("executive", self.hub)
        self.obs = InProcBus("observer", self.hub, Role.EVALUATOR)
        self.lock = threading.Lock()
        self.grids: list[map.OccupancyGrid] = []
        self.fronts: list[map.FrontierClusters] = []
        self.obs.subscribe("robot/map/grid", map.OccupancyGrid, lambda m: self._add(self.grids, m), qos=Qos.RELIABLE)
        self.obs.subscribe("robot/map/frontiers", map.FrontierClusters, lambda m: self._add(self.fronts, m),
                           qos=Qos.RELIABLE)
        self.pub_pose = self.vslam.publisher("robot/vslam/pose", slam.VslamPose)
        self.pub_track = self.vslam.publisher("robot/vslam/tracking", slam.TrackingState)
        self.pub_frame = self.cam.publisher("robot/camera/rgbd", sensors.RgbdFrame)
        self.pub_odom = self.bridge.publisher("robot/drive/odom", drive.Odometry)
        self.pub_ir = self.bridge.publisher("robot/drive/ir", sensors.IrRanges)
        self.pub_bl = self.exec.publisher("robot/map/frontier_blacklist", map.FrontierBlacklist)
        self.node.start()

    def _add(self, lst, m):
        with self.lock:
            lst.append(m)

    def counters(self):
        return self.node.counters()

    def put_frame(self, msg):
        """Publish a frame and wait until the node took it (camera frames are latest-wins: a burst drops)."""
        n = self.counters().get("frames_in", 0)
        self.pub_frame.put(msg)
        wait_for(lambda: self.counters().get("frames_in", 0) > n, what="the node to take the frame")

    def frame(self, t, x, y, th, wall_x=1.5, pose=True, state=slam.TRACKING_STATE_OK, depth=None):
        Tc = planar(x, y, th) @ T_BC
        self.put_frame(rgbd(t, box_scan(CAM, Tc, wall_x) if depth is None else depth))
        if pose:
            self.pub_pose.put(vpose(t, Tc, state))

    def mirror(self) -> GridMirror:
        g = GridMirror()
        with self.lock:
            msgs = list(self.grids)
        for m in msgs:
            assert g.apply(m), f"version {m.version.version} did not apply on {g.version}"
        return g

    def close(self):
        self.node.stop()
        for b in (self.vslam, self.cam, self.bridge, self.exec, self.obs):
            b.close()


@pytest.fixture
def rig():
    r = Rig()
    yield r
    r.close()


def test_frames_with_poses_become_a_versioned_grid_that_mirrors_the_snapshot(rig):
    rig.pub_track.put(slam.TrackingState(state=slam.TRACKING_STATE_OK, map_id="vslam-A"))
    for i in range(6):  # one at a time: camera frames are latest-wins, a burst may drop some
        rig.frame(0.05 * i, 0.02 * i, 0.0, 0.0)
        wait_for(lambda i=i: rig.counters().get("frames_integrated", 0) == i + 1, what=f"frame {i} integrated")
    wait_for(lambda: rig.counters().get("deltas", 0) + rig.counters().get("snapshots", 0) >= 2, what="grid messages")
    first = rig.grids[0]
    assert first.version.full_snapshot and first.version.version == 1 and first.source_map_id == "vslam-A"
    assert {layer.name for layer in first.layers} == {"occupancy", "raw", "thick", "cost"}
    assert all(layer.data.compression == "zstd" for layer in first.layers)
    # versions increase by one, deltas sit on the previous version
    vs = [m.version.version for m in rig.grids]
    assert vs == list(range(1, len(vs) + 1))
    s = GridMirror()

    def same_version():  # a delta may be on its way while we ask: compare at one version
        nonlocal g
        g = rig.mirror()
        snap = rig.obs.query("robot/map/grid/snapshot", common.SnapshotRequest(map_id=g.map_id), map.OccupancyGrid)
        assert s.apply(snap)
        return s.version == g.version

    g = None
    wait_for(same_version, what="the mirror and a snapshot at the same version")
    for name in ("occupancy", "thick", "cost"):
        np.testing.assert_array_equal(s.layers[name], g.layers[name], err_msg=name)
    r, c = g.cell_of(1.52, 0.0)
    assert g.layers["occupancy"][r, c] == CellState.OCCUPIED
    assert g.thick_occupied_at == 7
    wait_for(lambda: rig.fronts and rig.fronts[-1].clusters, what="frontier clusters")
    fc = rig.fronts[-1]
    assert fc.map_id == g.map_id and fc.clusters[0].size_cells >= 3


def test_a_delta_after_a_gap_does_not_apply_and_a_snapshot_repairs_it(rig):
    rig.frame(0.0, 0.0, 0.0, 0.0)
    for i in range(1, 4):  # one frame per publish period at least: several versions
        wait_for(lambda i=i: len(rig.grids) >= i, what=f"grid version {i}")
        rig.frame(0.1 * i, 0.03 * i, 0.02 * i, 0.15 * i, wall_x=1.5 - 0.1 * i)
    wait_for(lambda: len(rig.grids) >= 4, what="4 grid versions")
    assert all(not m.version.full_snapshot for m in rig.grids[1:4])
    g = GridMirror()
    assert g.apply(rig.grids[0])
    assert not g.apply(rig.grids[2]) and g.gaps == 1  # version 3 on top of version 1
    snap = rig.obs.query("robot/map/grid/snapshot", common.SnapshotRequest(), map.OccupancyGrid)
    assert g.apply(snap) and g.version == snap.version.version >= 4
    full = rig.mirror()
    if full.version == g.version:
        np.testing.assert_array_equal(full.layers["occupancy"], g.layers["occupancy"])


def test_frames_are_skipped_with_a_counted_reason_and_never_mapped(rig):
    rig.frame(0.0, 0.0, 0.0, 0.0)
    wait_for(lambda: rig.counters().get("frames_integrated", 0) == 1, what="the first frame")
    # tracking lost: pose flagged LOST, and a TrackingState saying LOST without a pose
    rig.frame(0.1, 0.0, 0.0, 0.0, wall_x=0.9, state=slam.TRACKING_STATE_LOST)
    t = slam.TrackingState(state=slam.TRACKING_STATE_LOST)
    to_timestamp(0.2, t.header.stamp)
    rig.pub_track.put(t)
    rig.frame(0.2, 0.0, 0.0, 0.0, wall_x=0.9, pose=False)
    # a jump: 3 m in 0.1 s
    rig.frame(0.3, 3.0, 0.0, 0.0, wall_x=4.0)
    # garbage depth
    rig.put_frame(rgbd(0.4, np.full((CAM.height, CAM.width), np.nan, np.float32), metres=True))
    rig.pub_pose.put(vpose(0.4, planar(3.0, 0, 0) @ T_BC))
    bad = rgbd(0.5, np.zeros((4, 4)))
    bad.depth.data = b"\x00" * 3
    rig.put_frame(bad)
    rig.pub_pose.put(vpose(0.5, planar(3.0, 0, 0) @ T_BC))
    # a frame whose pose never comes (a later pose exists, none near it)
    rig.put_frame(rgbd(0.6, box_scan(CAM, T_BC, 0.9)))
    rig.pub_pose.put(vpose(1.5, planar(3.0, 0, 0) @ T_BC))

    def skipped():
        c = rig.counters()
        return {k[len("skipped_"):]: v for k, v in c.items() if k.startswith("skipped_")}

    wait_for(lambda: sum(skipped().values()) >= 6, what="6 skipped frames")
    sk = skipped()
    assert sk.get("tracking_lost") == 2, sk
    assert sk.get("pose_jump") == 1, sk
    assert sk.get("no_valid_depth") == 1, sk
    assert sk.get("bad_frame") == 1, sk
    assert sk.get("no_pose") == 1, sk
    assert rig.counters()["frames_integrated"] == 1
    wait_for(lambda: len(rig.grids) >= 1, what="a grid")
    time.sleep(0.3)  # two more publish periods: nothing of the skipped frames may arrive
    g = rig.mirror()
    r, c = g.cell_of(0.92, 0.0)
    assert g.layers["occupancy"][r, c] != CellState.OCCUPIED  # the LOST frames' wall at 0.9 m is not in the map
    assert rig.node.health[0] == system.SERVICE_OK  # the service keeps running


@pytest.mark.parametrize("settings", [{"level_pose": True}, {}], ids=["level_pose", "levelled_settings"])
def test_a_vslam_pose_drifted_in_height_and_pitch_is_levelled_before_mapping(settings):
    # open floor only (the wall beyond the depth range) seen from the true pose; the VSLAM pose is the true
    # x, y and heading, but 3 cm high and pitched 2 deg nose-up (its map drifts so after corners,
    # docs/vslam.md): taken as it is, the floor from about 1 m ahead on lies in the height band, a wall
    c, s = math.cos(math.radians(-2.0)), math.sin(math.radians(-2.0))
    D = np.eye(4)
    D[:3, :3] = [[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]]
    D[2, 3] = 0.03
    rig = Rig(**settings) if settings else Rig(settings_cls=LevelledMapperSettings)
    try:
        _levelled(rig, D)
    finally:
        rig.close()


def _levelled(rig, D):
    for i in range(3):
        x = 0.02 * i
        rig.put_frame(rgbd(0.05 * i, box_scan(CAM, planar(x, 0.0, 0.0) @ T_BC, 50.0)))
        rig.pub_pose.put(vpose(0.05 * i, planar(x, 0.0, 0.0) @ D @ T_BC))
        wait_for(lambda i=i: rig.counters().get("frames_integrated", 0) == i + 1, what=f"frame {i} integrated")

    def seen_far() -> bool:
        occ = rig.mirror().layers.get("occupancy")
        if occ is None:
            return False
        r, c = rig.mirror().cell_of(2.5, 0.0)
        return 0 <= r < occ.shape[0] and 0 <= c < occ.shape[1] and occ[r, c] != CellState.UNEXPLORED

    wait_for(seen_far, what="the floor 2.5 m ahead in the grid")
    occ = rig.mirror().layers["occupancy"]
    assert int((occ == CellState.OCCUPIED).sum()) == 0


def test_odometry_as_the_pose_source_and_ir_into_the_raw_map():
    r = Rig(pose_source="odom")
    try:
        def odom(t, x, y, th):
            m = drive.Odometry()
            to_timestamp(t, m.header.stamp)
            m.pose_odom_base.x, m.pose_odom_base.y, m.pose_odom_base.theta = x, y, th
            r.pub_odom.put(m)

        for i in range(5):
            odom(0.02 * i, 0.0, 0.0, 0.0)
        Tc = T_BC
        r.put_frame(rgbd(0.05, box_scan(CAM, Tc, 1.5)))
        ir = sensors.IrRanges()
        to_timestamp(0.06, ir.header.stamp)
        ir.ranges.add(name="left_front", status=sensors.RANGE_STATUS_OK, range=0.2, range_filtered=0.2,
                      max_range=0.3)
        ir.ranges.add(name="front", status=sensors.RANGE_STATUS_TOO_NEAR)
        r.pub_ir.put(ir)
        for i in range(3, 8):
            odom(0.02 * i, 0.0, 0.0, 0.0)
        wait_for(lambda: r.counters().get("frames_integrated", 0) == 1 and r.counters().get("ir_integrated", 0) == 1,
                 what="frame and IR integrated")
        wait_for(lambda: r.grids, what="grid")
        g = r.mirror()
        assert g.source_map_id == "odom"
        rr, cc = g.cell_of(0.07, 0.10 + 0.2)
        wait_for(lambda: r.mirror().layers["occupancy"][rr, cc] == CellState.OCCUPIED, what="the IR hit in the grid")
        assert r.mirror().layers["raw"][rr, cc] & 2  # RAW_IR_OCCUPIED
        assert r.counters()["ir_readings_left_out"] == 1
    finally:
        r.close()


def test_blacklisted_frontier_clusters_are_left_out(rig):
    for i in range(3):
        rig.frame(0.05 * i, 0.0, 0.0, 0.0, wall_x=2.5)
        wait_for(lambda i=i: rig.counters().get("frames_integrated", 0) == i + 1, what=f"frame {i} integrated")
    wait_for(lambda: rig.fronts and len(rig.fronts[-1].clusters) >= 1, what="clusters")
    c0 = rig.fronts[-1].clusters[0]
    bl = map.FrontierBlacklist(radius=0.25)
    bl.points.add(x=c0.centroid.x, y=c0.centroid.y)
    rig.pub_bl.put(bl)
    n = len(rig.fronts)
    wait_for(lambda: len(rig.fronts) > n + 1, what="frontiers after the blacklist")
    last = rig.fronts[-1]
    assert last.blacklisted >= 1
    assert all(math.hypot(c.centroid.x - c0.centroid.x, c.centroid.y - c0.centroid.y) > 0.25 for c in last.clusters)


def test_a_restarted_mapper_reloads_its_map_only_for_the_same_vslam_map(tmp_path):
    state = str(tmp_path / "state")
    a = Rig(state_dir=state, autosave_period=0.2)
    try:
        a.pub_track.put(slam.TrackingState(state=slam.TRACKING_STATE_OK, map_id="vslam-A"))
        a.frame(0.0, 0.0, 0.0, 0.0, wall_x=1.52)
        wait_for(lambda: a.counters().get("autosaves", 0) >= 1, what="an autosave")
    finally:
        a.close()
    assert (tmp_path / "state" / "last.yaml").exists() and (tmp_path / "state" / "last.ot").exists()
    for vslam_map, reloads in (("vslam-A", 1), ("vslam-B", 0)):
        b = Rig(state_dir=state)
        try:
            b.pub_track.put(slam.TrackingState(state=slam.TRACKING_STATE_OK, map_id=vslam_map))
            wait_for(lambda b=b, v=vslam_map: b.grids and b.mirror().source_map_id == v, what="a grid")
            time.sleep(0.3)  # two publish periods: a reload would be in the grid by now
            g = b.mirror()
            r, c = g.cell_of(1.53, 0.0)
            assert b.counters().get("reloaded", 0) == reloads, vslam_map
            assert (g.layers["occupancy"][r, c] == CellState.OCCUPIED) == bool(reloads), vslam_map
        finally:
            b.close()
