"""Decode the committed byte fixtures (shared with the C++ tests) and check every field."""

from __future__ import annotations

import dataclasses
import json

import pytest

import boardproto as bp
from firmware.fwpaths import FIXTURES

INDEX = json.loads((FIXTURES / "fixtures.json").read_text())
TYPE_NAMES = {
    bp.WheelCommand: "wheel_cmd",
    bp.Config: "config",
    bp.Ping: "ping",
    bp.Pong: "pong",
    bp.Telemetry: "telemetry",
}


def _fields(frame: bp.Frame) -> dict:
    return {k: list(v) if isinstance(v, tuple) else v for k, v in dataclasses.asdict(frame).items()}


@pytest.mark.parametrize("case", INDEX["cases"], ids=lambda c: c["name"])
def test_fixture_case(case: dict) -> None:
    wire = (FIXTURES / f"{case['name']}.bin").read_bytes()
    assert wire.endswith(b"\x00")
    if case["kind"] == "ok":
        frame = bp.decode_frame(wire)
        assert TYPE_NAMES[type(frame)] == case["type"]
        assert _fields(frame) == case["fields"]
        assert bp.encode_frame(frame) == wire  # byte-identical with the C encoder's output
    else:
        with pytest.raises(bp.ProtocolError) as err:
            bp.decode_frame(wire)
        assert err.value.kind == case["kind"], err.value.detail


@pytest.mark.parametrize("stream", INDEX["streams"], ids=lambda s: s["name"])
@pytest.mark.parametrize("chunk", [1, 7, 64, 10_000])
def test_fixture_stream(stream: dict, chunk: int) -> None:
    wire = (FIXTURES / f"{stream['name']}.bin").read_bytes()
    reader = bp.FrameReader()
    frames = []
    for i in range(0, len(wire), chunk):
        frames.extend(reader.feed(wire[i : i + chunk]))
    assert [{"type": TYPE_NAMES[type(f)], "seq": f.seq} for f in frames] == stream["frames"]
    assert reader.errors == stream["errors"]


def test_crc_check_value() -> None:
    c = INDEX["crc_check"]
    assert bp.crc16_ccitt_false(c["input_ascii"].encode()) == c["crc16_ccitt_false"]


@pytest.mark.parametrize(
    ("raw", "coded"),
    [
        (b"\x00", b"\x01\x01"),
        (b"\x00\x00", b"\x01\x01\x01"),
        (b"\x11\x22\x00\x33", b"\x03\x11\x22\x02\x33"),
        (b"\x11\x00\x00\x00", b"\x02\x11\x01\x01\x01"),
        (bytes(range(1, 255)), b"\xff" + bytes(range(1, 255))),
        (bytes(range(1, 256)), b"\xff" + bytes(range(1, 255)) + b"\x02\xff"),
    ],
)
def test_cobs_known_vectors(raw: bytes, coded: bytes) -> None:
    assert bp.cobs_encode(raw) == coded
    assert bp.cobs_decode(coded) == raw


def test_error_kinds_are_precise() -> None:
    with pytest.raises(bp.ProtocolError, match="cobs"):
        bp.decode_frame(b"")
    with pytest.raises(bp.ProtocolError) as err:
        bp.decode_frame(b"\x05\x01\x02")
    assert err.value.kind == "cobs"
    with pytest.raises(bp.ProtocolError) as err:
        bp.decode_frame(bytes([0x42] * 80))
    assert err.value.kind == "length"
