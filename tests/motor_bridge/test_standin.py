"""The stand-in's paced line and its loop, in process (the pty and the firmware core are real)."""

from __future__ import annotations

import os
import time

import numpy as np
import pytest
from bridge_rig import OPEN_ROOM, write_world

import boardproto as bp
from boardproto.boardcore import DEFAULT_LIB, BoardCore, load
from replay.physics import Physics, PhysicsParams
from replay.standin import Line, StandIn
from runtime.robot import load_robot

BYTE = 10 / 115200  # one 8N1 byte time [s]


def test_line_paces_at_115200_baud_8n1():
    line = Line(115200)
    line.push(b"x" * 115, 0.0)
    assert line.take(0.0) == b""
    assert len(line.take(0.005)) == int(0.005 / BYTE)  # 57 bytes in 5 ms (~11.5 bytes/ms)
    assert len(line.take(0.5)) == 115 - int(0.005 / BYTE)
    # bytes queued later wait for the line, then leave one byte time apart
    line.push(b"ab", 1.0)
    assert line.take(1.0 + BYTE * 0.99) == b"" and line.take(1.0 + BYTE * 1.01) == b"a"
    assert line.take(1.0 + 2.01 * BYTE) == b"b" and line.queued == 0


@pytest.fixture
def standin(tmp_path):
    if not DEFAULT_LIB.exists():
        pytest.skip(f"{DEFAULT_LIB} missing: run `make -C firmware standin`")
    from replay.world import load_world

    world = load_world(write_world(tmp_path, OPEN_ROOM, "open_room"))
    phys = Physics.from_world(world, load_robot(), rng=np.random.default_rng(0), params=PhysicsParams.ideal())
    s = StandIn(phys, BoardCore(load(DEFAULT_LIB)))
    host = os.open(s.path, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
    yield s, host
    os.close(host)
    s.close()


def read_all(fd: int) -> bytes:
    out = b""
    while True:
        try:
            chunk = os.read(fd, 4096)
        except BlockingIOError:
            return out
        if not chunk:
            return out
        out += chunk


def test_standin_runs_the_firmware_core_on_the_physics(standin):
    s, host = standin
    reader = bp.FrameReader()
    t = 0.0
    for k in range(100):  # 1 s of simulated time, commands at 20 Hz
        if k % 5 == 0:
            os.write(host, bp.encode_wheel_command(k + 1, 4.0, 4.0))
        t += 0.01
        s.advance(t)
        time.sleep(0)  # let the pty move the bytes
    tels = [f for f in reader.feed(read_all(host)) if isinstance(f, bp.Telemetry)]
    # 50 Hz telemetry from the core; the last ones may still be on the line
    assert 45 <= len(tels) <= 50 and sum(reader.errors.values()) == 0
    last = tels[-1]
    assert last.flag(bp.ST_MOTORS_ENABLED) and last.last_cmd_seq >= 91
    x, y, _ = s.physics.true_pose()
    # 4 rad/s * 0.05 m after the PID's rise: ~0.2 m/s for most of the second; encoders agree with the pose
    assert 0.12 < x - 1.0 < 0.21 and abs(y - 2.0) < 0.005
    assert abs(last.enc_left * 2 * np.pi * 0.05 / 360 - (x - 1.0)) < 0.02
    assert 10 * last.ir[4] > 0 and last.accel[2] > 15000  # IR ADC codes and gravity on the IMU's z


def test_standin_paces_host_bytes_too(standin):
    s, host = standin
    os.write(host, b"\x01" * 2000)  # garbage, faster than any line could carry
    time.sleep(0.01)
    s.advance(0.1)
    # the bytes are picked up at the first 1 ms tick; 0.099 s of line time carries 1140 of them
    assert s.rx.queued == 2000 - int((0.1 - 0.001) / BYTE)
    s.advance(0.2)
    assert s.rx.queued == 0
