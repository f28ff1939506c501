"""The replay service in simulator mode as a process over real Zenoh: frames, clock, control, lockstep."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from runtime.bus import Role
from runtime.clock import from_timestamp
from runtime.msgs import sensors, sim, system

pytestmark = pytest.mark.integration

SMALL = {"ROBOT_WIDTH": "160", "ROBOT_HEIGHT": "120", "ROBOT_CAMERA_RATE": "10", "ROBOT_STANDIN": "false",
         "ROBOT_WORLD": "maze"}


def wait(pred, t=10.0):
    end = time.monotonic() + t
    while time.monotonic() < end and not pred():
        time.sleep(0.02)
    return pred()


class Collect:
    def __init__(self):
        self.items, self.lock = [], threading.Lock()

    def __call__(self, m):
        with self.lock:
            self.items.append(m)

    def __len__(self):
        with self.lock:
            return len(self.items)

    def last(self):
        with self.lock:
            return self.items[-1]


def test_frames_clock_truth_and_control(stack):
    stack.start("replay", ["-m", "replay"], SMALL)
    obs = stack.bus("observer", Role.EVALUATOR)
    frames, clock, truth, world = Collect(), Collect(), Collect(), Collect()
    obs.subscribe("hw/camera/raw", sensors.RawRgbdFrame, frames, depth=50)
    obs.subscribe("robot/clock", system.Clock, clock, depth=1000)
    obs.subscribe("sim/truth/pose", sim.TruePose, truth, depth=100)
    obs.subscribe("sim/truth/world", sim.TrueWorld, world)
    assert wait(lambda: len(frames) >= 5), len(frames)
    f = frames.last()
    assert (f.color.width, f.color.height, f.depth.encoding, f.depth_unit_m) == (160, 120, "16UC1", 0.001)
    depth = np.frombuffer(f.depth.data, "<u2")
    assert (depth > 0).mean() > 0.3 and depth.max() <= 4500 and depth[depth > 0].min() >= 350
    # frames are stamped with sim time at the camera rate
    ts = [from_timestamp(m.header.stamp) for m in frames.items[-4:]]
    assert np.allclose(np.diff(ts), 0.1, atol=0.011)
    with clock.lock:
        ct = [from_timestamp(m.time) for m in clock.items]
    assert all(b >= a for a, b in zip(ct, ct[1:], strict=False)) and ct[-1] > ct[0]
    assert wait(lambda: len(truth) > 0 and len(world) > 0)
    assert world.last().world == "maze" and len(world.last().objects) == 10
    p = truth.last().pose_world_base
    assert (p.x, p.y) != (0.0, 0.0)

    # pause: the clock stops; step 0.5 s: it moves by 0.5 s and stops again
    rep = obs.query("sim/control", sim.SimControl(action="pause"), sim.SimControlReply)
    assert rep.ok
    time.sleep(0.3)
    t0 = from_timestamp(clock.last().time)
    time.sleep(0.5)
    assert from_timestamp(clock.last().time) == t0
    assert obs.query("sim/control", sim.SimControl(action="step", value=0.5), sim.SimControlReply).ok
    time.sleep(1.5)
    t1 = from_timestamp(clock.last().time)
    assert t1 - t0 == pytest.approx(0.5, abs=0.02)
    bad = obs.query("sim/control", sim.SimControl(action="fly"), sim.SimControlReply)
    assert not bad.ok and "unknown action" in bad.message
    assert obs.query("sim/control", sim.SimControl(action="resume"), sim.SimControlReply).ok
    assert wait(lambda: from_timestamp(clock.last().time) > t1 + 0.3)


def small_robot(tmp_path):
    """A robot description whose camera is 160x120 (both services read it)."""
    from runtime.robot import DEFAULT_ROBOT_YAML

    text = DEFAULT_ROBOT_YAML.read_text().replace("width: 640", "width: 160").replace("height: 480", "height: 120")
    text = text.replace("fx: 525.0", "fx: 131.25").replace("fy: 525.0", "fy: 131.25")
    text = text.replace("cx: 319.5", "cx: 79.5").replace("cy: 239.5", "cy: 59.5")
    p = tmp_path / "robot_small.yaml"
    p.write_text(text)
    return str(p)


def test_lockstep_waits_for_the_consumer(stack, tmp_path):
    robot = small_robot(tmp_path)
    env = dict(SMALL, ROBOT_LOCKSTEP_KEYS='["robot/camera/rgbd"]', ROBOT_LOCKSTEP_TIMEOUT="1.0",
               ROBOT_REAL_TIME_FACTOR="0", ROBOT_ROBOT_DESCRIPTION=robot)
    stack.start("replay", ["-m", "replay"], env)
    obs = stack.bus("observer", Role.EVALUATOR)
    frames = Collect()
    obs.subscribe("hw/camera/raw", sensors.RawRgbdFrame, frames, depth=100)
    # no consumer: as fast as possible, yet one frame per lockstep timeout
    time.sleep(2.5)
    n_alone = len(frames)
    assert 1 <= n_alone <= 4, n_alone
    # with camera ingest consuming, frames flow as fast as it keeps up
    stack.start("camera_ingest", ["-m", "camera_ingest"], {"ROBOT_CLOCK": "bus", "ROBOT_ROBOT_DESCRIPTION": robot})
    n0 = len(frames)
    time.sleep(2.0)
    assert len(frames) - n0 > 8
    # every frame but the newest has been consumed before the next was made
    done = Collect()
    obs.subscribe("robot/camera/rgbd", sensors.RgbdFrame, done, depth=100)
    time.sleep(1.5)
    with frames.lock, done.lock:
        made = [from_timestamp(m.header.stamp) for m in frames.items[-5:]]
        taken = {round(from_timestamp(m.header.stamp), 4) for m in done.items}
    assert all(round(t, 4) in taken for t in made[:-2]), (made, sorted(taken)[-6:])


def test_stand_in_inside_the_simulator_drives_the_true_robot(stack, tmp_path):
    """Wheel commands over the simulator's pty move the true robot; telemetry comes back at 50 Hz."""
    import serial

    from boardproto import codec as bp

    link = tmp_path / "arduino"
    env = dict(SMALL, ROBOT_STANDIN="true", ROBOT_PTY_LINK=str(link), ROBOT_WORLD="paper_env1")
    stack.start("replay", ["-m", "replay"], env)
    obs = stack.bus("observer", Role.EVALUATOR)
    truth = Collect()
    obs.subscribe("sim/truth/pose", sim.TruePose, truth, depth=10)
    assert wait(lambda: link.exists() and len(truth) > 0)
    x0 = truth.last().pose_world_base.x
    port = serial.Serial(str(link), 115200, timeout=0.05)
    port.reset_input_buffer()  # what queued before we opened the port (as with a real board)
    reader = bp.FrameReader()
    while not any(isinstance(f, bp.Telemetry) for f in reader.feed_all(port.read(256))):
        pass  # a host joining mid-stream may see one partial frame first: sync on the first good one
    reader.errors = dict.fromkeys(reader.errors, 0)
    tele = []
    t_end = time.monotonic() + 2.0
    seq = 0
    while time.monotonic() < t_end:  # 4 rad/s on both wheels for 2 s, commands at 20 Hz
        seq += 1
        port.write(bp.encode_wheel_command(seq, 4.0, 4.0))
        tele += [f for f in reader.feed(port.read(512)) if isinstance(f, bp.Telemetry)]
        time.sleep(0.05)
    port.close()
    assert len(tele) > 60, len(tele)  # ~50 Hz
    assert tele[-1].last_cmd_seq >= seq - 3
    assert tele[-1].enc_left > 300 and tele[-1].enc_right > 300
    time.sleep(0.5)  # the board's watchdog stops the wheels once commands stop
    x1 = truth.last().pose_world_base.x
    assert x1 - x0 > 0.2, (x0, x1)  # 4 rad/s * 0.05 m ~ 0.2 m/s
    assert sum(reader.errors.values()) == 0, reader.errors
