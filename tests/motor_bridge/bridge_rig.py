"""Integration helpers: the stand-in (or simavr harness) and the bridge as real processes on a real pty,
a real Zenoh router (the `stack` fixture), an "executive" publishing cmd_vel, an observer of odometry."""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass
from pathlib import Path

from runtime.bus import Qos, Role
from runtime.clock import from_timestamp
from runtime.msgs import drive, sensors, system
from support.wait import wait_for

OPEN_ROOM = """
name: open_room
bounds: [-0.5, -0.5, 4.5, 4.5]
walls:
  - {polygon: [[0, 0], [4, 0], [4, 4], [0, 4]], closed: true, thickness: 0.05, height: 0.4, texture: paint_white}
robot: {start: {x: 1.0, y: 2.0, theta: 0.0}}
goals: {centre: {x: 2.0, y: 2.0}}
"""

# the robot faces a wall: its front IR sensor (0.02 m ahead of base_link) sees the face 0.455 m away
WALL_AHEAD = """
name: wall_ahead
bounds: [-0.5, -0.5, 2.5, 2.5]
walls:
  - {polygon: [[0, 0], [2, 0], [2, 2], [0, 2]], closed: true, thickness: 0.05, height: 0.4, texture: paint_white}
  - {from: [1.0, 0.3], to: [1.0, 1.7], thickness: 0.05, height: 0.4, texture: paint_white}
robot: {start: {x: 0.5, y: 1.0, theta: 0.0}}
goals: {g: {x: 0.3, y: 1.0}}
"""


def write_world(tmp: Path, text: str, name: str) -> Path:
    p = tmp / f"{name}.yaml"
    p.write_text(text)
    return p




@dataclass
class OdomSample:
    t: float  # header stamp [s] (the bridge's wall clock)
    x: float
    y: float
    theta: float
    ticks: tuple[int, int]
    linear: float


class Observer:
    """Evaluator bus: odometry, IR and the bridge's health."""

    def __init__(self, bus):
        self.lock = threading.Lock()
        self.odom: list[OdomSample] = []
        self.ir: sensors.IrRanges | None = None
        self.imu: sensors.Imu | None = None
        self.health: system.HealthStatus | None = None
        bus.subscribe("robot/drive/odom", drive.Odometry, self._on_odom, qos=Qos.RELIABLE)
        bus.subscribe("robot/drive/ir", sensors.IrRanges, self._on_ir)
        bus.subscribe("robot/drive/imu", sensors.Imu, self._on_imu)
        bus.subscribe("robot/health/status/motor_bridge", system.HealthStatus, self._on_health, qos=Qos.RELIABLE)

    def _on_odom(self, m):
        p = m.pose_odom_base
        with self.lock:
            self.odom.append(OdomSample(from_timestamp(m.header.stamp), p.x, p.y, p.theta,
                                        (m.ticks_left, m.ticks_right), m.linear))

    def _on_ir(self, m):
        with self.lock:
            self.ir = m

    def _on_imu(self, m):
        with self.lock:
            self.imu = m

    def _on_health(self, m):
        with self.lock:
            self.health = m

    def samples(self) -> list[OdomSample]:
        with self.lock:
            return list(self.odom)

    def last(self) -> OdomSample | None:
        with self.lock:
            return self.odom[-1] if self.odom else None

    def front(self) -> sensors.IrRange | None:
        with self.lock:
            if self.ir is None:
                return None
            return next(r for r in self.ir.ranges if r.name == "front")

    def counters(self) -> dict[str, int]:
        with self.lock:
            return dict(self.health.counters) if self.health else {}

    def stopped(self, still: int = 3) -> bool:
        """True when the last `still` + 1 odometry samples have the same encoder counts."""
        s = self.samples()[-(still + 1):]
        return len(s) == still + 1 and all(o.ticks == s[0].ticks for o in s)

    def stop_after(self, t_event: float, still: int = 3) -> OdomSample | None:
        """The first sample at or after t_event (wall, -50 ms) from which the encoders stayed still for `still`
        more samples; None while they have not."""
        s = [o for o in self.samples() if o.t >= t_event - 0.05]
        for i in range(len(s) - still):
            if all(s[i + k].ticks == s[i].ticks for k in range(1, still + 1)):
                return s[i]
        return None

    def stop_time_after(self, t_event: float, still: int = 3) -> float:
        """Seconds (wall) from t_event until the encoders stopped changing (first of `still` equal samples)."""
        stop = self.stop_after(t_event, still)
        if stop is None:
            raise AssertionError("the wheels did not stop")
        return max(0.0, stop.t - t_event)

    def board_seconds(self, t0: float, t1: float, rate: float) -> float:
        """Board time between two wall times, counted in telemetry frames (one every 1/rate s of board time):
        the board's own clock, which lags the wall when simavr is starved of CPU."""
        return sum(1 for o in self.samples() if t0 < o.t <= t1) / rate


def distance(a: OdomSample, b: OdomSample) -> float:
    return math.hypot(b.x - a.x, b.y - a.y)


class Executive:
    """Publishes cmd_vel as the executive would (a service, at 20 Hz while driving)."""

    def __init__(self, bus):
        self.pub = bus.publisher("robot/drive/cmd_vel", drive.VelocityCommand)

    def drive_until(self, v: float, w: float, done, timeout: float = 20.0, rate: float = 20.0) -> float:
        """Publish at `rate` until `done()` holds (AssertionError after `timeout` s); returns the wall
        time of the last command. For a board whose clock may lag the wall (simavr on a loaded host)."""
        end = time.monotonic() + timeout
        while not done():
            if time.monotonic() > end:
                raise AssertionError(f"driving at ({v}, {w}): condition not reached within {timeout} s")
            self.pub.put(drive.VelocityCommand(linear=v, angular=w, source="executive"))
            last = time.time()
            time.sleep(1.0 / rate)
        return last

    def drive(self, v: float, w: float, seconds: float, rate: float = 20.0) -> float:
        """Publish for `seconds`; returns the wall time of the last command."""
        end = time.monotonic() + seconds
        last = time.time()
        while time.monotonic() < end:
            self.pub.put(drive.VelocityCommand(linear=v, angular=w, source="executive"))
            last = time.time()
            time.sleep(1.0 / rate)
        return last


def start_standin(stack, world: Path, link: Path, *args: str, truth: Path | None = None, name: str = "standin"):
    argv = ["-m", "replay.standin", "--world", str(world), "--pty-link", str(link), *args]
    if truth is not None:
        argv += ["--truth-out", str(truth)]
    p = stack.start(name, argv, wait_alive=False)
    wait_for(lambda: link.is_symlink() or p.popen.poll() is not None, timeout=10, what="stand-in pty link")
    assert p.popen.poll() is None, p.output()
    return p


def start_bridge(stack, port: Path | str, **env: str):
    e = {"ROBOT_PORT": str(port), "ROBOT_HEALTH_PERIOD": "0.2"}
    e.update(env)
    return stack.start("motor_bridge", ["-m", "motor_bridge"], e)


@dataclass
class Truth:
    t: float  # simulated [s]
    wall: float  # Unix time [s]
    x: float
    y: float
    theta: float
    collisions: int
    pwm: tuple[int, int]


def read_truth(path: Path) -> list[Truth]:
    rows = []
    for line in path.read_text().splitlines()[1:]:
        f = line.split(",")
        if len(f) == 8:
            rows.append(Truth(float(f[0]), float(f[1]), float(f[2]), float(f[3]), float(f[4]), int(f[5]),
                              (int(f[6]), int(f[7]))))
    return rows


def pwm_zero_after(rows: list[Truth], t_event: float) -> float:
    """Seconds from t_event (Unix) until the board's PWM was 0 on both wheels."""
    for r in rows:
        if r.wall >= t_event and r.pwm == (0, 0):
            return r.wall - t_event
    raise AssertionError("the PWM never went to 0")


def buses(stack):
    """Observer, executive and operator e-stop publisher, once the bridge's subscriptions reach them."""
    obs = Observer(stack.bus("observer"))
    ex = Executive(stack.bus("executive", Role.SERVICE))
    op = stack.bus("robotctl", Role.TOOL).publisher("robot/safety/estop", drive.EStop)
    wait_for(lambda: ex.pub.matched() and op.matched(), what="the bridge's cmd_vel and e-stop subscriptions")
    return obs, ex, op
