"""The Zenoh implementation of the typed bus.

Latest-wins keys are published with congestion control DROP (a slow reader never stalls a
camera); reliable keys with RELIABLE + BLOCK, so commands and map deltas are not dropped.
Small messages go `express` (no batching) for latency.
"""

from __future__ import annotations

import json
import threading
from typing import Any

import zenoh

from runtime.bus.base import Bus, Publisher, QueryError, QueryTimeout, Role, _Sub
from runtime.keys import Qos


def zenoh_config(
    mode: str = "peer",
    listen: list[str] | None = None,
    connect: list[str] | None = None,
    multicast_scouting: bool = False,
    gossip: bool = True,
    base: zenoh.Config | None = None,
) -> zenoh.Config:
    """A Zenoh configuration: explicit endpoints, multicast scouting off by default.

    Peers retry an unreachable router in the background; a client fails at open, which
    is what a command-line tool wants.
    """
    conf = base or zenoh.Config()
    conf.insert_json5("mode", json.dumps(mode))
    if listen is not None:
        conf.insert_json5("listen/endpoints", json.dumps(list(listen)))
    if connect is not None:
        conf.insert_json5("connect/endpoints", json.dumps(list(connect)))
    conf.insert_json5("scouting/multicast/enabled", json.dumps(bool(multicast_scouting)))
    conf.insert_json5("scouting/gossip/enabled", json.dumps(bool(gossip)))
    return conf


class ZenohBus(Bus):
    def __init__(self, service: str, config: zenoh.Config | None = None, role: Role = Role.SERVICE, log=None,
                 session: zenoh.Session | None = None):
        self._session = session or zenoh.open(config or zenoh_config())
        self._owns_session = session is None
        self._zpubs: dict[str, Any] = {}
        self._zsubs: dict[int, Any] = {}
        self._zqueryables: list[Any] = []
        self._tokens: list[Any] = []
        self._zlock = threading.Lock()
        super().__init__(service, role, log)

    @property
    def session(self) -> zenoh.Session:
        return self._session

    def _declare_publisher(self, pub: Publisher) -> None:
        reliable = pub.spec.qos is Qos.RELIABLE
        zp = self._session.declare_publisher(
            pub.key,
            encoding=zenoh.Encoding(pub._encoding),
            congestion_control=zenoh.CongestionControl.BLOCK if reliable else zenoh.CongestionControl.DROP,
            reliability=zenoh.Reliability.RELIABLE if reliable else zenoh.Reliability.BEST_EFFORT,
            express=True,
        )
        with self._zlock:
            self._zpubs.setdefault(pub.key, []).append(zp)
        pub._zpub = zp

    def _put(self, pub: Publisher, data: bytes) -> None:
        pub._zpub.put(data)

    def _matched(self, pub: Publisher) -> bool:
        try:
            return bool(pub._zpub.matching_status.matching)
        except zenoh.ZError:  # undeclared, or the session closed
            return False

    def _declare_subscriber(self, sub: _Sub) -> None:
        def on_sample(sample: zenoh.Sample) -> None:
            if sample.kind != zenoh.SampleKind.PUT:
                return
            self._deliver(sub, str(sample.key_expr), str(sample.encoding), sample.payload.to_bytes())

        zs = self._session.declare_subscriber(sub.key, on_sample)
        with self._zlock:
            self._zsubs[id(sub)] = zs

    def _undeclare_subscriber(self, sub: _Sub) -> None:
        with self._zlock:
            zs = self._zsubs.pop(id(sub), None)
        if zs is not None:
            zs.undeclare()

    def _declare_queryable(self, key, req_type, reply_type, handler) -> None:
        def on_query(query: zenoh.Query) -> None:
            payload = query.payload.to_bytes() if query.payload is not None else b""
            encoding = str(query.encoding) if query.encoding is not None else ""

            def reply(data: bytes, enc: str) -> None:
                try:
                    query.reply(key, data, encoding=zenoh.Encoding(enc))
                finally:
                    query.drop()

            def reply_err(msg: str) -> None:
                try:
                    query.reply_err(msg.encode())
                finally:
                    query.drop()

            self._enqueue_job(key, lambda: self._handle_query(key, req_type, reply_type, handler, encoding, payload,
                                                              reply, reply_err))

        zq = self._session.declare_queryable(key, on_query, complete=True)
        self._zqueryables.append(zq)

    def _query(self, key: str, encoding: str, data: bytes, timeout: float) -> tuple[str, bytes]:
        replies = self._session.get(
            key, payload=data, encoding=zenoh.Encoding(encoding), timeout=timeout,
            target=zenoh.QueryTarget.BEST_MATCHING,
        )
        for reply in replies:
            if reply.ok is not None:
                return str(reply.ok.encoding), reply.ok.payload.to_bytes()
            err = reply.err
            raise QueryError(err.payload.to_bytes().decode(errors="replace") if err is not None else f"error on {key}")
        raise QueryTimeout(f"no reply on {key} within {timeout:.2f} s (is its service running?)")

    def _declare_token(self, key: str) -> Any:
        tok = self._session.liveliness().declare_token(key)
        self._tokens.append(tok)
        return tok

    def alive(self, key_expr: str, timeout: float = 1.0) -> list[str]:
        out = set()
        for reply in self._session.liveliness().get(key_expr, timeout=timeout):
            if reply.ok is not None:
                out.add(str(reply.ok.key_expr))
        return sorted(out)

    def subscribe_liveliness(self, key_expr: str, callback) -> Any:
        """`callback(key, alive: bool)` on the dispatcher thread when a token appears or goes."""
        def on_sample(sample: zenoh.Sample) -> None:
            key, alive = str(sample.key_expr), sample.kind == zenoh.SampleKind.PUT
            self._enqueue_job(key, lambda: callback(key, alive))

        zs = self._session.liveliness().declare_subscriber(key_expr, on_sample, history=True)
        with self._zlock:
            self._zsubs[id(zs)] = zs
        return zs

    def _close_transport(self) -> None:
        for t in self._tokens:
            try:
                t.undeclare()
            except Exception:
                pass
        if self._owns_session:
            self._session.close()
