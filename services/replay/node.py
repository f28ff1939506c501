"""The replay service in simulator mode: paces the simulator and publishes at the device boundary.

Out: hw/camera/raw (device-level RGB-D frames), robot/clock (sim time), and ground truth on sim/**
only. The wheels are driven through the Arduino stand-in's serial port, never through the bus.
Control: sim/control (pause, resume, step S, rate R). Lockstep: with `lockstep_keys` set, the next
frame is rendered only once every listed consumer has published a message stamped with the last
frame's time (or `lockstep_timeout` passed), so slow machines give the same run as fast ones.
"""

from __future__ import annotations

import threading
import time

import numpy as np
from pydantic import Field, field_validator

from replay.sim import SimConfig, Simulator
from replay.world import WorldError, load_world
from runtime import codec
from runtime.clock import to_timestamp
from runtime.msgs import sensors, sim, system
from runtime.node import Node
from runtime.settings import ServiceSettings


class ReplaySettings(ServiceSettings):
    service: str = "replay"
    world: str = Field("paper_env1", description="shipped world name or path to a world YAML")
    real_time_factor: float = Field(1.0, ge=0, description="sim seconds per wall second (0: as fast as possible)")
    camera_rate: float = Field(20.0, gt=0, le=120, description="camera frames per sim second")
    width: int = Field(640, gt=0)
    height: int = Field(480, gt=0)
    physics_dt: float = Field(0.002, gt=0, le=0.02)
    clock_rate: float = Field(100.0, gt=0, description="robot/clock messages per sim second")
    truth_rate: float = Field(50.0, gt=0)
    start_paused: bool = False
    lockstep_keys: list[str] = Field(default_factory=list, description="consumer keys to wait for per frame")
    lockstep_timeout: float = Field(5.0, gt=0)
    deviations: dict = Field(default_factory=dict, description="true robot deviations from robot.yaml")
    standin: bool = Field(True, description="run the Arduino stand-in on a pty")
    pty_link: str = Field("", description="symlink to the stand-in's pty (default /tmp/robotstack-$USER/arduino)")
    serial_tcp: str = Field("", description="also serve the stand-in's serial line on TCP at HOST:PORT (compose: "
                            "0.0.0.0:5760; the motor bridge then opens socket://replay:5760)")

    @field_validator("serial_tcp")
    @classmethod
    def _hostport(cls, v: str) -> str:
        if v.strip():
            from replay.serial_tcp import parse_hostport

            parse_hostport(v)
        return v.strip()


class ReplayNode(Node):
    name = "replay"

    def setup(self) -> None:
        s: ReplaySettings = self.settings
        try:
            self.world = load_world(s.world)
        except (WorldError, FileNotFoundError) as e:
            raise SystemExit(f"replay: {e}") from None
        self.sim = Simulator(self.world, self.robot, SimConfig(s.physics_dt, s.camera_rate, s.width, s.height),
                             self.rng, deviations=s.deviations or None)
        self.frames = self.collisions = self.lockstep_timeouts = self.frames_dropped = 0  # health counters
        self.standin = None
        if s.standin:
            self.standin = _make_standin(self, s)
        self.pub_raw = self.bus.publisher("hw/camera/raw", sensors.RawRgbdFrame)
        self.pub_clock = self.bus.publisher("robot/clock", system.Clock)
        self.pub_pose = self.bus.publisher("sim/truth/pose", sim.TruePose)
        self.pub_coll = self.bus.publisher("sim/truth/collision", sim.Collision)
        self.pub_world = self.bus.publisher("sim/truth/world", sim.TrueWorld)
        self.bus.queryable("sim/control", sim.SimControl, sim.SimControlReply, self.on_control)
        self._acks: dict[str, float] = {k: -1.0 for k in s.lockstep_keys}
        for k in s.lockstep_keys:
            self.bus.subscribe_stamps(k, lambda t, k=k: self._ack(k, t))
        self._cv = threading.Condition()
        self._paused = s.start_paused
        self._step_until: float | None = None
        self._rate = s.real_time_factor
        self._stop = threading.Event()
        self._shot: tuple[float, tuple[float, float, float]] | None = None
        self._true_world = self._make_true_world()
        self.bus.timer(2.0, lambda: self.pub_world.put(self._true_world), first=0.0)
        self._thread = threading.Thread(target=self._loop, name="sim", daemon=True)
        self._thread.start()
        self.log.info("world %s, camera %dx%d at %.0f Hz, real-time factor %s%s", self.world.name, s.width, s.height,
                      s.camera_rate, s.real_time_factor or "max", ", paused" if self._paused else "")

    # ---- control ------------------------------------------------------------------------------
    def on_control(self, req: sim.SimControl) -> sim.SimControlReply:
        with self._cv:
            if req.action == "pause":
                self._paused = True
            elif req.action == "resume":
                self._paused, self._step_until = False, None
            elif req.action == "step":
                if req.value <= 0:
                    return sim.SimControlReply(ok=False, message="step needs a positive duration [s]", sim_time=self.sim.t)
                self._paused, self._step_until = False, self.sim.t + req.value
            elif req.action == "rate":
                if req.value < 0:
                    return sim.SimControlReply(ok=False, message="rate must be >= 0", sim_time=self.sim.t)
                self._rate = req.value
            else:
                return sim.SimControlReply(ok=False, message=f"unknown action {req.action!r} "
                                           "(pause, resume, step, rate)", sim_time=self.sim.t)
            self._cv.notify_all()
        return sim.SimControlReply(ok=True, message=req.action, sim_time=self.sim.t)

    def _ack(self, key: str, stamp: float) -> None:
        with self._cv:
            self._acks[key] = max(self._acks[key], stamp)
            self._cv.notify_all()

    # ---- the loop -------------------------------------------------------------------------------
    # Two threads: the physics thread owns sim time (physics, the stand-in's serial line, clock,
    # truth) and must run smoothly, like the board; the camera thread renders each exposure the
    # physics thread hands it (at the pose of the exposure time) and publishes it when done, as a
    # camera delivers a frame some milliseconds after exposure. A frame still rendering when the
    # next exposure is due makes that exposure a dropped frame. In lockstep the physics thread
    # waits for the frame to be rendered and taken by every listed consumer.
    def _loop(self) -> None:
        s: ReplaySettings = self.settings
        sim_ = self.sim
        next_clock = next_truth = 0.0
        wall0, sim0 = time.monotonic(), sim_.t
        last_shot: float | None = None
        last_report = time.monotonic()
        cam = threading.Thread(target=self._camera_loop, name="sim-camera", daemon=True)
        cam.start()
        try:
            while not self._stop.is_set():
                with self._cv:
                    while (self._paused or (self._step_until is not None and sim_.t >= self._step_until)) \
                            and not self._stop.is_set():
                        self._paused = True
                        self._step_until = None
                        self._cv.wait(0.2)
                        wall0, sim0 = time.monotonic(), sim_.t
                    rate = self._rate
                for c in sim_.step():
                    self.collisions += 1
                    self._publish_collision(c)
                t = sim_.t
                if t >= next_clock:
                    next_clock = t + 1.0 / s.clock_rate
                    self._publish_clock(t, rate)
                if t >= next_truth:
                    next_truth = t + 1.0 / s.truth_rate
                    self._publish_truth(t)
                if sim_.frame_due():
                    if self._acks and last_shot is not None:
                        self._wait_consumers(last_shot)
                        wall0, sim0 = time.monotonic(), sim_.t  # waiting is not falling behind
                    shot = sim_.take_shot()
                    with self._cv:
                        if self._shot is None:
                            self._shot = shot
                            self._cv.notify_all()
                        else:
                            self.frames_dropped += 1
                    if self._acks:  # lockstep: the frame is made before time goes on
                        with self._cv:
                            self._cv.wait_for(lambda: self._shot is None or self._stop.is_set())
                    last_shot = shot[0]
                if rate > 0:
                    ahead = (sim_.t - sim0) / rate - (time.monotonic() - wall0)
                    if ahead > 0.001:
                        time.sleep(ahead)
                    elif ahead < -0.5:  # far behind (slow machine): re-anchor instead of racing
                        wall0, sim0 = time.monotonic(), sim_.t
                if time.monotonic() - last_report > 10.0:
                    last_report = time.monotonic()
                    self.log.info("sim t=%.1f s, %d frames (%d dropped), %d collisions", sim_.t, self.frames,
                                  self.frames_dropped, self.collisions)
        except Exception:
            self.log.exception("simulator loop failed")
            self.set_health(system.SERVICE_ERROR, "simulator loop failed (see log)")
        finally:
            cam.join(timeout=1.0)

    def _camera_loop(self) -> None:
        try:
            while True:
                with self._cv:
                    self._cv.wait_for(lambda: self._shot is not None or self._stop.is_set())
                    if self._stop.is_set():
                        return
                    t, pose = self._shot
                f = self.sim.render(t, pose)
                self._publish_frame(f)
                with self._cv:
                    self._shot = None
                    self._cv.notify_all()
        except Exception:
            self.log.exception("camera thread failed")
            self.set_health(system.SERVICE_ERROR, "camera thread failed (see log)")

    def _wait_consumers(self, stamp: float) -> None:
        end = time.monotonic() + self.settings.lockstep_timeout
        with self._cv:
            while not self._stop.is_set():
                late = [k for k, v in self._acks.items() if v < stamp - 1e-6]
                if not late:
                    return
                left = end - time.monotonic()
                if left <= 0:
                    self.lockstep_timeouts += 1
                    self.log.warning("lockstep: %s did not finish the frame at t=%.3f within %.1f s; going on",
                                     ", ".join(late), stamp, self.settings.lockstep_timeout)
                    return
                self._cv.wait(min(left, 0.2))

    # ---- publishing -----------------------------------------------------------------------------
    def _publish_clock(self, t: float, rate: float) -> None:
        m = system.Clock(rate=rate, paused=False, source="simulator")
        to_timestamp(t, m.time)
        self.pub_clock.put(m)

    def _publish_truth(self, t: float) -> None:
        self.pub_pose.put(true_pose_msg(self.header("world", t), self.sim.physics))

    def _publish_collision(self, c) -> None:
        self.pub_coll.put(collision_msg(self.header("world", c.t), c))
        self.log.warning("collision with %s at (%.2f, %.2f)", c.what, *c.contact)

    def _publish_frame(self, f) -> None:
        self.pub_raw.put(raw_frame_msg(self.header("camera", f.t), f))
        self.frames += 1

    def _make_true_world(self) -> sim.TrueWorld:
        grid, origin = self.world.occupancy_grid(0.05)
        m = sim.TrueWorld(header=self.header("world", 0.0), world=self.world.name, resolution=0.05)
        codec.to_ndarray(np.ascontiguousarray(grid.astype(np.uint8)), m.occupancy)
        m.origin.x, m.origin.y = origin
        m.start_world.x, m.start_world.y, m.start_world.theta = self.world.start
        for i, o in enumerate(self.world.objects, start=1):
            to = m.objects.add(id=i, name=str(o.id), kind=o.kind, colour=o.colour, size=o.size, hollow=o.hollow)
            to.pose_world.x, to.pose_world.y, to.pose_world.theta = o.x, o.y, o.theta
        return m

    def shutdown(self) -> None:
        if not hasattr(self, "_thread"):
            return  # setup() failed before the loop started
        self._stop.set()
        with self._cv:
            self._cv.notify_all()
        self._thread.join(timeout=1.0)
        if self.standin is not None:
            self.standin.close()

    def counters(self) -> dict[str, int]:
        out = {"frames": self.frames, "frames_dropped": self.frames_dropped, "collisions": self.collisions,
               "lockstep_timeouts": self.lockstep_timeouts, "sim_time_ms": int(self.sim.t * 1000)}
        if self.standin is not None and self.standin.tcp is not None:
            out.update(self.standin.tcp.counters)
        return out


def raw_frame_msg(header, f) -> sensors.RawRgbdFrame:
    """A rendered frame (replay.sim.Frame) as the camera device delivers it on hw/camera/raw."""
    h, w = f.depth_mm.shape
    m = sensors.RawRgbdFrame(header=header, device_time=f.t, depth_unit_m=0.001, depth_registered=True,
                             device="simulator")
    m.color.width, m.color.height, m.color.encoding, m.color.step = w, h, "rgb8", w * 3
    m.color.data = f.rgb.tobytes()
    m.depth.width, m.depth.height, m.depth.encoding, m.depth.step = w, h, "16UC1", w * 2
    m.depth.data = f.depth_mm.astype("<u2").tobytes()
    return m


def true_pose_msg(header, physics) -> sim.TruePose:
    x, y, th = physics.true_pose()
    v, w = physics.body_velocity()
    m = sim.TruePose(header=header, linear=v, angular=w)
    m.pose_world_base.x, m.pose_world_base.y, m.pose_world_base.theta = x, y, th
    return m


def collision_msg(header, c) -> sim.Collision:
    m = sim.Collision(header=header, what=c.what)
    m.pose_world_base.x, m.pose_world_base.y, m.pose_world_base.theta = c.pose
    m.contact_world.x, m.contact_world.y = c.contact
    return m


class _AttachedStandIn:
    """The Arduino stand-in (replay/standin.py) inside the simulator, on the simulator's physics."""

    def __init__(self, sim_: Simulator, link: str | None, log, serial_tcp: str = ""):
        import os
        from pathlib import Path

        from boardproto.boardcore import DEFAULT_LIB, BoardCore, load
        from replay.standin import StandIn

        lib = Path(os.environ.get("BOARDCORE_LIB", DEFAULT_LIB))
        if not lib.exists():
            raise FileNotFoundError(f"{lib} is missing: run `make native` (or `make -C firmware standin`)")
        self.standin = StandIn(sim_.physics, BoardCore(load(lib)), baud=sim_.robot.serial.baud)
        import getpass

        self.link = Path(link or f"/tmp/robotstack-{os.environ.get('USER') or getpass.getuser()}/arduino")
        self.link.parent.mkdir(parents=True, exist_ok=True)
        tmp = self.link.with_name(f".{self.link.name}.{os.getpid()}")
        tmp.unlink(missing_ok=True)
        os.symlink(self.standin.path, tmp)
        os.replace(tmp, self.link)
        sim_.driver = self.standin
        log.info("Arduino stand-in on %s (link %s), %d baud paced", self.standin.path, self.link,
                 sim_.robot.serial.baud)
        self.tcp = None
        if serial_tcp:
            from replay.serial_tcp import SerialTcpServer, parse_hostport

            try:
                self.tcp = SerialTcpServer(self.standin.path, *parse_hostport(serial_tcp), log=log)
            except OSError:
                self.close()
                raise

    def close(self) -> None:
        import os

        if getattr(self, "tcp", None) is not None:
            self.tcp.close()
        try:
            if os.readlink(self.link) == self.standin.path:
                self.link.unlink()
        except OSError:
            pass
        self.standin.close()


def _make_standin(node: ReplayNode, s: ReplaySettings):
    try:
        return _AttachedStandIn(node.sim, s.pty_link or None, node.log, s.serial_tcp)
    except (ImportError, OSError) as e:
        node.set_health(system.SERVICE_DEGRADED, f"no Arduino stand-in: {e}")
        return None
