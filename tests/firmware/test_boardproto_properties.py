"""Property tests: FrameReader survives any bytes; every frame round-trips exactly."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

import boardproto as bp

u8 = st.integers(0, 0xFF)
u16 = st.integers(0, 0xFFFF)
i16 = st.integers(-(2**15), 2**15 - 1)
u32 = st.integers(0, 2**32 - 1)
i32 = st.integers(-(2**31), 2**31 - 1)

frames = st.one_of(
    st.builds(bp.WheelCommand, u16, i16, i16),
    st.builds(bp.Config, u16, i32, i32, i32, u16, u8, u8, u8, u16, u16, u16),
    st.builds(bp.Ping, u16, u32),
    st.builds(bp.Pong, u16, u32, u32),
    st.builds(
        bp.Telemetry,
        u16,
        u32,
        i32,
        i32,
        st.tuples(*[u16] * 6),
        st.tuples(i16, i16, i16),
        st.tuples(i16, i16, i16),
        u16,
        u16,
        u16,
        u16,
        u16,
        u16,
        u16,
        u16,
        u16,
        i16,
        i16,
        i16,
        i16,
    ),
)


@settings(max_examples=400)
@given(frames)
def test_every_frame_round_trips(frame: bp.Frame) -> None:
    wire = bp.encode_frame(frame)
    assert wire.count(0) == 1 and wire[-1] == 0
    assert bp.decode_frame(wire) == frame
    assert bp.FrameReader().feed_all(wire) == [frame]


@settings(max_examples=400)
@given(st.binary(max_size=600), st.lists(st.integers(1, 50), max_size=20))
def test_reader_never_raises_on_garbage(data: bytes, cuts: list[int]) -> None:
    reader = bp.FrameReader()
    pos = 0
    for c in cuts + [len(data)]:
        list(reader.feed(data[pos : pos + c]))
        pos += c
    assert all(v >= 0 for v in reader.errors.values())


@settings(max_examples=300)
@given(st.binary(max_size=200), frames, st.binary(max_size=200))
def test_reader_resyncs_after_garbage(before: bytes, frame: bp.Frame, after: bytes) -> None:
    """Whatever precedes it, a frame that follows a delimiter is recovered intact."""
    reader = bp.FrameReader()
    got = reader.feed_all(before + b"\x00" + bp.encode_frame(frame) + after)
    assert frame in got


@settings(max_examples=300, derandomize=True)
@given(frames, st.data())
def test_single_byte_corruption_is_never_accepted(frame: bp.Frame, data: st.DataObject) -> None:
    wire = bytearray(bp.encode_frame(frame))
    pos = data.draw(st.integers(0, len(wire) - 2))
    new = data.draw(st.integers(1, 255).filter(lambda v: v != wire[pos]))
    wire[pos] = new
    got = bp.FrameReader().feed_all(bytes(wire))
    # A corrupted data byte is a <= 8-bit burst, which CRC-16 always detects; a corrupted
    # COBS code byte moves zeros and is caught by COBS or, barring a 2^-16 collision, the CRC.
    assert got == []
