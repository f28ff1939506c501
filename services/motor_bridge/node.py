"""Motor bridge node: robot/drive/cmd_vel and robot/safety/estop in, WHEEL_CMD frames out on a serial
port; board telemetry in, robot/drive/odom, robot/drive/ir and robot/drive/imu out.

The port (`port` / ROBOT_PORT: /dev/ttyACM0, the stand-in's pty link, the simavr harness's pty, or
`socket://HOST:PORT`, the stand-in's line over TCP from another container) is opened with pyserial; a
missing device degrades health ("no serial device at X") and is retried every `reconnect_period`, and a
port that goes away (read or write error, or no telemetry for `stale_reopen` s) is closed and reopened.
Safety, all in the bridge and none of it needing the executive: wheels stop when cmd_vel stops arriving
for `cmd_timeout` s, at once on an engaged e-stop (motion refused until it is released and a new command
arrives; with `estop_latch`, a (re)started bridge keeps the wheels stopped until it has received the current
e-stop state, which the gateway republishes at 2 Hz), and forward motion is refused while the front IR sensor sees an obstacle closer than
`ir_stop_distance` (backward and turning in place stay allowed). The board's own watchdog (150 ms) stops
the motors if this process dies.
"""

from __future__ import annotations

import errno
import logging
import math
import string
import threading
import time
from collections import deque
from collections.abc import Callable
from pathlib import Path
from typing import Protocol

from pydantic import Field, field_validator

import boardproto as bp
from motor_bridge import convert, core
from runtime.bus import Qos
from runtime.msgs import drive, sensors, system
from runtime.node import Node
from runtime.robot import REPO_ROOT
from runtime.settings import ServiceSettings

State = system.ServiceState
log = logging.getLogger("motor_bridge")


def expand_path(path: str) -> str:
    """$VAR / ${VAR} expanded, with $USER falling back to the login name when the environment lacks it
    (the stack's per-user pty link /tmp/robotstack-${USER}/arduino must resolve the same everywhere)."""
    import getpass
    import os

    env = dict(os.environ)
    env.setdefault("USER", getpass.getuser())
    return string.Template(path).safe_substitute(env)


class MotorBridgeSettings(ServiceSettings):
    service: str = "motor_bridge"
    port: str = Field("/dev/ttyACM0", description="serial device: /dev/ttyACM*, a stand-in or simavr pty, or a "
                      "pyserial URL such as socket://replay:5760 (the stand-in's line over TCP)")
    baud: int = Field(0, ge=0, description="0: the robot description's serial.baud")
    cmd_timeout: float = Field(0.5, gt=0, description="stop the wheels this long after the last cmd_vel [s]")
    send_period: float = Field(0.05, gt=0, le=0.12, description="WHEEL_CMD period [s]; below the board watchdog")
    reconnect_period: float = Field(0.5, gt=0, description="retry a missing or lost port every [s]")
    telemetry_timeout: float = Field(0.5, gt=0, description="degraded when no telemetry for [s]")
    stale_reopen: float = Field(2.0, gt=0, description="reopen the port when no telemetry for [s]")
    ir_stop_distance: float = Field(0.20, ge=0, description="refuse forward motion when front IR < [m]")
    ir_bumper_sensor: str = "front"
    estop_latch: bool = Field(False, description="after a (re)start, refuse motion until the current e-stop state "
                              "arrives on robot/safety/estop (the gateway republishes it at 2 Hz)")
    kalman_q: float = Field(0.04, ge=0)
    kalman_r: float = Field(0.01, gt=0)
    imu_calibration_samples: int = Field(25, ge=1, description="samples at rest averaged into a_x0 (eq. 18)")
    ir_table_dir: Path = REPO_ROOT / "deploy" / "ir"
    send_config: bool = Field(True, description="send CONFIG (description + pid_* below) until the board applies it")
    # Board PID gains and watchdog for CONFIG; defaults are the firmware's (board_core.h BC_DEFAULT_*)
    pid_kp: float = Field(8.0, ge=0, description="PWM per rad/s of error")
    pid_ki: float = Field(150.0, ge=0, description="PWM per rad of integrated error")
    pid_kd: float = Field(0.0, ge=0, description="PWM per rad/s^2")
    pid_i_limit: int = Field(200, ge=0, le=65535, description="integral clamp [PWM counts]")
    board_watchdog_ms: int = Field(150, ge=20, le=190, description="board stops the motors this long after a WHEEL_CMD")

    @field_validator("port")
    @classmethod
    def _expand(cls, v: str) -> str:
        if not v.strip():
            raise ValueError("port must name a serial device")
        return expand_path(v)


class Port(Protocol):
    def read(self, n: int) -> bytes: ...
    def write(self, data: bytes) -> int | None: ...
    def close(self) -> None: ...


PortFactory = Callable[[str, int], Port]


class NoDevice(OSError):
    pass


def open_serial(path: str, baud: int) -> Port:
    """pyserial on a device or pty: raw 8N1, short read timeout; NoDevice when nothing is there.

    A URL (`socket://HOST:PORT`: the stand-in's line served over TCP from another container) goes through
    pyserial's URL handlers instead; those take no `exclusive` (a TCP server has one client at a time anyway).
    """
    import serial

    if "://" in path:
        return _open_url(path, baud)
    try:
        return serial.Serial(path, baud, timeout=0.02, write_timeout=0.2, exclusive=True)
    except serial.SerialException as e:
        if getattr(e, "errno", None) in (errno.ENOENT, errno.ENXIO, errno.ENODEV) or not Path(path).exists():
            raise NoDevice(f"no serial device at {path}") from None
        raise OSError(f"cannot open {path}: {e}") from None


def _open_url(url: str, baud: int) -> Port:
    import serial
    from serial.urlhandler import protocol_socket

    class SocketSerial(protocol_socket.Serial):
        """pyserial's socket:// port whose `in_waiting` is the byte count (pyserial's says only 0 or 1), so the
        reader takes what has arrived in one call, as from a tty."""

        @property
        def in_waiting(self) -> int:
            import array
            import fcntl
            import termios

            if not self.is_open or self._socket is None:
                raise serial.PortNotOpenError()
            buf = array.array("i", [0])
            fcntl.ioctl(self._socket.fileno(), termios.FIONREAD, buf)
            return buf[0]

    try:
        if url.startswith("socket://"):
            return SocketSerial(url, baud, timeout=0.02, write_timeout=0.2)
        return serial.serial_for_url(url, baud, timeout=0.02, write_timeout=0.2)
    except serial.SerialException as e:
        # nothing listening (yet), or the name does not resolve (the container is not up): retried
        raise NoDevice(f"no serial device at {url} ({str(e).removeprefix(f'Could not open port {url}: ')})") from None
    except ValueError as e:
        raise OSError(f"cannot open {url}: {e}") from None


class MotorBridgeNode(Node):
    name = "motor_bridge"

    def __init__(self, *args, port_factory: PortFactory | None = None, monotonic: Callable[[], float] | None = None,
                 **kw):
        super().__init__(*args, **kw)
        self._port_factory = port_factory or open_serial
        # the time command timeouts, ramps and telemetry are measured on: the wall's monotonic clock on the
        # robot; the simulated time in a lockstep scenario run (so a trial does not depend on the machine)
        self._now = monotonic or time.monotonic

    # ------------------------------------------------------------------ setup
    def setup(self) -> None:
        s: MotorBridgeSettings = self.settings  # type: ignore[assignment]
        self.params = core.DriveParams.from_robot(self.robot)
        self.baud = s.baud or self.robot.serial.baud
        d = self.robot.drive
        self.odo = core.Odometer(d.ticks_per_rev, d.wheel_radius, d.base_width)
        tables: dict[str, core.IrCalibration] = {}
        self.ir: list[core.IrSensorChannel] = []
        for sensor in self.robot.ir_sensors:
            if sensor.model not in tables:
                tables[sensor.model] = core.IrCalibration.load(s.ir_table_dir / f"{sensor.model}.csv",
                                                               sensor.min_range, sensor.max_range, sensor.model)
            self.ir.append(core.IrSensorChannel(sensor.name, sensor.adc_channel, tables[sensor.model],
                                                s.kalman_q, s.kalman_r))
        if s.ir_bumper_sensor not in [c.name for c in self.ir]:
            raise ValueError(f"ir_bumper_sensor {s.ir_bumper_sensor!r} is not in the robot description")
        self.tilt = core.TiltEstimator(s.imu_calibration_samples)

        self._lock = threading.RLock()  # command state
        self._port_lock = threading.Lock()  # the serial port
        self._port: Port | None = None
        self._reader = bp.FrameReader()
        self._cmd: tuple[float, float, float] | None = None  # (v, w, monotonic receipt)
        self._estop = False
        self._estop_known = not s.estop_latch  # latched: nothing moves before the e-stop state is known
        self._blocked = False
        self._applied = (0.0, 0.0)  # ramped (v, w) last sent
        self._last_send = self._now()
        self._stopped_reason = "no command yet"
        self._tx_seq = 0
        self._sent: dict[int, float] = {}
        self.rtt: deque[float] = deque(maxlen=500)
        self._last_tel: bp.Telemetry | None = None
        self._last_tel_time = 0.0
        self._last_config = 0.0
        self._clamp_logged = 0.0
        self._board: dict[str, int] = {}
        self.n = {k: 0 for k in ("telemetry", "odom", "tx_frames", "tx_errors", "cmd_vel", "cmd_clamped",
                                 "cmd_timeouts", "estop_engaged", "cmd_before_estop_state", "bumper_refusals", "reconnects", "port_lost",
                                 "board_resets", "sync_bytes")}
        self._syncing = False

        self.odom_pub = self.bus.publisher("robot/drive/odom", drive.Odometry)
        self.ir_pub = self.bus.publisher("robot/drive/ir", sensors.IrRanges)
        self.imu_pub = self.bus.publisher("robot/drive/imu", sensors.Imu)
        self.bus.subscribe("robot/drive/cmd_vel", drive.VelocityCommand, self.on_cmd_vel, qos=Qos.RELIABLE)
        self.bus.subscribe("robot/safety/estop", drive.EStop, self.on_estop, qos=Qos.RELIABLE)
        self.bus.timer(s.send_period, self._send_tick)
        self.set_health(State.SERVICE_DEGRADED, f"connecting to {s.port}")
        self._running = True
        self._io = threading.Thread(target=self._io_loop, name="motor_bridge-serial", daemon=True)
        self._io.start()

    def shutdown(self) -> None:
        self._running = False
        with self._lock:
            self._cmd = None
        self._write_command(0.0, 0.0)  # leave the wheels stopped, not to the board watchdog
        self._io.join(2.0)
        self._close_port()

    def counters(self) -> dict[str, int]:
        out = dict(self.n)
        out.update({f"rx_err_{k}": v for k, v in self._reader.errors.items()})
        out["rx_frames"] = self._reader.frames
        out.update(self._board)
        if self.rtt:
            srt = sorted(self.rtt)
            out["rtt_p50_us"] = int(srt[len(srt) // 2] * 1e6)
            out["rtt_p99_us"] = int(srt[min(len(srt) - 1, int(0.99 * len(srt)))] * 1e6)
        return out

    @property
    def decoder_errors(self) -> dict[str, int]:
        return dict(self._reader.errors)

    # ------------------------------------------------------------------ commands
    def on_cmd_vel(self, msg: drive.VelocityCommand) -> None:
        with self._lock:
            self.n["cmd_vel"] += 1
            if not self._estop_known:
                self.n["cmd_before_estop_state"] += 1
                self._stopped_reason = "waiting for the e-stop state (robot/safety/estop)"
                return
            if self._estop:
                self._stopped_reason = "e-stop engaged"
                return  # refused until released
            self._cmd = (msg.linear, msg.angular, self._now())
        self._send_now()

    def on_estop(self, msg: drive.EStop) -> None:
        with self._lock:
            was, first = self._estop, not self._estop_known
            self._estop = bool(msg.engaged)
            self._estop_known = True
            if self._estop:
                self._cmd = None
                self._applied = (0.0, 0.0)
        if first:
            self.log.info("e-stop state received from %s: %s", msg.source or "?",
                          "ENGAGED: the wheels stay stopped" if msg.engaged else "released: motion allowed")
            if self.health[1].startswith("waiting for the e-stop state"):
                self.set_health(State.SERVICE_OK)
        if msg.engaged:
            self._write_command(0.0, 0.0)  # at once, not at the next tick
            if not was:
                self.n["estop_engaged"] += 1
                self.log.warning("e-stop engaged by %s: %s", msg.source or "?", msg.reason or "no reason given")
        elif was:
            self.log.info("e-stop released by %s; waiting for a new command", msg.source or "?")

    def _target(self, now: float) -> tuple[float, float, str]:
        """(v, w) to apply now after timeout, e-stop, limits, IR bumper and acceleration ramp."""
        s: MotorBridgeSettings = self.settings  # type: ignore[assignment]
        with self._lock:
            dt = now - self._last_send
            self._last_send = now
            if self._estop or not self._estop_known:
                self._applied = (0.0, 0.0)
                return 0.0, 0.0, "e-stop engaged" if self._estop else "waiting for the e-stop state"
            if self._cmd is None:
                self._applied = (0.0, 0.0)
                return 0.0, 0.0, self._stopped_reason
            v, w, t = self._cmd
            if now - t > s.cmd_timeout:
                self._cmd = None
                self._applied = (0.0, 0.0)
                self.n["cmd_timeouts"] += 1
                self._stopped_reason = f"no cmd_vel for {s.cmd_timeout} s"
                self.log.info("cmd_vel timeout (%.2f s): stopping the wheels", s.cmd_timeout)
                return 0.0, 0.0, self._stopped_reason
            t_ = core.wheels_from_twist(v, w, self.params)
            if t_.clamped:
                self.n["cmd_clamped"] += 1
                if now - self._clamp_logged > 1.0:
                    self._clamp_logged = now
                    self.log.warning("cmd_vel (%.3f, %.3f) beyond limits: %s", v, w, "; ".join(t_.clamped))
            v, w = t_.linear, t_.angular
            if self._blocked and v > 0:
                self.n["bumper_refusals"] += 1
                v = 0.0
            v = _accel_limit(self._applied[0], v, self.params.max_linear_accel, dt)
            w = _accel_limit(self._applied[1], w, self.params.max_angular_accel, dt)
            self._applied = (v, w)
            return v, w, ""

    def _send_tick(self) -> None:
        self._send_now()

    def _send_now(self) -> None:
        v, w, _ = self._target(self._now())
        wheels = core.wheels_from_twist(v, w, self.params)
        self._write_command(wheels.left, wheels.right)

    def _write_command(self, left: float, right: float) -> None:
        with self._port_lock:
            if self._port is None:
                return
            self._tx_seq = (self._tx_seq + 1) & 0xFFFF or 1
            seq = self._tx_seq
            try:
                self._port.write(bp.encode_wheel_command(seq, left, right))
            except Exception as e:  # noqa: BLE001 - any port failure means: reopen
                self.n["tx_errors"] += 1
                self._lose_port_locked(self._port, f"write to {self.settings.port} failed ({e})")
                return
            self.n["tx_frames"] += 1
            self._sent[seq] = self._now()
            if len(self._sent) > 256:
                for k in list(self._sent)[:128]:
                    del self._sent[k]

    # ------------------------------------------------------------------ serial link
    def _close_port(self) -> None:
        with self._port_lock:
            self._drop_port_locked()

    def _lose_port(self, port: Port, why: str) -> None:
        with self._port_lock:
            self._lose_port_locked(port, why)

    def _lose_port_locked(self, port: Port, why: str) -> None:
        """The one place a lost link is handled, whoever noticed it (reader, writer, stale telemetry): counted
        once per opened port in `port_lost`, reported in health, the port closed for the reader to reopen."""
        if port is not self._port:
            return  # already lost and handled by the other side
        self.n["port_lost"] += 1
        self.log.warning("%s; reconnecting", why)
        self.set_health(State.SERVICE_DEGRADED, why)
        self._drop_port_locked()

    def _drop_port_locked(self) -> None:
        if self._port is not None:
            try:
                self._port.close()
            except Exception:  # noqa: BLE001
                pass
            self._port = None

    def _io_loop(self) -> None:
        s: MotorBridgeSettings = self.settings  # type: ignore[assignment]
        connected_at = 0.0
        while self._running:
            with self._port_lock:
                port = self._port
            if port is None:
                try:
                    port = self._port_factory(s.port, self.baud)
                except NoDevice as e:
                    self.set_health(State.SERVICE_DEGRADED, str(e))
                    self._sleep(s.reconnect_period)
                    continue
                except OSError as e:
                    self.set_health(State.SERVICE_DEGRADED, str(e))
                    self._sleep(s.reconnect_period)
                    continue
                try:
                    port.reset_input_buffer()  # a backlog from before we opened is stale
                except (AttributeError, OSError):
                    pass
                self._syncing = True  # we may have joined mid-frame: skip to the first delimiter
                with self._port_lock:
                    self._port = port
                self.n["reconnects"] += 1
                self._reader = _carry_over(self._reader)
                self.odo.rebase()
                self._last_tel = None
                connected_at = self._now()
                self._last_config = 0.0
                self.log.info("opened %s at %d baud", s.port, self.baud)
            try:
                # what is there now, else block (up to the port timeout) for the first byte: read(512)
                # would wait for the full timeout whenever fewer bytes arrive, adding up to 20 ms
                data = port.read(max(1, min(4096, getattr(port, "in_waiting", 512))))
            except Exception as e:  # noqa: BLE001 - pyserial raises SerialException / OSError / TypeError
                if not self._running:
                    break  # shutdown closed the port under us
                self._lose_port(port, f"serial device at {s.port} went away ({e})")
                self._sleep(s.reconnect_period)
                continue
            now = self._now()
            if data:
                self.feed_bytes(data, now)
            since = now - (self._last_tel_time if self._last_tel is not None else connected_at)
            if since > s.stale_reopen:
                self._lose_port(port, f"no telemetry from {s.port} for {since:.1f} s")
            elif since > s.telemetry_timeout:
                self.set_health(State.SERVICE_DEGRADED, f"no telemetry from {s.port}")

    def feed_bytes(self, data: bytes, now: float) -> int:
        """The host decoder path: bytes from the port in, telemetry acted on; returns frames decoded.
        Never raises on input: bad frames are counted per kind (FrameReader.errors) and dropped."""
        n = 0
        if self._syncing:
            i = data.find(0)
            if i < 0:
                self.n["sync_bytes"] += len(data)
                return 0
            self.n["sync_bytes"] += i
            data = data[i + 1:]
            self._syncing = False
        for frame in self._reader.feed(data):
            n += 1
            if isinstance(frame, bp.Telemetry):
                self._on_telemetry(frame, now)
        return n

    def _sleep(self, dt: float) -> None:
        end = time.monotonic() + dt
        while self._running and time.monotonic() < end:
            time.sleep(min(0.05, dt))

    # ------------------------------------------------------------------ telemetry
    def _on_telemetry(self, tel: bp.Telemetry, now: float) -> None:
        s: MotorBridgeSettings = self.settings  # type: ignore[assignment]
        prev = self._last_tel
        dt = 0.0
        if prev is not None:
            dt_ms = (tel.time_ms - prev.time_ms) & 0xFFFFFFFF
            if tel.time_ms < prev.time_ms and dt_ms > 60_000:  # time went back: the board reset
                self.n["board_resets"] += 1
                self.log.warning("board time went back (%d -> %d ms): board reset", prev.time_ms, tel.time_ms)
                self.odo.rebase()
                dt_ms = 0
            dt = dt_ms / 1000.0
        self._last_tel, self._last_tel_time = tel, now
        self.n["telemetry"] += 1
        sent = self._sent.pop(tel.last_cmd_seq, None)
        if sent is not None:
            self.rtt.append(now - sent)
        self._board = {"board_err_crc": tel.err_crc, "board_err_cobs": tel.err_cobs,
                       "board_err_version": tel.err_version, "board_err_length": tel.err_length,
                       "board_err_type": tel.err_type, "board_rejected": tel.rejected}
        if s.send_config and not tel.flag(bp.ST_CONFIG_APPLIED) and now - self._last_config > 1.0:
            self._last_config = now
            self._send_config()

        pose = self.odo.update(tel.enc_left, tel.enc_right, dt)
        stamp = self.clock.now()
        self.odom_pub.put(convert.odometry(self.header(convert.ODOM_FRAME, stamp), pose, self.odo.linear,
                                           self.odo.angular, tel))
        self.n["odom"] += 1

        readings = [ch.process(tel.ir[ch.adc_channel]) if ch.adc_channel < len(tel.ir)
                    else ch.process(0) for ch in self.ir]
        self.ir_pub.put(convert.ir_ranges(self.header(convert.BASE_FRAME, stamp), readings))
        front = next(r for r in readings if r.name == s.ir_bumper_sensor)
        blocked = core.front_blocked(front, s.ir_stop_distance)
        with self._lock:
            newly = blocked and not self._blocked
            self._blocked = blocked
            moving_forward = self._applied[0] > 0
        if newly:
            self.log.info("IR bumper: %s sensor sees an obstacle (%s); forward motion refused", front.name,
                          f"{front.range:.3f} m" if math.isfinite(front.range) else "too near")
            if moving_forward:
                self._send_now()

        imu = core.imu_from_raw(tel.accel, tel.gyro, not tel.flag(bp.ST_IMU_MISSING))
        tilt = self.tilt.update(imu.accel[0], imu.accel[2]) if imu.present else math.nan
        self.imu_pub.put(convert.imu(self.header(convert.IMU_FRAME, stamp), imu, tilt))

        if not self._estop_known:
            if self.health[0] != State.SERVICE_DEGRADED or not self.health[1].startswith("waiting for the e-stop"):
                self.set_health(State.SERVICE_DEGRADED, "waiting for the e-stop state on robot/safety/estop "
                                                        "(the gateway republishes it): the wheels stay stopped")
        elif self.health[0] != State.SERVICE_OK:
            self.set_health(State.SERVICE_OK)

    def _send_config(self) -> None:
        d, s = self.robot.drive, self.settings
        cfg = bp.Config.from_si(0, s.pid_kp, s.pid_ki, s.pid_kd, i_limit_pwm=s.pid_i_limit,
                                deadband_left=d.pwm_deadband_left, deadband_right=d.pwm_deadband_right,
                                pwm_limit=d.pwm_max, watchdog_ms=s.board_watchdog_ms,
                                ticks_per_rev=d.ticks_per_rev, speed_limit_rad_s=d.max_wheel_speed)
        with self._port_lock:
            if self._port is None:
                return
            self._tx_seq = (self._tx_seq + 1) & 0xFFFF or 1
            try:
                self._port.write(bp.encode_config(_with_seq(cfg, self._tx_seq)))
                self.n["tx_frames"] += 1
            except Exception as e:  # noqa: BLE001
                self.log.warning("write to %s failed: %s", self.settings.port, e)
                self._drop_port_locked()


def _accel_limit(current: float, target: float, max_accel: float, dt: float) -> float:
    """Speed-ups are ramped at max_accel; slowing down (and stopping) is never delayed."""
    if current * target < 0:
        current = 0.0
    if abs(target) <= abs(current) or not math.isfinite(max_accel):
        return target
    return core.ramp(current, target, max_accel, dt)


def _with_seq(cfg: bp.Config, seq: int) -> bp.Config:
    from dataclasses import replace

    return replace(cfg, seq=seq)


def _carry_over(old: bp.FrameReader) -> bp.FrameReader:
    """A fresh stream decoder for a new connection that keeps the error counts."""
    new = bp.FrameReader()
    new.errors = old.errors
    new.frames = old.frames
    return new
