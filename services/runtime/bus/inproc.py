"""In-process bus: the same typed interface as Zenoh, between nodes of one process.

Used by unit tests and the lockstep scenario runner. Payloads are still encoded and
decoded, so a node behaves exactly as on Zenoh.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any

from runtime.bus.base import Bus, Publisher, QueryError, QueryTimeout, Role, _Sub
from runtime.keyexpr import intersects


class Hub:
    """What the in-process buses of one process share: subscribers, queryables, tokens."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.subs: list[tuple[InProcBus, _Sub]] = []
        self.queryables: dict[str, tuple[InProcBus, Callable[..., None]]] = {}
        self.tokens: dict[str, int] = {}


class _Token:
    def __init__(self, hub: Hub, key: str):
        self._hub, self.key, self._alive = hub, key, True
        with hub.lock:
            hub.tokens[key] = hub.tokens.get(key, 0) + 1

    def undeclare(self) -> None:
        if self._alive:
            self._alive = False
            with self._hub.lock:
                n = self._hub.tokens.get(self.key, 0) - 1
                if n > 0:
                    self._hub.tokens[self.key] = n
                else:
                    self._hub.tokens.pop(self.key, None)


class InProcBus(Bus):
    def __init__(self, service: str, hub: Hub, role: Role = Role.SERVICE, log=None):
        self.hub = hub
        self._tokens: list[_Token] = []
        self._my_queryables: list[str] = []
        super().__init__(service, role, log)

    def _declare_publisher(self, pub: Publisher) -> None:
        pass

    def _put(self, pub: Publisher, data: bytes) -> None:
        with self.hub.lock:
            targets = [(b, s) for b, s in self.hub.subs if intersects(s.key, pub.key)]
        for bus, sub in targets:
            bus._deliver(sub, pub.key, pub._encoding, data)

    def _matched(self, pub: Publisher) -> bool:
        with self.hub.lock:
            return any(intersects(s.key, pub.key) for _b, s in self.hub.subs)

    def _declare_subscriber(self, sub: _Sub) -> None:
        with self.hub.lock:
            self.hub.subs.append((self, sub))

    def _undeclare_subscriber(self, sub: _Sub) -> None:
        with self.hub.lock:
            self.hub.subs = [(b, s) for b, s in self.hub.subs if s is not sub]

    def _declare_queryable(self, key, req_type, reply_type, handler) -> None:
        def serve(encoding: str, data: bytes, reply, reply_err) -> None:
            self._enqueue_job(key, lambda: self._handle_query(key, req_type, reply_type, handler, encoding, data,
                                                              reply, reply_err))

        self._register_queryable(key, serve)

    def _register_queryable(self, key: str, serve: Callable[..., None]) -> None:
        with self.hub.lock:
            if key in self.hub.queryables:
                raise RuntimeError(f"{key!r} is already served by {self.hub.queryables[key][0].service}")
            self.hub.queryables[key] = (self, serve)
        self._my_queryables.append(key)

    def _queryable_of(self, key: str) -> tuple[InProcBus, Callable[..., None]]:
        """(owner, serve) of the queryable on `key`; QueryError when nobody serves it."""
        with self.hub.lock:
            entry = self.hub.queryables.get(key)
        if entry is None:
            raise QueryError(f"no queryable on {key}")
        return entry

    def _query(self, key: str, encoding: str, data: bytes, timeout: float) -> tuple[str, bytes]:
        owner, serve = self._queryable_of(key)
        done = threading.Event()
        result: dict[str, Any] = {}

        def reply(payload: bytes, enc: str) -> None:
            result["ok"] = (enc, payload)
            done.set()

        def reply_err(msg: str) -> None:
            result["err"] = msg
            done.set()

        if owner is self and threading.current_thread() is self._dispatcher:
            # the reply would wait behind this very callback: refuse instead of deadlocking
            raise QueryError(f"{self.service} queried its own queryable {key} from a callback")
        serve(encoding, data, reply, reply_err)
        if not done.wait(timeout):
            raise QueryTimeout(f"no reply on {key} within {timeout:.2f} s")
        if "err" in result:
            raise QueryError(result["err"])
        return result["ok"]

    def _declare_token(self, key: str) -> Any:
        t = _Token(self.hub, key)
        self._tokens.append(t)
        return t

    def alive(self, key_expr: str, timeout: float = 1.0) -> list[str]:
        with self.hub.lock:
            return sorted(k for k in self.hub.tokens if intersects(k, key_expr))

    def _close_transport(self) -> None:
        for t in self._tokens:
            t.undeclare()
        with self.hub.lock:
            self.hub.subs = [(b, s) for b, s in self.hub.subs if b is not self]
            for k in self._my_queryables:
                self.hub.queryables.pop(k, None)
