"""The bridge node on the in-process bus with a fake serial port: wiring only."""

from __future__ import annotations

import json
import math
import threading
import time

import pytest
from motor_bridge_fakes import FakeDevice  # noqa: I001  (tests/motor_bridge on sys.path via conftest)

import boardproto as bp
from motor_bridge.core import IrCalibration
from motor_bridge.node import MotorBridgeNode, MotorBridgeSettings
from runtime.bus import Hub, InProcBus, Qos, Role
from runtime.msgs import drive, sensors, system
from runtime.robot import REPO_ROOT, load_robot
from support.wait import holds_for, wait_for

ROBOT = load_robot(overrides={"limits": {"linear_acceleration": 1000.0, "angular_acceleration": 1000.0}})
R, B, M = ROBOT.drive.wheel_radius, ROBOT.drive.base_width, ROBOT.drive.ticks_per_rev
GP2D12 = IrCalibration.load(REPO_ROOT / "deploy" / "ir" / "GP2D12.csv", 0.10, 0.80)




def adc(volt: float) -> int:
    return round(volt / 5.0 * 1023)


class Rig:
    def __init__(self, present=True, **settings):
        self.hub = Hub()
        self.dev = FakeDevice(present)
        self.settings = MotorBridgeSettings(health_period=0.1, port="/dev/fake0", **settings)
        self.node = MotorBridgeNode(InProcBus("motor_bridge", self.hub), self.settings, robot=ROBOT,
                                    port_factory=self.dev)
        self.exec_bus = InProcBus("executive", self.hub)
        self.op = InProcBus("robotctl", self.hub, Role.TOOL)
        self.obs = InProcBus("observer", self.hub, Role.EVALUATOR)
        self.lock = threading.Lock()
        self.odom: list[drive.Odometry] = []
        self.ir: list[sensors.IrRanges] = []
        self.imu: list[sensors.Imu] = []
        self.health: list[system.HealthStatus] = []
        for key, t, lst in (("robot/drive/odom", drive.Odometry, self.odom), ("robot/drive/ir", sensors.IrRanges, self.ir),
                            ("robot/drive/imu", sensors.Imu, self.imu),
                            ("robot/health/status/motor_bridge", system.HealthStatus, self.health)):
            self.obs.subscribe(key, t, lambda m, lst=lst: self._add(lst, m), qos=Qos.RELIABLE)
        self.cmd = self.exec_bus.publisher("robot/drive/cmd_vel", drive.VelocityCommand)
        self.estop = self.op.publisher("robot/safety/estop", drive.EStop)
        self.node.start()
        self.t_ms = 0
        self.enc = [0, 0]
        self.ir_codes = [0] * 6

    def _add(self, lst, m):
        with self.lock:
            lst.append(m)

    def telemetry(self, dl=0, dr=0, **kw):
        self.t_ms += 20
        self.enc[0] += dl
        self.enc[1] += dr
        last = self.dev.port.wheel_commands()
        fields = dict(ir=tuple(self.ir_codes), accel=(0, 0, 16384), gyro=(0, 0, 131),
                      status=bp.ST_CONFIG_APPLIED | bp.ST_HOST_SEEN, last_cmd_seq=last[-1].seq if last else 0)
        fields.update(kw)
        tel = bp.Telemetry(self.t_ms // 20, self.t_ms, self.enc[0], self.enc[1], **fields)
        self.dev.port.inbound.put(b"\x00" + bp.encode_telemetry(tel))  # idle fill first: the bridge syncs on it

    def last(self) -> bp.WheelCommand:
        cmds = self.dev.port.wheel_commands()
        return cmds[-1] if cmds else bp.WheelCommand(0, 0, 0)

    def last_health(self):
        with self.lock:
            return self.health[-1] if self.health else None

    def close(self):
        for b in (self.exec_bus, self.op, self.obs):
            b.close()
        self.node.stop()


@pytest.fixture
def rig():
    r = Rig(stale_reopen=30.0)  # tests feed telemetry by hand, sometimes seconds apart
    wait_for(lambda: r.dev.opens == 1, what="port opened")
    yield r
    r.close()


def test_missing_device_is_reported_and_retried():
    r = Rig(present=False, reconnect_period=0.05)
    try:
        wait_for(lambda: (h := r.last_health()) is not None and h.reason == "no serial device at /dev/fake0",
                 what="degraded: no serial device")
        assert r.last_health().state == system.SERVICE_DEGRADED
        r.dev.present = True
        wait_for(lambda: r.dev.opens == 1, what="reconnect")
        r.telemetry()
        wait_for(lambda: r.node.health[0] == system.SERVICE_OK, what="ok after telemetry")
    finally:
        r.close()


def test_telemetry_becomes_odometry_ir_and_imu(rig):
    rig.ir_codes[4] = adc(GP2D12.voltage_at(0.40))  # front: 40 cm
    rig.ir_codes[5] = adc(0.2)  # rear: nothing in range
    rig.telemetry()  # baseline
    n = 90  # a quarter turn of both wheels forward
    for _ in range(10):
        rig.telemetry(n // 10, n // 10)
    wait_for(lambda: len(rig.odom) >= 11 and len(rig.ir) >= 11 and len(rig.imu) >= 11, what="11 of each")
    o = rig.odom[-1]
    assert o.header.frame_id == "odom" and o.child_frame_id == "base_link"
    assert o.pose_odom_base.x == pytest.approx(2 * math.pi * R * n / M) and o.pose_odom_base.y == 0.0
    assert o.ticks_left == n and o.linear == pytest.approx(2 * math.pi * R * 9 / M / 0.02)
    ir = {r.name: r for r in rig.ir[-1].ranges}
    assert ir["front"].status == sensors.RANGE_STATUS_OK and ir["front"].range == pytest.approx(0.40, rel=0.03)
    assert ir["front"].range_filtered == pytest.approx(ir["front"].range, rel=0.01) and ir["front"].variance > 0
    assert ir["rear"].status == sensors.RANGE_STATUS_TOO_FAR and ir["rear"].range == 0.0
    assert ir["left_front"].status == sensors.RANGE_STATUS_TOO_FAR  # adc 0
    imu = rig.imu[-1]
    assert imu.present and imu.linear_acceleration.z == pytest.approx(9.80665)
    assert imu.angular_velocity.z == pytest.approx(math.radians(1.0)) and imu.tilt == pytest.approx(0.0)
    wait_for(lambda: rig.node.health[0] == system.SERVICE_OK, what="ok")


def test_cmd_vel_becomes_clamped_wheel_commands(rig, caplog):
    rig.telemetry()
    rig.cmd.put(drive.VelocityCommand(linear=0.2, angular=0.5, source="test"))
    wait_for(lambda: any(c.left_mrad_s != 0 for c in rig.dev.port.wheel_commands()), what="wheel command")
    c = [c for c in rig.dev.port.wheel_commands() if c.left_mrad_s != 0][-1]
    assert c.left_mrad_s == round((0.2 - B / 2 * 0.5) / R * 1000)
    assert c.right_mrad_s == round((0.2 + B / 2 * 0.5) / R * 1000)
    rig.cmd.put(drive.VelocityCommand(linear=5.0, angular=0.0))
    wait_for(lambda: rig.last().left_mrad_s == 6000, what="clamped to 0.3 m/s")
    assert rig.node.counters()["cmd_clamped"] >= 1
    assert "cmd_vel (5.000, 0.000) beyond limits: linear 5.000 m/s clamped to +-0.3 m/s" in caplog.text


def test_timeout_estop_and_bumper(rig):
    rig.telemetry()
    # command timeout: zero after cmd_timeout
    t_put = time.monotonic()
    rig.cmd.put(drive.VelocityCommand(linear=0.2))
    wait_for(lambda: rig.last().left_mrad_s == 4000, what="moving")
    wait_for(lambda: rig.last().left_mrad_s == 0, what="timeout stop")
    # when the bridge wrote the stop, not when this test saw it (the soak's load delays the test's looking):
    # never before cmd_timeout after the command was sent, and well within the timeout plus a few periods
    timed = rig.dev.port.timed_wheel_commands()
    t_stop = next(t for (t, c), (_, prev) in zip(timed[1:], timed, strict=False)
                  if c.left_mrad_s == 0 and prev.left_mrad_s == 4000)
    assert 0.5 <= t_stop - t_put < 1.5 and rig.node.counters()["cmd_timeouts"] == 1
    # e-stop: zero at once, commands refused until released (its latency: make bench-gateway)
    rig.cmd.put(drive.VelocityCommand(linear=0.2))
    wait_for(lambda: rig.last().left_mrad_s == 4000, what="moving again")
    rig.estop.put(drive.EStop(engaged=True, source="test", reason="unit test"))
    wait_for(lambda: rig.last().left_mrad_s == 0, what="e-stop stop")
    k = len(rig.dev.port.wheel_commands())
    for _ in range(5):
        rig.cmd.put(drive.VelocityCommand(linear=0.2))
        time.sleep(0.03)
    after = rig.dev.port.wheel_commands()[k:]
    assert after and all(c.left_mrad_s == c.right_mrad_s == 0 for c in after)
    rig.estop.put(drive.EStop(engaged=False, source="test"))
    # release and command come from different publishers: no order between them, so keep commanding
    # as an executive does
    wait_for(lambda: rig.cmd.put(drive.VelocityCommand(linear=0.2)) or rig.last().left_mrad_s == 4000,
             what="released")
    # IR bumper: an obstacle at 15 cm in front refuses forward motion, not turning or backing up
    rig.ir_codes[4] = adc(GP2D12.voltage_at(0.15))
    rig.telemetry()
    wait_for(lambda: rig.last().left_mrad_s == 0, what="bumper stop")
    rig.cmd.put(drive.VelocityCommand(linear=0.2, angular=1.0))
    wait_for(lambda: rig.last().right_mrad_s == 2000, what="turn in place allowed")
    assert rig.last().left_mrad_s == -2000
    rig.cmd.put(drive.VelocityCommand(linear=-0.1))
    wait_for(lambda: rig.last().left_mrad_s == -2000, what="backing up allowed")
    assert rig.node.counters()["bumper_refusals"] > 0


def test_latched_estop_keeps_a_started_bridge_stopped_until_the_state_arrives():
    r = Rig(stale_reopen=30.0, estop_latch=True)
    try:
        wait_for(lambda: r.dev.opens == 1, what="port opened")
        r.telemetry()
        wait_for(lambda: (h := r.node.health)[0] == system.SERVICE_DEGRADED and "e-stop state" in h[1],
                 what="degraded: waiting for the e-stop state")
        for _ in range(5):  # an executive commanding before any e-stop state is known
            r.cmd.put(drive.VelocityCommand(linear=0.2))
            time.sleep(0.03)
        wait_for(lambda: r.node.counters()["cmd_before_estop_state"] == 5, what="the refused commands")
        assert all(c.left_mrad_s == c.right_mrad_s == 0 for c in r.dev.port.wheel_commands())
        r.estop.put(drive.EStop(engaged=True, source="gateway", reason="latched"))  # the current state: engaged
        wait_for(lambda: r.node.counters()["estop_engaged"] == 1, what="the engaged state")
        r.cmd.put(drive.VelocityCommand(linear=0.2))
        holds_for(lambda: r.last().left_mrad_s == 0, 0.2, what="stopped while engaged")
        r.estop.put(drive.EStop(engaged=False, source="gateway"))
        wait_for(lambda: r.cmd.put(drive.VelocityCommand(linear=0.2)) or r.last().left_mrad_s == 4000,
                 what="moving once released")
        r.telemetry()
        wait_for(lambda: r.node.health[0] == system.SERVICE_OK, what="ok once the state is known")
    finally:
        r.close()
    r = Rig(stale_reopen=30.0, estop_latch=True)  # a release as the first state allows motion at once
    try:
        wait_for(lambda: r.dev.opens == 1, what="port opened")
        r.estop.put(drive.EStop(engaged=False, source="gateway"))
        wait_for(lambda: r.cmd.put(drive.VelocityCommand(linear=0.2)) or r.last().left_mrad_s == 4000,
                 what="moving after a released state")
    finally:
        r.close()


FIXTURES = REPO_ROOT / "firmware" / "fixtures"


def test_bad_frames_are_counted_and_dropped(rig):
    """Every bad frame of the shared fixtures, then a good telemetry: each counted by its kind, none acted on."""
    cases = json.loads((FIXTURES / "fixtures.json").read_text())["cases"]
    want = dict.fromkeys(bp.ERROR_KINDS, 0)
    for c in cases:
        if c["kind"] != "ok":
            rig.dev.port.inbound.put(b"\x00" + (FIXTURES / f"{c['name']}.bin").read_bytes())
            want[c["kind"]] += 1
    assert sum(want.values()) >= 8
    rig.dev.port.inbound.put(bytes(range(1, 256)) + b"\x00")  # random bytes, longer than any frame
    want["length"] += 1
    rig.telemetry()
    wait_for(lambda: len(rig.odom) == 1, what="the good frame after the bad ones")
    assert rig.node.decoder_errors == want
    wait_for(lambda: (h := rig.last_health()) is not None and h.counters.get("rx_err_length") == want["length"],
             what="counters in health")


def test_port_that_goes_away_is_reopened(rig):
    rig.telemetry()
    wait_for(lambda: rig.node.health[0] == system.SERVICE_OK, what="ok")
    rig.dev.port.broken = True
    wait_for(lambda: rig.node.health[0] == system.SERVICE_DEGRADED, what="degraded")
    # whichever side noticed first (the reader or the writer), the health says the link went and why
    assert rig.node.health[1].startswith(("serial device at", "write to")), rig.node.health
    wait_for(lambda: rig.dev.opens == 2, what="reopen")
    # one loss, counted once, however many reads and writes failed on the dead port
    assert rig.node.counters()["port_lost"] == 1
    rig.telemetry()
    wait_for(lambda: rig.node.health[0] == system.SERVICE_OK, what="ok again")


def test_config_from_the_description_until_the_board_applies_it(rig):
    rig.telemetry(status=bp.ST_HOST_SEEN)  # CONFIG_APPLIED not set
    wait_for(lambda: any(isinstance(f, bp.Config) for f in rig.dev.port.frames), what="CONFIG")
    cfg = next(f for f in rig.dev.port.frames if isinstance(f, bp.Config))
    d = ROBOT.drive
    assert (cfg.ticks_per_rev, cfg.deadband_left, cfg.deadband_right, cfg.pwm_limit) == (
        d.ticks_per_rev, d.pwm_deadband_left, d.pwm_deadband_right, d.pwm_max)
    assert cfg.speed_limit_mrad_s == round(d.max_wheel_speed * 1000) and cfg.watchdog_ms == 150
    assert (cfg.kp_q16, cfg.ki_q16) == (8 * 65536, 150 * 65536)
    rig.telemetry()  # applied: no more CONFIG
    holds_for(lambda: sum(isinstance(f, bp.Config) for f in rig.dev.port.frames) == 1, 0.3,
              what="exactly one CONFIG once the board applied it")
