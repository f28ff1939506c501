"""Shared helpers of the executive's tests."""

from __future__ import annotations

import threading

from support.wait import wait_for  # noqa: F401  (re-exported for the executive's tests)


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
