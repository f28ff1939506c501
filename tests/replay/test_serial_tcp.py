"""The stand-in's serial line over TCP (replay.serial_tcp), as the compose `sim` profile uses it between containers."""

from __future__ import annotations

import math
import os
import socket
import threading
import time
import tty

import pytest

from replay.serial_tcp import SerialTcpServer, parse_hostport
from runtime.bus import Qos, Role
from runtime.msgs import drive, system
from support.paths import free_port
from support.wait import wait_for


def recv_exactly(c: socket.socket, n: int, timeout: float = 5.0) -> bytes:
    c.settimeout(timeout)
    out = b""
    while len(out) < n:
        chunk = c.recv(n - len(out))
        if not chunk:
            break
        out += chunk
    return out


def read_master(fd: int, n: int, timeout: float = 5.0) -> bytes:
    out = b""
    end = time.monotonic() + timeout
    while len(out) < n and time.monotonic() < end:
        try:
            out += os.read(fd, n - len(out))
        except BlockingIOError:
            time.sleep(0.01)
    return out


def test_parse_hostport():
    assert parse_hostport("0.0.0.0:5760") == ("0.0.0.0", 5760)
    assert parse_hostport(":5760") == ("0.0.0.0", 5760)
    assert parse_hostport("[::1]:80") == ("::1", 80)
    for bad in ("5760", "host:", "host:0", "host:70000", "host:port"):
        with pytest.raises(ValueError, match="HOST:PORT"):
            parse_hostport(bad)


@pytest.fixture
def pty_server():
    master, slave = os.openpty()
    tty.setraw(slave)
    tty.setraw(master)
    os.set_blocking(master, False)
    srv = SerialTcpServer(os.ttyname(slave), "127.0.0.1", 0)
    yield master, srv
    srv.close()
    os.close(master)
    os.close(slave)


def test_bytes_cross_both_ways_unchanged_one_client_at_a_time(pty_server):
    master, srv = pty_server
    every_byte = bytes(range(256)) * 4  # binary frames: 0x00 delimiters, no CR/LF mapping
    # nobody connected: the board's bytes are read and dropped, not kept for a later client
    os.write(master, b"stale")
    wait_for(lambda: srv.counters["tcp_dropped_no_client"] == 5, 5, "stale bytes dropped")

    a = socket.create_connection(srv.address)
    wait_for(lambda: srv.connected, 5, "first client")
    os.write(master, every_byte)
    assert recv_exactly(a, len(every_byte)) == every_byte
    a.sendall(every_byte)
    assert read_master(master, len(every_byte)) == every_byte

    # a second client replaces the first (a restarted bridge), which sees the line close
    b = socket.create_connection(srv.address)
    wait_for(lambda: srv.counters["tcp_clients"] == 2, 5, "second client")
    a.settimeout(5)
    assert a.recv(10) == b""
    os.write(master, b"\x01\x02\x00")
    assert recv_exactly(b, 3) == b"\x01\x02\x00"
    assert srv.counters["tcp_replaced"] == 1
    wait_for(lambda: srv.counters["tcp_to_client"] == len(every_byte) + 3, 5, "bytes to clients counted")
    assert srv.counters["tcp_from_client"] == len(every_byte)
    b.close()
    wait_for(lambda: not srv.connected, 5, "client gone")
    a.close()


@pytest.mark.integration
@pytest.mark.slow
def test_bridge_drives_the_simulator_over_tcp_and_reconnects_after_a_restart(stack, tmp_path):
    port = free_port()
    replay_env = {"ROBOT_WORLD": "paper_env1", "ROBOT_PTY_LINK": str(tmp_path / "arduino"),
                  "ROBOT_SERIAL_TCP": f"127.0.0.1:{port}", "ROBOT_WIDTH": "160", "ROBOT_HEIGHT": "120",
                  "ROBOT_CAMERA_RATE": "5"}
    replay = stack.start("replay", ["-m", "replay"], replay_env)
    stack.start("motor_bridge", ["-m", "motor_bridge"], {"ROBOT_PORT": f"socket://127.0.0.1:{port}",
                                                         "ROBOT_CLOCK": "bus", "ROBOT_HEALTH_PERIOD": "0.2"})
    obs = stack.bus("observer", Role.EVALUATOR)
    lock = threading.Lock()
    odom: list[drive.Odometry] = []
    health: list[system.HealthStatus] = []
    obs.subscribe("robot/drive/odom", drive.Odometry, lambda m: odom.append(m), qos=Qos.RELIABLE)
    obs.subscribe("robot/health/status/motor_bridge", system.HealthStatus, lambda m: health.append(m),
                  qos=Qos.RELIABLE)
    wait_for(lambda: len(odom) > 10, 20, "odometry over the TCP link")
    with lock:
        o0 = odom[-1].pose_odom_base
    pub = stack.bus("executive", Role.SERVICE).publisher("robot/drive/cmd_vel", drive.VelocityCommand)
    t_end = time.monotonic() + 2.0
    while time.monotonic() < t_end:  # 0.15 m/s forward for 2 s
        pub.put(drive.VelocityCommand(linear=0.15, angular=0.0, source="test"))
        time.sleep(0.05)
    wait_for(lambda: abs(odom[-1].linear) < 0.005 and odom[-1].header.stamp.seconds > 0, 10, "the robot stopped")
    with lock:
        o1 = odom[-1].pose_odom_base
    moved = math.hypot(o1.x - o0.x, o1.y - o0.y)
    assert 0.15 < moved < 0.45, moved  # ~0.3 m commanded, less the ramp, plus the command timeout

    # the simulator goes away: the bridge reports it and keeps trying; back on the same port, telemetry resumes
    replay.stop()
    wait_for(lambda: health and health[-1].state == system.SERVICE_DEGRADED, 15, "bridge degraded")
    assert f"127.0.0.1:{port}" in health[-1].reason, health[-1].reason
    n = len(odom)
    stack.start("replay", ["-m", "replay"], replay_env)
    wait_for(lambda: len(odom) > n + 10 and health[-1].state == system.SERVICE_OK, 30, "telemetry after restart")
    assert health[-1].counters["reconnects"] >= 2
