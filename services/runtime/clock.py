"""Injected clocks: wall time on the robot, the simulator's `robot/clock` in simulation."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import Protocol

from google.protobuf.timestamp_pb2 import Timestamp


class Clock(Protocol):
    def now(self) -> float:
        """Current robot time [s] (Unix epoch on the wall clock, simulated time otherwise)."""
        ...

    def sleep(self, dt: float) -> None:
        """Wait `dt` seconds of this clock's time."""
        ...


class WallClock:
    def now(self) -> float:
        return time.time()

    def sleep(self, dt: float) -> None:
        time.sleep(max(0.0, dt))


class ManualClock:
    """A clock that moves only when told: unit tests and the lockstep scenario runner."""

    def __init__(self, start: float = 0.0):
        self._t = start
        self._cv = threading.Condition()
        self._timers: list[list] = []  # [due, period, fn]

    def now(self) -> float:
        with self._cv:
            return self._t

    def set(self, t: float) -> None:
        fire = []
        with self._cv:
            if t > self._t:
                self._t = t
                self._cv.notify_all()
                for tm in self._timers:
                    if tm[0] <= t + 1e-9:  # 1 ns: sums of float steps land a hair short
                        fire.append(tm[2])
                        tm[0] = max(tm[0] + tm[1], t)  # late ticks are merged, never replayed in a burst
        for fn in fire:
            fn()

    def schedule(self, period: float, fn: Callable[[], None]) -> None:
        """Call `fn()` every `period` seconds of this clock's time, from the thread that moves it."""
        if period <= 0:
            raise ValueError("period must be > 0")
        with self._cv:
            self._timers.append([self._t + period, period, fn])

    def advance(self, dt: float) -> None:
        self.set(self.now() + dt)

    def sleep(self, dt: float, timeout: float | None = None) -> None:
        end = self.now() + dt
        with self._cv:
            self._cv.wait_for(lambda: self._t >= end, timeout=timeout)


class BusClock(ManualClock):
    """Robot time from `robot/clock` messages (simulator or log player)."""

    def __init__(self, bus) -> None:
        super().__init__(0.0)
        from runtime.msgs import system

        self.received = threading.Event()

        def on_clock(msg) -> None:
            self.set(msg.time.seconds + msg.time.nanos * 1e-9)
            self.received.set()

        bus.subscribe("robot/clock", system.Clock, on_clock)


def to_timestamp(t: float, out: Timestamp | None = None) -> Timestamp:
    ts = out if out is not None else Timestamp()
    sec = int(t // 1)
    ts.seconds, ts.nanos = sec, min(int(round((t - sec) * 1e9)), 999_999_999)
    return ts


def from_timestamp(ts: Timestamp) -> float:
    return ts.seconds + ts.nanos * 1e-9
