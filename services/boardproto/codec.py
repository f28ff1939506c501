"""Codec for the motor-board wire protocol (firmware/PROTOCOL.md, firmware/include/robot_protocol.h).

Pure stdlib. Frames on the wire are ``COBS(raw) 0x00`` with
``raw = version:u8 type:u8 seq:u16 body crc:u16``, little-endian, CRC-16/CCITT-FALSE over
version..body. Dataclass fields are in wire units (milli-rad/s, Q16.16) so that every frame
round-trips exactly; ``from_si`` constructors and ``*_rad_s`` properties convert to SI.
The check order must match the C decoder: length (too long), cobs, length (short), crc, version,
unknown_type, length (body size).
"""

from __future__ import annotations

import struct
from collections.abc import Iterator
from dataclasses import dataclass, field, fields
from typing import ClassVar

VERSION = 1
DELIMITER = 0x00
HEADER = struct.Struct("<BBH")
CRC = struct.Struct("<H")
OVERHEAD = HEADER.size + CRC.size

T_WHEEL_CMD = 0x01
T_CONFIG = 0x02
T_PING = 0x03
T_TELEMETRY = 0x81
T_PONG = 0x82

# Status flags (telemetry.status), same bits as RP_ST_* in robot_protocol.h.
ST_IMU_MISSING = 1 << 0
ST_WATCHDOG_TRIPPED = 1 << 1
ST_MOTORS_ENABLED = 1 << 2
ST_HOST_SEEN = 1 << 3
ST_SAT_LEFT = 1 << 4
ST_SAT_RIGHT = 1 << 5
ST_RX_OVERFLOW = 1 << 6
ST_TX_OVERFLOW = 1 << 7
ST_CONFIG_APPLIED = 1 << 8

ERROR_KINDS = ("crc", "cobs", "version", "length", "unknown_type")


class ProtocolError(Exception):
    """A frame failed a check. ``kind`` is one of ERROR_KINDS."""

    def __init__(self, kind: str, detail: str) -> None:
        super().__init__(f"{kind}: {detail}")
        self.kind = kind
        self.detail = detail


# ---------------------------------------------------------------- CRC and COBS


def crc16_ccitt_false(data: bytes, crc: int = 0xFFFF) -> int:
    """CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, no reflection, xorout 0)."""
    for byte in data:
        crc ^= byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) & 0xFFFF if crc & 0x8000 else (crc << 1) & 0xFFFF
    return crc


def cobs_encode(data: bytes) -> bytes:
    """COBS-encode ``data`` (no delimiter appended); same block rule as rp_cobs_encode."""
    out = bytearray([0])
    code_at = 0
    code = 1
    for i, byte in enumerate(data):
        if byte == 0:
            out[code_at] = code
            code_at = len(out)
            out.append(0)
            code = 1
        else:
            out.append(byte)
            code += 1
            if code == 0xFF:
                out[code_at] = code
                code = 1
                if i + 1 == len(data):
                    return bytes(out)  # canonical form: no empty block after a full one
                code_at = len(out)
                out.append(0)
    out[code_at] = code
    return bytes(out)


def cobs_decode(data: bytes) -> bytes:
    """Decode one COBS block sequence (no delimiter). Raises ProtocolError('cobs', ...)."""
    if not data:
        raise ProtocolError("cobs", "empty frame")
    out = bytearray()
    i = 0
    n = len(data)
    while i < n:
        code = data[i]
        i += 1
        if code == 0:
            raise ProtocolError("cobs", f"zero byte at offset {i - 1}")
        end = i + code - 1
        if end > n:
            raise ProtocolError("cobs", f"code {code} at offset {i - 1} runs past the end ({n} bytes)")
        block = data[i:end]
        if 0 in block:
            raise ProtocolError("cobs", f"zero byte inside block at offset {i + block.index(0)}")
        out += block
        i = end
        if code != 0xFF and i < n:
            out.append(0)
    return bytes(out)


# ---------------------------------------------------------------- frames


@dataclass(frozen=True)
class WheelCommand:
    """Host to board: wheel speed set-points in milli-rad/s (positive drives forward)."""

    TYPE: ClassVar[int] = T_WHEEL_CMD
    FORMAT: ClassVar[struct.Struct] = struct.Struct("<hh")
    seq: int
    left_mrad_s: int
    right_mrad_s: int

    @classmethod
    def from_si(cls, seq: int, left_rad_s: float, right_rad_s: float) -> WheelCommand:
        return cls(seq, _mrad(left_rad_s), _mrad(right_rad_s))

    @property
    def left_rad_s(self) -> float:
        return self.left_mrad_s / 1000.0

    @property
    def right_rad_s(self) -> float:
        return self.right_mrad_s / 1000.0


@dataclass(frozen=True)
class Config:
    """Host to board: PID gains (Q16.16, PWM per rad/s, per rad, per rad/s^2) and limits."""

    TYPE: ClassVar[int] = T_CONFIG
    FORMAT: ClassVar[struct.Struct] = struct.Struct("<iiiHBBBHHH")
    seq: int
    kp_q16: int
    ki_q16: int
    kd_q16: int
    i_limit_pwm: int
    deadband_left: int
    deadband_right: int
    pwm_limit: int
    watchdog_ms: int
    ticks_per_rev: int
    speed_limit_mrad_s: int

    @classmethod
    def from_si(
        cls,
        seq: int,
        kp: float,
        ki: float,
        kd: float,
        i_limit_pwm: int = 200,
        deadband_left: int = 45,
        deadband_right: int = 47,
        pwm_limit: int = 255,
        watchdog_ms: int = 150,
        ticks_per_rev: int = 360,
        speed_limit_rad_s: float = 12.0,
    ) -> Config:
        return cls(
            seq,
            round(kp * 65536),
            round(ki * 65536),
            round(kd * 65536),
            i_limit_pwm,
            deadband_left,
            deadband_right,
            pwm_limit,
            watchdog_ms,
            ticks_per_rev,
            round(speed_limit_rad_s * 1000),
        )


@dataclass(frozen=True)
class Ping:
    """Host to board: liveness probe, answered by Pong with the same nonce."""

    TYPE: ClassVar[int] = T_PING
    FORMAT: ClassVar[struct.Struct] = struct.Struct("<I")
    seq: int
    nonce: int


@dataclass(frozen=True)
class Pong:
    """Board to host: answer to Ping."""

    TYPE: ClassVar[int] = T_PONG
    FORMAT: ClassVar[struct.Struct] = struct.Struct("<II")
    seq: int
    nonce: int
    time_ms: int


@dataclass(frozen=True)
class Telemetry:
    """Board to host at 50 Hz. Counters wrap modulo 2**16."""

    TYPE: ClassVar[int] = T_TELEMETRY
    FORMAT: ClassVar[struct.Struct] = struct.Struct("<Iii6H3h3hHHHHHHHHHhhhh")
    seq: int
    time_ms: int
    enc_left: int
    enc_right: int
    ir: tuple[int, ...] = field(default=(0,) * 6)
    accel: tuple[int, ...] = field(default=(0, 0, 0))
    gyro: tuple[int, ...] = field(default=(0, 0, 0))
    status: int = 0
    err_crc: int = 0
    err_cobs: int = 0
    err_version: int = 0
    err_length: int = 0
    err_type: int = 0
    rejected: int = 0
    last_cmd_seq: int = 0
    cmd_age_ms: int = 0
    pwm_left: int = 0
    pwm_right: int = 0
    speed_left_mrad_s: int = 0
    speed_right_mrad_s: int = 0

    def flag(self, bit: int) -> bool:
        return bool(self.status & bit)

    @property
    def speed_left_rad_s(self) -> float:
        return self.speed_left_mrad_s / 1000.0

    @property
    def speed_right_rad_s(self) -> float:
        return self.speed_right_mrad_s / 1000.0


Frame = WheelCommand | Config | Ping | Pong | Telemetry
FRAME_TYPES: dict[int, type] = {cls.TYPE: cls for cls in (WheelCommand, Config, Ping, Pong, Telemetry)}
MAX_BODY = max(cls.FORMAT.size for cls in FRAME_TYPES.values())
MAX_RAW = OVERHEAD + MAX_BODY
MAX_ENCODED = MAX_RAW + MAX_RAW // 254 + 1


def _mrad(rad_s: float) -> int:
    return max(-32768, min(32767, round(rad_s * 1000)))


def _body_values(frame: Frame) -> list[int]:
    values: list[int] = []
    for f in fields(frame):
        if f.name == "seq":
            continue
        v = getattr(frame, f.name)
        values.extend(v if isinstance(v, tuple) else (v,))
    return values


def _from_body(cls: type, seq: int, body: bytes) -> Frame:
    values = list(cls.FORMAT.unpack(body))
    if cls is Telemetry:
        head, ir, accel, gyro, rest = values[:3], values[3:9], values[9:12], values[12:15], values[15:]
        return Telemetry(seq, *head, tuple(ir), tuple(accel), tuple(gyro), *rest)
    return cls(seq, *values)


# ---------------------------------------------------------------- encode / decode


def encode_raw(type_: int, seq: int, body: bytes, version: int = VERSION) -> bytes:
    """Frame arbitrary body bytes (tests use it to forge bad frames). Returns wire bytes."""
    raw = HEADER.pack(version, type_, seq) + body
    raw += CRC.pack(crc16_ccitt_false(raw))
    return cobs_encode(raw) + bytes([DELIMITER])


def encode_frame(frame: Frame, version: int = VERSION) -> bytes:
    """Serialize a frame to wire bytes: COBS(raw) + 0x00."""
    try:
        body = frame.FORMAT.pack(*_body_values(frame))
    except struct.error as exc:
        raise ValueError(f"{type(frame).__name__}: field out of range: {exc}") from exc
    return encode_raw(frame.TYPE, frame.seq & 0xFFFF, body, version)


def encode_wheel_command(seq: int, left_rad_s: float, right_rad_s: float) -> bytes:
    return encode_frame(WheelCommand.from_si(seq, left_rad_s, right_rad_s))


def encode_config(config: Config) -> bytes:
    return encode_frame(config)


def encode_ping(seq: int, nonce: int) -> bytes:
    return encode_frame(Ping(seq, nonce))


def encode_telemetry(t: Telemetry) -> bytes:
    return encode_frame(t)


def encode_pong(p: Pong) -> bytes:
    return encode_frame(p)


def decode_frame(data: bytes) -> Frame:
    """Decode one COBS frame (a trailing 0x00 delimiter is allowed). Raises ProtocolError."""
    data = bytes(data)
    if data.endswith(b"\x00"):
        data = data[:-1]
    if len(data) > MAX_ENCODED:
        raise ProtocolError("length", f"{len(data)} encoded bytes > {MAX_ENCODED}")
    raw = cobs_decode(data)
    if len(raw) < OVERHEAD:
        raise ProtocolError("length", f"{len(raw)} bytes < header+crc {OVERHEAD}")
    (want,) = CRC.unpack_from(raw, len(raw) - CRC.size)
    got = crc16_ccitt_false(raw[: -CRC.size])
    if got != want:
        raise ProtocolError("crc", f"computed 0x{got:04X}, frame says 0x{want:04X}")
    version, type_, seq = HEADER.unpack_from(raw)
    if version != VERSION:
        raise ProtocolError("version", f"version {version}, expected {VERSION}")
    cls = FRAME_TYPES.get(type_)
    if cls is None:
        raise ProtocolError("unknown_type", f"type 0x{type_:02X}")
    body = raw[HEADER.size : -CRC.size]
    if len(body) != cls.FORMAT.size:
        raise ProtocolError("length", f"{cls.__name__} body {len(body)} bytes, expected {cls.FORMAT.size}")
    return _from_body(cls, seq, body)


class FrameReader:
    """Streaming decoder: feed arbitrary chunks, get valid frames; never raises on input.

    Same rules as rp_reader_t: frames end at 0x00, empty frames are idle fill, a frame longer
    than MAX_ENCODED is dropped up to the next delimiter and counted once as 'length'.
    """

    def __init__(self) -> None:
        self._buf = bytearray()
        self._overflow = False
        self.frames = 0
        self.errors: dict[str, int] = {k: 0 for k in ERROR_KINDS}
        self.last_error: ProtocolError | None = None

    def feed(self, chunk: bytes) -> list[Frame]:
        """Every frame completed by ``chunk``. The whole chunk is consumed at once, so stopping early
        while looping over the result (``any(...)``, ``break``) never loses the bytes after it."""
        return list(self._feed(chunk))

    def _feed(self, chunk: bytes) -> Iterator[Frame]:
        for byte in bytes(chunk):
            if byte != DELIMITER:
                if len(self._buf) < MAX_ENCODED:
                    self._buf.append(byte)
                else:
                    self._overflow = True
                continue
            data, overflow = bytes(self._buf), self._overflow
            self._buf.clear()
            self._overflow = False
            if overflow:
                self._count(ProtocolError("length", f"frame longer than {MAX_ENCODED} bytes"))
                continue
            if not data:
                continue
            try:
                frame = decode_frame(data)
            except ProtocolError as err:
                self._count(err)
                continue
            self.frames += 1
            yield frame

    def feed_all(self, chunk: bytes) -> list[Frame]:
        return self.feed(chunk)

    def _count(self, err: ProtocolError) -> None:
        self.errors[err.kind] += 1
        self.last_error = err
