"""Lockstep bus: the in-process bus with one deterministic dispatcher, driven by its owner on sim time.

For the scenario runner: every node of a trial gets a `LockstepBus` on one `LockstepHub`. Nothing runs on
its own thread: samples are delivered to one FIFO shared by all buses, and `hub.drain()` runs the
callbacks one at a time, in the order the samples were published, on the caller's thread. Queries are
answered inline (the replier's handler runs inside the asker's callback), timers (`timer`,
`call_later`, hence health and periodic work) run on the hub's simulated time, which only `hub.advance(t)`
moves. So a trial gives the same run for the same seed on a fast or a loaded machine.

A node may still publish from a thread of its own (the motor bridge's serial reader): such samples go
to the same FIFO; `hub.drain()` takes a `quiet` callable that says when those threads have nothing left
to do (see scenario.seriallink), and drains until the FIFO is empty and `quiet()` holds.

Latest-wins subscriptions keep their semantics: a newer sample replaces an unread one (counted as
dropped), deterministically, since what is "unread" depends only on the order of publications.
"""

from __future__ import annotations

import heapq
import itertools
import logging
import threading
from collections import deque
from collections.abc import Callable
from typing import Any

from runtime.bus.base import Bus, QueryError, Role, _Sub, _Timer
from runtime.bus.inproc import Hub, InProcBus

log = logging.getLogger("lockstep")


class LockstepHub(Hub):
    """Shared by the buses of one trial: the FIFO of deliveries, the queryables and the simulated time."""

    def __init__(self, start: float = 0.0) -> None:
        super().__init__()
        self.time = start
        self.fifo: deque[tuple[LockstepBus, _Sub | None, Callable[[], None] | None]] = deque()
        self.timers: list[tuple[float, int, _Timer, LockstepBus]] = []
        self._seq = itertools.count()
        self.callbacks = 0
        self._draining = threading.Lock()

    # ---- time -----------------------------------------------------------------------------------
    def advance(self, t: float) -> None:
        """Move simulated time to t; timers that fall due are queued (in due order) for the next drain."""
        if t < self.time:
            raise ValueError(f"time goes forward only ({t} < {self.time})")
        self.time = t
        with self.lock:
            while self.timers and self.timers[0][0] <= t + 1e-9:
                due, _, tm, bus = heapq.heappop(self.timers)
                if tm.cancelled or bus.closed:
                    continue
                if tm.period > 0:
                    tm.due = max(due + tm.period, t)
                    heapq.heappush(self.timers, (tm.due, next(self._seq), tm, bus))
                self.fifo.append((bus, None, tm.fn))

    def schedule(self, bus: LockstepBus, delay: float, period: float, fn: Callable[[], None]) -> _Timer:
        tm = _Timer(self.time + delay, next(self._seq), period, fn)
        with self.lock:
            if delay <= 0:
                self.fifo.append((bus, None, fn))
                if period > 0:
                    tm.due = self.time + period
                    heapq.heappush(self.timers, (tm.due, next(self._seq), tm, bus))
            else:
                heapq.heappush(self.timers, (tm.due, next(self._seq), tm, bus))
        return tm

    # ---- delivery -------------------------------------------------------------------------------
    def drain(self, quiet: Callable[[], bool] | None = None, max_callbacks: int = 10_000_000) -> int:
        """Run queued callbacks until none is left and `quiet()` holds; returns how many ran."""
        n = 0
        with self._draining:
            while True:
                with self.lock:
                    item = self.fifo.popleft() if self.fifo else None
                if item is None:
                    if quiet is None or quiet():
                        with self.lock:
                            if not self.fifo:
                                return n
                    continue
                bus, sub, fn = item
                if bus.closed:
                    continue
                n += 1
                self.callbacks += 1
                if n > max_callbacks:
                    raise RuntimeError("lockstep: callbacks keep queueing more callbacks (a loop?)")
                bus._run_item(sub, fn)


class LockstepBus(InProcBus):
    """One node's bus on a LockstepHub (same checks and encoding as every bus)."""

    hub: LockstepHub

    def __init__(self, service: str, hub: LockstepHub, role: Role = Role.SERVICE, log=None):
        super().__init__(service, hub, role, log)

    # no dispatcher thread: the hub's drain() is the dispatcher
    def _dispatch_loop(self) -> None:
        return

    def _deliver(self, sub: _Sub, key: str, encoding: str, data: bytes) -> None:
        with self._cv:
            if not self._buffer(sub, key, encoding, data):
                return
        with self.hub.lock:
            self.hub.fifo.append((self, sub, None))

    def _run_item(self, sub: _Sub | None, fn: Callable[[], None] | None) -> None:
        try:
            if fn is not None:
                fn()
                return
            with self._cv:
                if not sub.buf:
                    return  # replaced by a newer sample that already ran
                item = sub.buf.popleft()
            self._run_sample(sub, *item)
        except Exception:
            self.counters["callback_errors"] += 1
            self.log.exception("callback failed")

    def timer(self, period: float, fn: Callable[[], None], *, first: float | None = None) -> _Timer:
        return self.hub.schedule(self, period if first is None else first, period, fn)

    def call_later(self, delay: float, fn: Callable[[], None]) -> _Timer:
        return self.hub.schedule(self, delay, 0.0, fn)

    def _declare_queryable(self, key, req_type, reply_type, handler) -> None:
        def serve(encoding: str, data: bytes, reply, reply_err) -> None:
            self._handle_query(key, req_type, reply_type, handler, encoding, data, reply, reply_err)

        self._register_queryable(key, serve)

    def _query(self, key: str, encoding: str, data: bytes, timeout: float) -> tuple[str, bytes]:
        owner, serve = self._queryable_of(key)
        if owner is self:
            raise QueryError(f"{self.service} queried its own queryable {key}")
        result: dict[str, Any] = {}
        serve(encoding, data, lambda payload, enc: result.__setitem__("ok", (enc, payload)),
              lambda msg: result.__setitem__("err", msg))
        if "err" in result:
            raise QueryError(result["err"])
        return result["ok"]


__all__ = ["LockstepBus", "LockstepHub", "Bus"]
