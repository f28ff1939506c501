"""The typed bus interface, shared by the Zenoh and in-process implementations.

A node sees only this: publishers declared once, subscriptions (latest-wins or reliable
queue) whose callbacks run one at a time on the bus's dispatcher thread, queryables and
queries with timeouts, liveliness tokens, timers. Every payload is a protobuf message of
the type the key registry names; a payload that does not decode is logged once per key,
counted and dropped.
"""

from __future__ import annotations

import heapq
import itertools
import logging
import threading
import time
from abc import ABC, abstractmethod
from collections import Counter, deque
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any, Generic, TypeVar

from google.protobuf.message import Message

from runtime import codec, keys
from runtime.keys import KeySpec, Kind, Qos, RegistryError

M = TypeVar("M", bound=Message)
R = TypeVar("R", bound=Message)


class Role(StrEnum):
    SERVICE = "service"  # a stack service: registered keys, its own publications, no sim/**
    TOOL = "tool"  # robotctl, gateway: may also publish operator keys, raw introspection
    EVALUATOR = "evaluator"  # tests, benchmarks, scenario runner: may read sim/**


class QueryError(RuntimeError):
    """A query failed: no replier, an error reply, or a reply that did not decode."""


class QueryTimeout(QueryError):
    pass


class BusClosed(RuntimeError):
    pass


class Publisher(Generic[M]):
    """Declared once per key; `put` encodes and sends."""

    def __init__(self, bus: Bus, key: str, spec: KeySpec, msg_type: type[M]):
        self._bus, self.key, self.spec, self.msg_type = bus, key, spec, msg_type
        self._encoding = codec.encoding_for(msg_type)
        self.count = 0

    def put(self, msg: M) -> None:
        if not isinstance(msg, self.msg_type):
            raise TypeError(f"{self.key} carries {codec.type_name(self.msg_type)}, got {type(msg).__name__}")
        self._bus._put(self, codec.encode(msg))
        self.count += 1

    def put_bytes(self, data: bytes) -> None:
        """Send an already-encoded payload (benchmarks; the log player)."""
        self._bus._put(self, data)
        self.count += 1

    def matched(self) -> bool:
        """True once at least one subscriber of this key is known to this publisher.

        On Zenoh, subscriptions propagate asynchronously: a sample put before the publisher knows a
        subscriber is not sent. Tests and tools that must not lose the first samples wait for this.
        """
        return self._bus._matched(self)


@dataclass
class _Sub:
    key: str
    msg_type: type[Message] | None  # None: raw delivery (tools)
    callback: Callable[..., None]
    qos: Qos
    depth: int
    buf: deque = field(default_factory=deque)
    received: int = 0
    dropped: int = 0
    decode_errors: int = 0
    closed: bool = False
    any_encoding: bool = False  # header-only decoding of any stamped type


class Subscription:
    def __init__(self, bus: Bus, sub: _Sub):
        self._bus, self._sub = bus, sub

    @property
    def received(self) -> int:
        return self._sub.received

    @property
    def dropped(self) -> int:
        return self._sub.dropped

    @property
    def decode_errors(self) -> int:
        return self._sub.decode_errors

    def close(self) -> None:
        self._bus._unsubscribe(self._sub)


@dataclass(order=True)
class _Timer:
    due: float
    seq: int
    period: float = field(compare=False)
    fn: Callable[[], None] = field(compare=False)
    cancelled: bool = field(default=False, compare=False)

    def cancel(self) -> None:
        self.cancelled = True


class Bus(ABC):
    """Typed publish/subscribe/query over one session, for one service."""

    def __init__(self, service: str, role: Role = Role.SERVICE, log: logging.Logger | None = None):
        self.service = service
        self.role = role
        self.log = log or logging.getLogger(f"bus.{service}")
        self.counters: Counter[str] = Counter()
        self._subs: list[_Sub] = []
        self._timers: list[_Timer] = []
        self._timer_seq = itertools.count()
        self._cv = threading.Condition()
        self._closed = False
        self._warned_keys: set[str] = set()
        # jobs queued by transports (received queries) share the dispatcher's queue
        self._jobs = _Sub("$jobs", None, lambda *a: None, Qos.RELIABLE, 0)
        self._subs.append(self._jobs)
        self._dispatcher = threading.Thread(target=self._dispatch_loop, name=f"bus-{service}", daemon=True)
        self._dispatcher.start()

    # ---- checks -------------------------------------------------------------------------
    def _check_publish(self, key: str, kind: Kind, msg_type: type[Message] | None) -> KeySpec:
        spec = keys.check(key, msg_type, kind)
        owner = keys.publisher_of(key)
        if owner != self.service and not (spec.operator and self.role is not Role.SERVICE):
            if not (self.role is Role.EVALUATOR and spec.sim_only):
                raise RegistryError(f"{self.service} may not publish {key!r}: its publisher is {owner}")
        return spec

    def _check_subscribe(self, key: str, kind: Kind, msg_type: type[Message] | None) -> KeySpec:
        if key.startswith("sim/") and self.role is Role.SERVICE:
            raise RegistryError(f"service {self.service} may not subscribe to {key!r}: sim/** is for evaluation only")
        return keys.check(key, msg_type, kind)

    # ---- public API ---------------------------------------------------------------------
    def publisher(self, key: str, msg_type: type[M]) -> Publisher[M]:
        spec = self._check_publish(key, Kind.TOPIC, msg_type)
        pub = Publisher(self, key, spec, msg_type)
        self._declare_publisher(pub)
        return pub

    def subscribe(
        self, key: str, msg_type: type[M], callback: Callable[[M], None], *, qos: Qos | None = None, depth: int = 1
    ) -> Subscription:
        """Call `callback(msg)` on the dispatcher thread for each message on `key`.

        qos LATEST (default for latest-wins keys) keeps the newest `depth` unread samples
        and counts the rest as dropped; RELIABLE queues everything that arrives. End-to-end
        reliability is the key's (registry) QoS: latest-wins keys are published best-effort and
        may drop under congestion, whatever the subscriber asks.
        """
        spec = self._check_subscribe(key, Kind.TOPIC, msg_type)
        qos = qos or spec.qos
        sub = _Sub(key, msg_type, callback, qos, depth if qos is Qos.LATEST else 0)
        self._add_sub(sub)
        return Subscription(self, sub)

    def subscribe_stamps(self, key: str, callback: Callable[[float], None]) -> Subscription:
        """Call `callback(stamp)` with the header stamp of each message on `key`, whatever its type.

        For the lockstep simulator and health watchdogs: only the header is decoded.
        """
        from robot.common.v1 import common_pb2

        spec = self._check_subscribe(key, Kind.TOPIC, None)
        if spec.msg_type is None or "header" not in spec.msg_type.DESCRIPTOR.fields_by_name or \
                spec.msg_type.DESCRIPTOR.fields_by_name["header"].number != 1:
            raise RegistryError(f"{key!r} carries no header as field 1")
        sub = _Sub(key, common_pb2.Stamped,
                   lambda m: callback(m.header.stamp.seconds + m.header.stamp.nanos * 1e-9), Qos.RELIABLE, 0)
        sub.any_encoding = True
        self._add_sub(sub)
        return Subscription(self, sub)

    def subscribe_raw(self, key_expr: str, callback: Callable[[str, str, bytes], None], *, qos: Qos = Qos.RELIABLE,
                      depth: int = 1) -> Subscription:
        """Tools only: `callback(key, encoding, payload)` for any key matching `key_expr`."""
        if self.role is Role.SERVICE:
            raise RegistryError(f"service {self.service} may not subscribe raw to {key_expr!r}")
        if key_expr.startswith("sim/") and self.role is not Role.EVALUATOR:
            raise RegistryError(f"{key_expr!r}: sim/** is for evaluation only")
        sub = _Sub(key_expr, None, callback, qos, depth if qos is Qos.LATEST else 0)
        self._add_sub(sub)
        return Subscription(self, sub)

    def queryable(self, key: str, req_type: type[M], reply_type: type[R], handler: Callable[[M], R]) -> None:
        """Serve `key`: `handler(request) -> reply` runs on the dispatcher thread.

        An exception in the handler becomes an error reply naming it; the service goes on.
        """
        spec = self._check_publish(key, Kind.QUERYABLE, req_type)
        if spec.reply_type is not reply_type:
            raise RegistryError(f"{key!r} replies {codec.type_name(spec.reply_type)}, not {codec.type_name(reply_type)}")
        self._declare_queryable(key, req_type, reply_type, handler)

    def query(self, key: str, request: Message, reply_type: type[R], timeout: float = 2.0) -> R:
        """Send `request` to the queryable on `key` and return its decoded reply."""
        spec = self._check_subscribe(key, Kind.QUERYABLE, type(request))
        if spec.reply_type is not reply_type:
            raise RegistryError(f"{key!r} replies {codec.type_name(spec.reply_type)}, not {codec.type_name(reply_type)}")
        encoding, data = self._query(key, codec.encoding_for(request), codec.encode(request), timeout)
        try:
            return codec.decode(data, reply_type, encoding)
        except codec.DecodeError as e:
            self.counters[f"decode_error:{key}"] += 1
            raise QueryError(f"reply on {key}: {e}") from None

    def declare_liveliness(self, key: str) -> Any:
        self._check_publish(key, Kind.LIVELINESS, None)
        return self._declare_token(key)

    @abstractmethod
    def alive(self, key_expr: str, timeout: float = 1.0) -> list[str]:
        """Keys of the liveliness tokens currently matching `key_expr`."""

    def timer(self, period: float, fn: Callable[[], None], *, first: float | None = None) -> _Timer:
        """Run `fn` every `period` seconds (wall clock) on the dispatcher thread."""
        t = _Timer(time.monotonic() + (period if first is None else first), next(self._timer_seq), period, fn)
        with self._cv:
            heapq.heappush(self._timers, t)
            self._cv.notify()
        return t

    def call_later(self, delay: float, fn: Callable[[], None]) -> _Timer:
        """Run `fn` once, `delay` seconds from now, on the dispatcher thread."""
        t = _Timer(time.monotonic() + delay, next(self._timer_seq), 0.0, fn)
        with self._cv:
            heapq.heappush(self._timers, t)
            self._cv.notify()
        return t

    def close(self) -> None:
        with self._cv:
            if self._closed:
                return
            self._closed = True
            self._cv.notify_all()
        if threading.current_thread() is not self._dispatcher:
            self._dispatcher.join(timeout=1.0)
        self._close_transport()

    @property
    def closed(self) -> bool:
        return self._closed

    def stats(self) -> dict[str, int]:
        out = dict(self.counters)
        for s in self._subs:
            if s.dropped:
                out[f"dropped:{s.key}"] = s.dropped
        return out

    # ---- delivery, called from transport threads ----------------------------------------
    def _deliver(self, sub: _Sub, key: str, encoding: str, data: bytes) -> None:
        with self._cv:
            if self._buffer(sub, key, encoding, data):
                self._cv.notify()

    def _buffer(self, sub: _Sub, key: str, encoding: str, data: bytes) -> bool:
        """Queue a sample on `sub` (latest-wins drops the oldest); False when closed. Hold `_cv`."""
        if sub.closed or self._closed:
            return False
        sub.received += 1
        if sub.qos is Qos.LATEST and len(sub.buf) >= sub.depth:
            sub.buf.popleft()
            sub.dropped += 1
        sub.buf.append((key, encoding, data))
        return True

    def _decode_failed(self, key: str, err: Exception) -> None:
        self.counters[f"decode_error:{key}"] += 1
        if key not in self._warned_keys:
            self._warned_keys.add(key)
            self.log.warning("dropping undecodable payload on %s: %s (further errors on this key are only counted)",
                             key, err)

    def _dispatch_loop(self) -> None:
        rr = 0
        while True:
            with self._cv:
                while True:
                    if self._closed:
                        return
                    now = time.monotonic()
                    if self._timers and self._timers[0].due <= now:
                        t = heapq.heappop(self._timers)
                        if t.cancelled:
                            continue
                        if t.period > 0:
                            t.due = max(t.due + t.period, now)
                            heapq.heappush(self._timers, t)
                        job = ("timer", t)
                        break
                    ready = [s for s in self._subs if s.buf]
                    if ready:
                        s = ready[rr % len(ready)]
                        rr += 1
                        job = ("sample", s, s.buf.popleft())
                        break
                    wait = (self._timers[0].due - now) if self._timers else None
                    self._cv.wait(timeout=wait)
            try:
                if job[0] == "timer":
                    job[1].fn()
                else:
                    self._run_sample(job[1], *job[2])
            except Exception:
                self.counters["callback_errors"] += 1
                self.log.exception("callback failed")

    def _run_sample(self, sub: _Sub, key: str, encoding: str, data: Any) -> None:
        if sub is self._jobs:  # a deferred job (query handling) queued by the transport
            data()
            return
        if sub.msg_type is None:
            sub.callback(key, encoding, data)
            return
        try:
            msg = codec.decode(data, sub.msg_type, None if sub.any_encoding else encoding)
        except codec.DecodeError as e:
            sub.decode_errors += 1
            self._decode_failed(key, e)
            return
        sub.callback(msg)

    def _add_sub(self, sub: _Sub) -> None:
        with self._cv:
            if self._closed:
                raise BusClosed("bus is closed")
            self._subs.append(sub)
        self._declare_subscriber(sub)

    def _unsubscribe(self, sub: _Sub) -> None:
        with self._cv:
            sub.closed = True
            if sub in self._subs:
                self._subs.remove(sub)
        self._undeclare_subscriber(sub)

    def _handle_query(self, key: str, req_type: type[Message], reply_type: type[Message],
                      handler: Callable[[Message], Message], encoding: str, data: bytes,
                      reply: Callable[[bytes, str], None], reply_err: Callable[[str], None]) -> None:
        """Decode a request, run the handler, send the reply (on the dispatcher thread)."""
        try:
            req = codec.decode(data, req_type, encoding)
        except codec.DecodeError as e:
            self._decode_failed(key, e)
            reply_err(f"bad request on {key}: {e}")
            return
        try:
            rep = handler(req)
        except Exception as e:
            self.counters["handler_errors"] += 1
            self.log.exception("queryable %s failed", key)
            reply_err(f"{key}: handler failed: {type(e).__name__}: {e}")
            return
        if not isinstance(rep, reply_type):
            reply_err(f"{key}: handler returned {type(rep).__name__}, expected {codec.type_name(reply_type)}")
            return
        reply(codec.encode(rep), codec.encoding_for(reply_type))

    def _enqueue_job(self, name: str, job: Callable[[], None]) -> None:
        """Queue a job (e.g. a received query) to run on the dispatcher thread."""
        with self._cv:
            if self._closed:
                return
            self._jobs.buf.append((name, "", job))
            self._cv.notify()

    # ---- transport hooks -------------------------------------------------------------------
    @abstractmethod
    def _declare_publisher(self, pub: Publisher) -> None: ...

    @abstractmethod
    def _put(self, pub: Publisher, data: bytes) -> None: ...

    @abstractmethod
    def _matched(self, pub: Publisher) -> bool: ...

    @abstractmethod
    def _declare_subscriber(self, sub: _Sub) -> None: ...

    @abstractmethod
    def _undeclare_subscriber(self, sub: _Sub) -> None: ...

    @abstractmethod
    def _declare_queryable(self, key: str, req_type: type[Message], reply_type: type[Message],
                           handler: Callable[[Message], Message]) -> None: ...

    @abstractmethod
    def _query(self, key: str, encoding: str, data: bytes, timeout: float) -> tuple[str, bytes]: ...

    @abstractmethod
    def _declare_token(self, key: str) -> Any: ...

    @abstractmethod
    def _close_transport(self) -> None: ...
