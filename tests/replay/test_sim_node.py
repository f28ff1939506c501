"""The replay service in simulator mode as a process over real Zenoh: frames, clock, control, lockstep."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from runtime.bus import Role
from runtime.clock import from_timestamp
from runtime.msgs import sensors, sim, system
from support.wait import holds_for, wait_for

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


def _settled(clock: Collect, quiet: float = 0.3) -> float | None:
    """The clock's time once no new tick has arrived for `quiet` s of wall time, else None."""
    n, t = len(clock), from_timestamp(clock.last().time)
    time.sleep(quiet)
    return t if len(clock) == n else None


def _counter(health: Collect, name: str) -> int:
    """The last reported value of a health counter, -1 before the first report that has it."""
    with health.lock:
        return int(health.items[-1].counters.get(name, -1)) if health.items else -1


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
    # frames are stamped with sim time at the camera rate (10 Hz: multiples of 0.1 s; the observer's
    # latest-wins subscription may skip one under load, the stamps never leave the grid)
    ts = np.array([from_timestamp(m.header.stamp) for m in frames.items[-4:]])
    assert np.all(np.diff(ts) > 0) and np.allclose(ts * 10, np.round(ts * 10), atol=0.11), ts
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
    t0 = wait_for(lambda: _settled(clock), what="the clock to stop after the pause")
    holds_for(lambda: from_timestamp(clock.last().time) == t0, 0.5, what="the paused clock standing still")
    assert obs.query("sim/control", sim.SimControl(action="step", value=0.5), sim.SimControlReply).ok
    wait_for(lambda: from_timestamp(clock.last().time) >= t0 + 0.49, what="the clock to move by the 0.5 s step")
    t1 = wait_for(lambda: _settled(clock), what="the clock to stop after the step")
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
    health = Collect()
    obs.subscribe("robot/health/status/replay", system.HealthStatus, health, depth=100)
    # no consumer: each frame waits out the lockstep timeout (1 s) for the consumer, and counts it
    wait_for(lambda: _counter(health, "lockstep_timeouts") >= 2, timeout=20,
             what="lockstep timeouts counted while nobody consumes the frames")
    # with camera ingest consuming, frames flow as fast as it keeps up, without waiting out the timeout
    stack.start("camera_ingest", ["-m", "camera_ingest"], {"ROBOT_CLOCK": "bus", "ROBOT_ROBOT_DESCRIPTION": robot})
    done = Collect()
    obs.subscribe("robot/camera/rgbd", sensors.RgbdFrame, done, depth=100)
    wait_for(lambda: len(done) >= 3, timeout=20, what="camera ingest consuming frames")
    timeouts, n0 = _counter(health, "lockstep_timeouts"), len(frames)
    wait_for(lambda: len(frames) - n0 > 8, timeout=30, what="frames flowing with a consumer")
    n_health = len(health)
    wait_for(lambda: len(health) > n_health, what="the next health report")
    assert _counter(health, "lockstep_timeouts") <= timeouts + 1, (timeouts, _counter(health, "lockstep_timeouts"))
    # every frame but the newest has been consumed before the next was made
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
    seq = 0
    t0, deadline = time.monotonic(), time.monotonic() + 30.0
    # 4 rad/s on both wheels, commands at 20 Hz, until 100 telemetry frames (2 s at 50 Hz) came back
    while len(tele) < 100 and time.monotonic() < deadline:
        seq += 1
        port.write(bp.encode_wheel_command(seq, 4.0, 4.0))
        tele += [f for f in reader.feed(port.read(512)) if isinstance(f, bp.Telemetry)]
        time.sleep(0.05)
    port.close()
    assert len(tele) >= 100, f"{len(tele)} telemetry frames in {time.monotonic() - t0:.1f} s"
    assert tele[-1].last_cmd_seq >= seq - 3  # the board acts on the latest commands
    assert tele[-1].enc_left > 300 and tele[-1].enc_right > 300
    wait_for(lambda: truth.last().pose_world_base.x - x0 > 0.2, what="the true robot to move 0.2 m")
    assert sum(reader.errors.values()) == 0, reader.errors
