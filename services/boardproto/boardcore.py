"""ctypes binding of libboardcore.so: the firmware's hardware-independent core on the host.

Build it with ``make -C firmware standin`` (firmware/build/libboardcore.so). This is what an
"Arduino stand-in" drives against simulated physics: bytes from the host in, sensor readings
and time steps in, PWM and the bytes the board would transmit out. API: board_core.h.
"""

from __future__ import annotations

import ctypes
import os
from collections.abc import Sequence
from pathlib import Path

DEFAULT_LIB = Path(__file__).resolve().parents[2] / "firmware" / "build" / "libboardcore.so"
CONTROL_PERIOD_MS = 10


class Inputs(ctypes.Structure):
    """Mirror of bc_inputs_t (natural alignment, same as the C compiler's)."""

    _fields_ = [
        ("enc_left", ctypes.c_int32),
        ("enc_right", ctypes.c_int32),
        ("ir", ctypes.c_uint16 * 6),
        ("accel", ctypes.c_int16 * 3),
        ("gyro", ctypes.c_int16 * 3),
        ("imu_ok", ctypes.c_uint8),
    ]


def load(path: str | os.PathLike | None = None) -> ctypes.CDLL:
    lib = ctypes.CDLL(str(path or os.environ.get("BOARDCORE_LIB", DEFAULT_LIB)))
    lib.bc_create.restype = ctypes.c_void_p
    lib.bc_destroy.argtypes = [ctypes.c_void_p]
    lib.bc_feed_rx.argtypes = [ctypes.c_void_p, ctypes.c_char_p, ctypes.c_size_t]
    lib.bc_step.argtypes = [ctypes.c_void_p, ctypes.c_uint16, ctypes.POINTER(Inputs)]
    lib.bc_pwm.argtypes = [ctypes.c_void_p, ctypes.POINTER(ctypes.c_int16), ctypes.POINTER(ctypes.c_int16)]
    lib.bc_tx_take.argtypes = [ctypes.c_void_p, ctypes.c_char_p, ctypes.c_size_t]
    lib.bc_tx_take.restype = ctypes.c_size_t
    lib.bc_sizeof.restype = ctypes.c_size_t
    lib.bc_inputs_sizeof.restype = ctypes.c_size_t
    if lib.bc_inputs_sizeof() != ctypes.sizeof(Inputs):
        raise RuntimeError(f"bc_inputs_t is {lib.bc_inputs_sizeof()} bytes, binding expects {ctypes.sizeof(Inputs)}")
    return lib


class BoardCore:
    """One simulated motor board. Not thread-safe; call step() every CONTROL_PERIOD_MS."""

    def __init__(self, lib: ctypes.CDLL | None = None) -> None:
        self._lib = lib or load()
        self._c = self._lib.bc_create()
        if not self._c:
            raise MemoryError("bc_create failed")
        self._buf = ctypes.create_string_buffer(512)

    def close(self) -> None:
        if self._c:
            self._lib.bc_destroy(self._c)
            self._c = None

    def __enter__(self) -> BoardCore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def feed(self, data: bytes) -> None:
        """Bytes received from the host, any chunking."""
        self._lib.bc_feed_rx(self._c, bytes(data), len(data))

    def step(
        self,
        dt_ms: int,
        enc_left: int,
        enc_right: int,
        ir: Sequence[int] = (0,) * 6,
        accel: Sequence[int] = (0, 0, 0),
        gyro: Sequence[int] = (0, 0, 0),
        imu_ok: bool = False,
    ) -> None:
        """Advance board time by dt_ms with these readings (counts wrap as int32)."""
        inp = Inputs(
            ctypes.c_int32(enc_left).value,
            ctypes.c_int32(enc_right).value,
            (ctypes.c_uint16 * 6)(*ir),
            (ctypes.c_int16 * 3)(*accel),
            (ctypes.c_int16 * 3)(*gyro),
            int(imu_ok),
        )
        self._lib.bc_step(self._c, dt_ms, ctypes.byref(inp))

    def pwm(self) -> tuple[int, int]:
        left, right = ctypes.c_int16(), ctypes.c_int16()
        self._lib.bc_pwm(self._c, ctypes.byref(left), ctypes.byref(right))
        return left.value, right.value

    def take_tx(self) -> bytes:
        """Drain the bytes the board would have written to the serial line."""
        out = bytearray()
        while True:
            n = self._lib.bc_tx_take(self._c, self._buf, len(self._buf))
            if n == 0:
                return bytes(out)
            out += self._buf.raw[:n]
