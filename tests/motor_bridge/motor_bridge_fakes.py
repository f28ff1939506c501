"""A fake serial port for the bridge's wiring test (the only fake: integration tests use real ptys)."""

from __future__ import annotations

import queue
import threading
import time

import boardproto as bp
from motor_bridge.node import NoDevice


class FakePort:
    def __init__(self) -> None:
        self.inbound: queue.Queue[bytes] = queue.Queue()
        self.reader = bp.FrameReader()
        self.frames: list[bp.Frame] = []
        self.times: list[float] = []  # time.monotonic() at which each frame was written
        self.lock = threading.Lock()
        self.closed = False
        self.broken = False

    def read(self, n: int) -> bytes:
        if self.broken:
            raise OSError("read failed: [Errno 5] Input/output error")
        try:
            return self.inbound.get(timeout=0.02)
        except queue.Empty:
            return b""

    def write(self, data: bytes) -> int:
        if self.broken:
            raise OSError("write failed: [Errno 5] Input/output error")
        got = self.reader.feed(data)
        with self.lock:
            self.frames.extend(got)
            self.times.extend([time.monotonic()] * len(got))
        return len(data)

    def close(self) -> None:
        self.closed = True

    def wheel_commands(self) -> list[bp.WheelCommand]:
        with self.lock:
            return [f for f in self.frames if isinstance(f, bp.WheelCommand)]

    def timed_wheel_commands(self) -> list[tuple[float, bp.WheelCommand]]:
        """(time written, command) pairs: when the bridge sent them, however late the test looks."""
        with self.lock:
            return [(t, f) for t, f in zip(self.times, self.frames, strict=True) if isinstance(f, bp.WheelCommand)]


class FakeDevice:
    """The factory the node opens ports with: absent until plugged in; each open gives a new FakePort."""

    def __init__(self, present: bool = True) -> None:
        self.present = present
        self.ports: list[FakePort] = []
        self.opens = 0

    def __call__(self, path: str, baud: int) -> FakePort:
        if not self.present:
            raise NoDevice(f"no serial device at {path}")
        self.opens += 1
        p = FakePort()
        self.ports.append(p)
        return p

    @property
    def port(self) -> FakePort:
        return self.ports[-1]
