"""Fuzz the bridge's host decoder path (bytes from the port -> frames -> odometry/IR/IMU) with hypothesis."""

from __future__ import annotations

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from motor_bridge_fakes import FakeDevice

import boardproto as bp
from motor_bridge.node import MotorBridgeNode, MotorBridgeSettings
from runtime.bus import Hub, InProcBus
from runtime.robot import load_robot


@pytest.fixture(scope="module")
def node():
    # no device: the serial thread only retries, the test drives the decoder path directly
    n = MotorBridgeNode(InProcBus("motor_bridge", Hub()), MotorBridgeSettings(port="/dev/none", reconnect_period=5.0),
                        robot=load_robot(), port_factory=FakeDevice(present=False))
    n.start()
    yield n
    n.stop()


def good_telemetry(seq: int) -> bytes:
    return bp.encode_telemetry(bp.Telemetry(seq, 20 * seq, 3 * seq, -2 * seq, ir=(100, 200, 300, 400, 500, 600),
                                            accel=(10, -10, 16384), status=bp.ST_CONFIG_APPLIED))


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(garbage=st.binary(max_size=400), seq=st.integers(0, 0xFFFF))
def test_random_bytes_never_raise_and_the_next_good_frame_decodes(node, garbage, seq):
    before = node.n["odom"]
    node.feed_bytes(garbage, 0.0)
    assert node.feed_bytes(b"\x00" + good_telemetry(seq), 0.0) == 1
    assert node.n["odom"] == before + 1 + sum(1 for f in bp.FrameReader().feed(garbage + b"\x00")
                                              if isinstance(f, bp.Telemetry))


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(seq=st.integers(0, 0xFFFF), pos=st.integers(0, 200), value=st.integers(1, 255),
       cut=st.integers(0, 80))
def test_corrupted_and_truncated_frames_are_counted_not_acted_on(node, seq, pos, value, cut):
    wire = bytearray(good_telemetry(seq))
    i = pos % (len(wire) - 1)  # never the delimiter
    if wire[i] == value:
        return
    wire[i] = value
    errs0, frames0 = sum(node.decoder_errors.values()), node._reader.frames
    decoded = False
    try:
        bp.decode_frame(bytes(wire))
        decoded = True
    except bp.ProtocolError:
        pass
    n = node.feed_bytes(bytes(wire), 0.0)
    # a changed byte inside the frame is caught (CRC-16 catches every single-byte error; a changed
    # COBS code byte fails COBS or length) and counted once
    assert not decoded and n == 0
    assert sum(node.decoder_errors.values()) == errs0 + 1 and node._reader.frames == frames0
    # truncated: a frame cut short and closed by a delimiter
    short = good_telemetry(seq)[: max(1, cut % 69)] + b"\x00"
    errs1 = sum(node.decoder_errors.values())
    assert node.feed_bytes(short, 0.0) == 0
    assert sum(node.decoder_errors.values()) == errs1 + 1
