"""An in-memory serial line between the Arduino stand-in and the motor bridge, in lockstep.

The stand-in (replay.standin) paces the bytes at the board's baud rate in simulated time, exactly as on
its pty; this line only carries them, and makes the motor bridge's reader thread take part in the lockstep:
bytes the board wrote are handed to the reader only from `quiet()`, which the lockstep hub calls when its
FIFO is empty (every other callback of the step has run), up to the end of the last complete frame (a 0
delimiter of the COBS framing), and `quiet()` returns when the reader has taken everything and is waiting for
more (its frames decoded and published). So the bridge decodes every telemetry frame at the same point of
the same step in every run, whatever the machine's load: handed over at once, the reader thread ran whenever
the interpreter let it (while the main thread rendered, or at a GIL switch in a long callback), its odometry
landed at a different place in the FIFO and read the clock before or after the step's `clock.set`, so two
runs of one seed could part (the likely cause of the one such parting seen, paper_env2 seed 0 with two trials
compiling at once, issue 12; it did not recur on demand, before or after).

The host side is the pyserial-like `Port` the motor bridge opens through its `port_factory`.
"""

from __future__ import annotations

import threading


class MemorySerial:
    def __init__(self, name: str = "lockstep-serial"):
        self.name = name
        self._cv = threading.Condition()
        self._to_host = bytearray()
        self._complete = 0  # bytes of _to_host up to and including the last frame delimiter
        self._releasable = 0  # ... of those, the ones handed to the reader (by quiet())
        self._to_board = bytearray()
        self._busy = False  # the reader took bytes and has not come back for more yet
        self._reading = False  # the reader is waiting in read()
        self._closed = False
        self.opened = 0
        self.bytes_to_host = 0
        self.bytes_to_board = 0

    # ---- the board's side (replay.standin.HostLink) ----------------------------------------------
    def board_read(self) -> bytes:
        with self._cv:
            out = bytes(self._to_board)
            self._to_board.clear()
            return out

    def board_write(self, data: bytes) -> int:
        with self._cv:
            n0 = len(self._to_host)
            self._to_host += data
            i = data.rfind(0)
            if i >= 0:  # a frame ended in these bytes: the reader may take everything up to it, at quiet()
                self._complete = n0 + i + 1
            self.bytes_to_host += len(data)
        return len(data)

    # ---- the host's side: a pyserial-like port ---------------------------------------------------
    def port_factory(self, path: str, baud: int) -> MemorySerial:
        with self._cv:
            self._closed = False
            self.opened += 1
        return self

    @property
    def in_waiting(self) -> int:
        with self._cv:
            return self._releasable

    def read(self, n: int = 1) -> bytes:
        with self._cv:
            self._busy = False
            self._reading = True
            self._cv.notify_all()
            while self._releasable == 0 and not self._closed:
                self._cv.wait()
            self._reading = False
            if self._closed:
                raise OSError(f"{self.name} closed")
            k = min(max(1, n), self._releasable)
            out = bytes(self._to_host[:k])
            del self._to_host[:k]
            self._releasable -= k
            self._complete -= k
            self._busy = True
            return out

    def write(self, data: bytes) -> int:
        with self._cv:
            self._to_board += data
            self.bytes_to_board += len(data)
        return len(data)

    def reset_input_buffer(self) -> None:
        with self._cv:
            self._to_host.clear()
            self._releasable = self._complete = 0

    def close(self) -> None:
        with self._cv:
            self._closed = True
            self._cv.notify_all()

    # ---- the lockstep -----------------------------------------------------------------------------
    def quiet(self) -> bool:
        """Hand the reader every complete frame the board wrote, and wait until it has taken them all and is
        back waiting for bytes (True), or the line is closed (True)."""
        with self._cv:
            if self._complete > self._releasable:
                self._releasable = self._complete
                self._cv.notify_all()
            while not self._closed and (self._releasable > 0 or self._busy or not self._reading):
                if not self._cv.wait(timeout=10.0):
                    raise TimeoutError(f"{self.name}: the reader did not come back within 10 s")
            return True

    def wait_reader(self, timeout: float = 10.0) -> None:
        """Until the host has opened the line and waits in read() (before a trial starts)."""
        with self._cv:
            if not self._cv.wait_for(lambda: self._reading, timeout):
                raise TimeoutError(f"{self.name}: nobody opened the line within {timeout} s")
