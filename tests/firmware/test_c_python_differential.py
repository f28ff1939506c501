"""Differential test: the C decoder (from libboardcore.so) and boardproto agree on every input."""

from __future__ import annotations

import ctypes

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import boardproto as bp
from firmware.fwpaths import FIRMWARE

LIB = FIRMWARE / "build" / "libboardcore.so"
KINDS = {0: "ok", 1: "crc", 2: "cobs", 3: "version", 4: "length", 5: "unknown_type"}  # rp_error_t


@pytest.fixture(scope="module")
def clib():
    if not LIB.exists():
        pytest.skip(f"{LIB} missing: run `make -C firmware standin` (host-test builds it too)")
    lib = ctypes.CDLL(str(LIB))
    lib.rp_decode.argtypes = [ctypes.c_char_p, ctypes.c_size_t, ctypes.c_void_p]
    lib.rp_decode.restype = ctypes.c_int
    lib.rp_encode.argtypes = [ctypes.c_void_p, ctypes.c_char_p, ctypes.c_size_t]
    lib.rp_encode.restype = ctypes.c_size_t
    return lib


def c_decode(lib, data: bytes) -> tuple[str, bytes | None]:
    """Kind from rp_decode and, when ok, the C re-encoding of what it decoded."""
    frame = ctypes.create_string_buffer(256)  # larger than any rp_frame_t
    kind = KINDS[lib.rp_decode(data, len(data), frame)]
    if kind != "ok":
        return kind, None
    out = ctypes.create_string_buffer(128)
    n = lib.rp_encode(frame, out, len(out))
    return kind, out.raw[:n]


def py_decode(data: bytes) -> tuple[str, bytes | None]:
    try:
        frame = bp.decode_frame(data)
    except bp.ProtocolError as err:
        return err.kind, None
    return "ok", bp.encode_frame(frame)


u16 = st.integers(0, 0xFFFF)
i16 = st.integers(-(2**15), 2**15 - 1)
valid = st.one_of(
    st.builds(bp.WheelCommand, u16, i16, i16),
    st.builds(bp.Ping, u16, st.integers(0, 2**32 - 1)),
    st.builds(
        bp.Telemetry, u16, st.integers(0, 2**32 - 1), st.integers(-(2**31), 2**31 - 1), st.integers(-(2**31), 2**31 - 1)
    ),
).map(lambda f: bp.encode_frame(f)[:-1])


# Correct CRC around arbitrary version, type and body: reaches the version/type/length checks.
forged = st.builds(
    lambda t, seq, body, v: bp.encode_raw(t, seq, body, version=v)[:-1],
    st.integers(0, 255),
    u16,
    st.binary(max_size=70),
    st.integers(0, 3),
)


@st.composite
def mutated(draw) -> bytes:
    data = bytearray(draw(valid))
    for _ in range(draw(st.integers(1, 3))):
        op = draw(st.sampled_from(["set", "drop", "insert", "truncate"]))
        pos = draw(st.integers(0, max(0, len(data) - 1)))
        if op == "set" and data:
            data[pos] = draw(st.integers(0, 255))
        elif op == "drop" and data:
            del data[pos]
        elif op == "insert":
            data.insert(pos, draw(st.integers(0, 255)))
        elif op == "truncate":
            del data[pos:]
    return bytes(data)


@settings(max_examples=1500, derandomize=True)
@given(st.one_of(st.binary(max_size=90), valid, mutated(), forged))
def test_c_and_python_decoders_agree(clib, data: bytes) -> None:
    assert c_decode(clib, data) == py_decode(data)
