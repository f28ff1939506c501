"""The mapper between real processes over real Zenoh: simulator -> camera ingest -> mapper, the motor
bridge's IR and odometry, and the simulator's true poses fed as the VSLAM pose by the test (the mapper
itself never reads sim/**). The grid it publishes agrees with the simulator's true world."""

from __future__ import annotations

import math
import threading
import time

import numpy as np
import pytest

from mapper.convert import GridMirror, planar_T
from mapper.core import CellState
from replay.world import load_world
from runtime.bus import Qos, Role
from runtime.msgs import common, drive, map, sim, slam, system
from runtime.robot import load_robot
from support.wait import wait_for

pytestmark = [pytest.mark.integration, pytest.mark.slow]




def test_mapper_over_zenoh_maps_the_simulated_maze(stack, tmp_path):
    world = load_world("maze")
    link = str(tmp_path / "arduino")
    stack.start("replay", ["-m", "replay"], {"ROBOT_WORLD": "maze", "ROBOT_PTY_LINK": link, "ROBOT_CAMERA_RATE": "5"})
    stack.start("camera_ingest", ["-m", "camera_ingest"], {"ROBOT_DOWNSAMPLE": "4", "ROBOT_CLOCK": "bus"})
    stack.start("motor_bridge", ["-m", "motor_bridge"], {"ROBOT_PORT": link, "ROBOT_CLOCK": "bus"})
    stack.start("mapper", ["-m", "mapper"], {"ROBOT_POSE_SOURCE": "vslam", "ROBOT_CLOCK": "bus"})
    # the test stands in for VSLAM with the simulator's true camera poses, in map = the start pose
    vs = stack.bus("vslam", Role.EVALUATOR)
    obs = stack.bus("observer", Role.EVALUATOR)
    execu = stack.bus("executive", Role.SERVICE)
    sx, sy, sth = world.start
    c, s = math.cos(sth), math.sin(sth)
    T_world_map = np.array([[c, -s, 0, sx], [s, c, 0, sy], [0, 0, 1, 0], [0, 0, 0, 1.0]])
    T_map_world = np.linalg.inv(T_world_map)
    T_bc = load_robot().camera.T_base_camera()
    pub_pose = vs.publisher("robot/vslam/pose", slam.VslamPose)
    pub_track = vs.publisher("robot/vslam/tracking", slam.TrackingState)

    def on_truth(m: sim.TruePose) -> None:
        b = m.pose_world_base
        T = T_map_world @ planar_T(b.x, b.y, b.theta) @ T_bc
        out = slam.VslamPose(header=m.header, state=slam.TRACKING_STATE_OK)
        out.header.frame_id = "map"
        from replay.tum import rot_to_quat

        q = rot_to_quat(T[:3, :3])
        p = out.pose_map_camera
        p.position.x, p.position.y, p.position.z = T[:3, 3]
        p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w = q
        pub_pose.put(out)
        pub_track.put(slam.TrackingState(header=m.header, state=slam.TRACKING_STATE_OK, map_id="truth-map"))

    vs.subscribe("sim/truth/pose", sim.TruePose, on_truth, qos=Qos.RELIABLE)
    lock = threading.Lock()
    grids: list[map.OccupancyGrid] = []
    fronts: list[map.FrontierClusters] = []
    health: list[system.HealthStatus] = []
    obs.subscribe("robot/map/grid", map.OccupancyGrid, lambda m: (lock.acquire(), grids.append(m), lock.release()),
                  qos=Qos.RELIABLE)
    obs.subscribe("robot/map/frontiers", map.FrontierClusters, lambda m: fronts.append(m), depth=2)
    obs.subscribe("robot/health/status/mapper", system.HealthStatus, lambda m: health.append(m), qos=Qos.RELIABLE)

    def counter(name: str) -> int:
        return int(health[-1].counters.get(name, 0)) if health else 0

    wait_for(lambda: counter("frames_integrated") >= 3, 60, "the mapper to integrate frames")
    # turn in place for a while (the motor bridge drives the stand-in), then stop
    cmd = execu.publisher("robot/drive/cmd_vel", drive.VelocityCommand)
    t_end = time.monotonic() + 4.0
    while time.monotonic() < t_end:
        cmd.put(drive.VelocityCommand(linear=0.0, angular=0.6, source="test"))
        time.sleep(0.05)
    n0 = counter("frames_integrated")
    wait_for(lambda: counter("frames_integrated") >= n0 + 5, 60, "more frames after the turn")
    assert counter("ir_integrated") > 0
    # the grid as a receiver sees it, checked against a snapshot over the queryable
    with lock:
        msgs = list(grids)
    g = GridMirror()
    for m in msgs:
        if not g.apply(m):
            g.apply(obs.query("robot/map/grid/snapshot", common.SnapshotRequest(map_id=g.map_id), map.OccupancyGrid))
    assert g.source_map_id == "truth-map" and g.thick_occupied_at == 7
    st = g.layers["occupancy"]
    # against the true world: occupied cells lie on (or next to) true walls; free cells never inside them
    truth, (tx0, ty0) = world.occupancy_grid(0.05)
    true_occ = truth > 0
    rr, cc = np.nonzero(st == CellState.OCCUPIED)
    assert len(rr) > 20
    xs = g.origin[0] + (cc + 0.5) * g.resolution
    ys = g.origin[1] + (rr + 0.5) * g.resolution
    P = np.stack([xs, ys, np.zeros_like(xs), np.ones_like(xs)])
    W = T_world_map @ P
    ti = np.floor((W[1] - ty0) / 0.05).astype(int)
    tj = np.floor((W[0] - tx0) / 0.05).astype(int)
    from scipy import ndimage

    near = ndimage.binary_dilation(true_occ, iterations=1)
    inside = (ti >= 0) & (ti < truth.shape[0]) & (tj >= 0) & (tj < truth.shape[1])
    on_wall = np.zeros(len(ti), bool)
    on_wall[inside] = near[ti[inside], tj[inside]]
    assert on_wall.mean() > 0.9, on_wall.mean()
    fr_, fc_ = np.nonzero((st == CellState.FREE) | (st == CellState.FRONTIER))
    Wf = T_world_map @ np.stack([g.origin[0] + (fc_ + 0.5) * 0.05, g.origin[1] + (fr_ + 0.5) * 0.05,
                                 np.zeros(len(fc_)), np.ones(len(fc_))])
    fi = np.floor((Wf[1] - ty0) / 0.05).astype(int)
    fj = np.floor((Wf[0] - tx0) / 0.05).astype(int)
    core_ = ndimage.binary_erosion(true_occ, iterations=1)
    ok = (fi >= 0) & (fi < truth.shape[0]) & (fj >= 0) & (fj < truth.shape[1])
    assert len(fi) > 200
    assert not core_[fi[ok], fj[ok]].any()
    wait_for(lambda: fronts and fronts[-1].map_id == g.map_id, 10, "frontier clusters of this grid")
    assert fronts[-1].clusters
