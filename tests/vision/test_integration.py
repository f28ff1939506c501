"""Vision over Zenoh with the real services: the robot drives past objects in `maze`; the tracked objects
land within 5 cm of their true positions, with their true labels.

replay (maze, 640x480 at 10 Hz, in lockstep with vision's detections) -> hw/camera/raw -> camera ingest
(downsampled to 320x240) -> robot/camera/rgbd -> vision; the wheels through the motor bridge and the
Arduino stand-in's pty. The robot's pose comes from the simulator's truth, relayed by this test onto
robot/vslam/pose in map (the pose source the service is configured with; VSLAM is not under test here).
"""

from __future__ import annotations

import math
import threading
import time

import pytest

from runtime.bus import Qos, Role
from runtime.clock import from_timestamp, to_timestamp
from runtime.msgs import drive, sim, slam, system, vision

pytestmark = [pytest.mark.integration, pytest.mark.slow]

# (sim time from, to): linear [m/s], angular [rad/s]: look left at the cylinder by the west wall, back,
# then drive north toward the red cube
PLAN = [((0.0, 1.0), (0.0, 0.0)), ((1.0, 2.0), (0.0, 0.5)), ((2.0, 3.5), (0.0, 0.0)), ((3.5, 4.5), (0.0, -0.5)),
        ((4.5, 5.0), (0.0, 0.0)), ((5.0, 10.0), (0.15, 0.0)), ((10.0, 12.0), (0.0, 0.0))]
EXPECTED = {"light_green_cylinder", "red_cube"}


def to_map(start, x, y, th=0.0):
    """World pose -> map (the base frame at the start)."""
    sx, sy, sth = start
    c, s = math.cos(sth), math.sin(sth)
    dx, dy = x - sx, y - sy
    return c * dx + s * dy, -s * dx + c * dy, math.remainder(th - sth, 2 * math.pi)


def test_objects_in_the_maze_are_found_and_placed_within_5_cm(stack, tmp_path):
    link = str(tmp_path / "arduino")
    stack.start("replay", ["-m", "replay"], {
        "ROBOT_WORLD": "maze", "ROBOT_PTY_LINK": link, "ROBOT_CAMERA_RATE": "10",
        "ROBOT_LOCKSTEP_KEYS": '["robot/vision/detections"]', "ROBOT_LOCKSTEP_TIMEOUT": "5", "ROBOT_START_PAUSED": "true"})
    stack.start("camera_ingest", ["-m", "camera_ingest"], {"ROBOT_DOWNSAMPLE": "2", "ROBOT_CLOCK": "bus"})
    stack.start("motor_bridge", ["-m", "motor_bridge"], {"ROBOT_PORT": link, "ROBOT_CLOCK": "bus"})
    stack.start("vision", ["-m", "vision"], {"ROBOT_CLOCK": "bus", "ROBOT_POSE_SOURCE": "vslam"})
    relay, execu, obs = stack.bus("vslam", Role.EVALUATOR), stack.bus("executive", Role.SERVICE), stack.bus("observer")
    lock = threading.Lock()
    state = {"start": None, "t": 0.0, "objects": None, "world": None}
    dets: list[vision.Detections] = []
    health: list[system.HealthStatus] = []
    pose_pub = relay.publisher("robot/vslam/pose", slam.VslamPose)

    def on_world(m):
        with lock:
            state["world"] = m
            state["start"] = (m.start_world.x, m.start_world.y, m.start_world.theta)

    def on_truth(m):  # the truth as a perfect VSLAM, in map
        with lock:
            start = state["start"]
        if start is None:
            return
        p = m.pose_world_base
        x, y, th = to_map(start, p.x, p.y, p.theta)
        out = slam.VslamPose(state=slam.TRACKING_STATE_OK)
        out.header.CopyFrom(m.header)
        out.header.frame_id = "map"
        out.pose2d_map_base.x, out.pose2d_map_base.y, out.pose2d_map_base.theta = x, y, th
        pose_pub.put(out)

    def on_clock(m):
        with lock:
            state["t"] = from_timestamp(m.time)

    def on_objects(m):
        with lock:
            state["objects"] = m

    relay.subscribe("sim/truth/world", sim.TrueWorld, on_world, qos=Qos.RELIABLE)
    relay.subscribe("sim/truth/pose", sim.TruePose, on_truth, qos=Qos.RELIABLE)
    obs.subscribe("robot/clock", system.Clock, on_clock)
    obs.subscribe("robot/vision/objects", vision.TrackedObjects, on_objects, qos=Qos.RELIABLE)
    obs.subscribe("robot/vision/detections", vision.Detections, lambda m: dets.append(m), qos=Qos.RELIABLE)
    obs.subscribe("robot/health/status/vision", system.HealthStatus, health.append, qos=Qos.RELIABLE)
    cmd = execu.publisher("robot/drive/cmd_vel", drive.VelocityCommand)
    ctl = stack.bus("controller", Role.EVALUATOR)
    end = time.monotonic() + 20
    while time.monotonic() < end and state["start"] is None:
        time.sleep(0.05)
    assert state["start"] is not None, "no sim/truth/world"
    time.sleep(1.0)  # subscriptions meet the publishers before the simulation runs
    assert ctl.query("sim/control", sim.SimControl(action="resume"), sim.SimControlReply, timeout=5).ok
    deadline = time.monotonic() + 150
    while time.monotonic() < deadline:
        with lock:
            t = state["t"]
        if t >= PLAN[-1][0][1]:
            break
        v, w = next((vw for (a, b), vw in PLAN if a <= t < b), (0.0, 0.0))
        m = drive.VelocityCommand(linear=v, angular=w, source="test")
        to_timestamp(t, m.header.stamp)
        cmd.put(m)
        time.sleep(0.05)
    assert state["t"] >= PLAN[-1][0][1], f"the simulation reached only t={state['t']:.1f} s"
    # the last frames are placed once their poses came: wait for an update after the end of the plan
    end = time.monotonic() + 10
    while time.monotonic() < end:
        with lock:
            objs = state["objects"]
        if objs is not None and from_timestamp(objs.header.stamp) >= PLAN[-2][0][1]:
            break
        time.sleep(0.1)
    with lock:
        objs, world, start = state["objects"], state["world"], state["start"]
    assert objs is not None and objs.objects, "no tracked objects"
    truth = {}
    for o in world.objects:
        x, y, _ = to_map(start, o.pose_world.x, o.pose_world.y)
        shape = o.kind if o.kind == "hollow_cube" or not o.hollow else f"hollow_{o.kind}"
        truth[o.name] = (f"{o.colour}_{shape}", x, y)
    found = {}
    for o in objs.objects:
        name, (label, x, y) = min(truth.items(), key=lambda kv: math.hypot(kv[1][1] - o.position_map.x,
                                                                          kv[1][2] - o.position_map.y))
        err = math.hypot(x - o.position_map.x, y - o.position_map.y)
        assert err < 0.05, f"{o.label} at ({o.position_map.x:.3f}, {o.position_map.y:.3f}) is {err:.3f} m from {name}"
        assert o.label == label, f"{name} ({label}) was named {o.label}"
        assert o.confirmed and o.sightings >= 3 and o.position_sigma < 0.05
        found[name] = (o, err)
    assert EXPECTED <= set(found), f"found {sorted(found)}, expected at least {sorted(EXPECTED)}"
    # where the robot first saw each object: on its way (the start, or the corridor north of it)
    for name in EXPECTED:
        f = found[name][0].first_seen_from
        assert abs(f.x) < 1.2 and abs(f.y) < 0.3, (name, f)
    # the per-frame detections were placed in map too, and every frame was answered
    placed = [d for m in dets for d in m.detections if d.in_map]
    assert placed, "no detection was placed in map"
    assert all(m.status == "ok" for m in dets[-20:]), [(m.status, m.reason) for m in dets[-20:]]
    assert health and health[-1].counters.get("frames", 0) >= 50
