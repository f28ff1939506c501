"""Motor-board wire protocol codec (see firmware/PROTOCOL.md)."""

from .codec import (
    ERROR_KINDS,
    FRAME_TYPES,
    MAX_ENCODED,
    VERSION,
    Config,
    Frame,
    FrameReader,
    Ping,
    Pong,
    ProtocolError,
    Telemetry,
    WheelCommand,
    cobs_decode,
    cobs_encode,
    crc16_ccitt_false,
    decode_frame,
    encode_config,
    encode_frame,
    encode_ping,
    encode_pong,
    encode_raw,
    encode_telemetry,
    encode_wheel_command,
)
from .codec import (
    ST_CONFIG_APPLIED,
    ST_HOST_SEEN,
    ST_IMU_MISSING,
    ST_MOTORS_ENABLED,
    ST_RX_OVERFLOW,
    ST_SAT_LEFT,
    ST_SAT_RIGHT,
    ST_TX_OVERFLOW,
    ST_WATCHDOG_TRIPPED,
)

__all__ = [
    "ERROR_KINDS", "FRAME_TYPES", "MAX_ENCODED", "VERSION", "Config", "Frame", "FrameReader", "Ping",
    "Pong", "ProtocolError", "Telemetry", "WheelCommand", "cobs_decode", "cobs_encode",
    "crc16_ccitt_false", "decode_frame", "encode_config", "encode_frame", "encode_ping", "encode_pong",
    "encode_raw", "encode_telemetry", "encode_wheel_command", "ST_CONFIG_APPLIED", "ST_HOST_SEEN",
    "ST_IMU_MISSING", "ST_MOTORS_ENABLED", "ST_RX_OVERFLOW", "ST_SAT_LEFT", "ST_SAT_RIGHT",
    "ST_TX_OVERFLOW", "ST_WATCHDOG_TRIPPED",
]
