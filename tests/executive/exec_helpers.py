"""Shared helpers of the executive's tests."""

from __future__ import annotations

import threading
import time


def wait_for(pred, timeout: float = 5.0, what: str = "condition", poll: float = 0.01):
    """Poll `pred` until it returns a truthy value (returned) or `timeout` passes (AssertionError)."""
    end = time.monotonic() + timeout
    while True:
        v = pred()
        if v:
            return v
        if time.monotonic() > end:
            raise AssertionError(f"timed out after {timeout} s waiting for {what}")
        time.sleep(poll)


class Collector:
    """Messages from a subscription callback, thread-safe."""

    def __init__(self):
        self.lock = threading.Lock()
        self.items: list = []

    def __call__(self, m) -> None:
        with self.lock:
            self.items.append(m)

    def last(self):
        with self.lock:
            return self.items[-1] if self.items else None

    def all(self) -> list:
        with self.lock:
            return list(self.items)
