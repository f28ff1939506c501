"""Bus introspection verbs: topics, echo, hz, health."""

from __future__ import annotations

import json
import statistics
import threading
import time
from collections import defaultdict

from robotctl.connect import add_connect_arg, open_tool_bus
from robotctl.fmt import render_text, to_plain
from runtime import codec, keys
from runtime.bus import Qos, Role
from runtime.keyexpr import intersects
from runtime.msgs import system


def register(sub) -> None:
    p = sub.add_parser("topics", help="list registered keys, their types and publishers, with live rates")
    p.add_argument("--live", type=float, default=1.0, metavar="S", help="listen S seconds for rates (0: registry only)")
    p.add_argument("--json", action="store_true")
    add_connect_arg(p)
    p.set_defaults(func=cmd_topics)

    p = sub.add_parser("echo", help="print decoded messages on KEY (wildcards allowed)")
    p.add_argument("key")
    p.add_argument("-n", "--count", type=int, default=0, help="stop after N messages (0: until Ctrl-C)")
    p.add_argument("--timeout", type=float, default=0.0, help="give up after S seconds without a message")
    p.add_argument("--json", action="store_true", help="one JSON object per message")
    add_connect_arg(p)
    p.set_defaults(func=cmd_echo)

    p = sub.add_parser("hz", help="measure the publication rate on KEY")
    p.add_argument("key")
    p.add_argument("--window", type=int, default=100, help="samples in the rolling window")
    p.add_argument("--duration", type=float, default=0.0, help="stop after S seconds (0: until Ctrl-C)")
    p.add_argument("--json", action="store_true", help="one JSON object per report")
    add_connect_arg(p)
    p.set_defaults(func=cmd_hz)

    p = sub.add_parser("health", help="list the services that are alive and their health state")
    p.add_argument("--wait", type=float, default=1.5, help="seconds to collect status messages")
    p.add_argument("--json", action="store_true")
    add_connect_arg(p)
    p.set_defaults(func=cmd_health)


def _role_for(key: str) -> Role:
    return Role.EVALUATOR if key.startswith("sim/") else Role.TOOL


def cmd_topics(args) -> int:
    rates: dict[str, int] = defaultdict(int)
    if args.live > 0:
        bus = open_tool_bus(args, Role.EVALUATOR)
        lock = threading.Lock()

        def on_any(key: str, _enc: str, _data: bytes) -> None:
            with lock:
                rates[key] += 1

        bus.subscribe_raw("**", on_any)
        time.sleep(args.live)
        bus.close()
    rows = []
    for spec in keys.REGISTRY:
        seen = {k: n for k, n in rates.items() if keys.matches(spec, k)}
        hz = sum(seen.values()) / args.live if args.live > 0 else None
        rows.append({
            "key": spec.pattern, "kind": spec.kind.value,
            "type": codec.type_name(spec.msg_type) if spec.msg_type else "-",
            "reply": codec.type_name(spec.reply_type) if spec.reply_type else "",
            "publisher": spec.publisher, "qos": spec.qos.value,
            "hz": round(hz, 1) if hz is not None else None, "live_keys": sorted(seen),
        })
    unregistered = sorted(k for k in rates if not any(k in r["live_keys"] for r in rows))
    if args.json:
        print(json.dumps({"keys": rows, "unregistered": unregistered}))
        return 0
    w = max(len(r["key"]) for r in rows)
    print(f"{'KEY':<{w}}  {'KIND':<10} {'PUBLISHER':<14} {'QOS':<8} {'HZ':>7}  TYPE")
    for r in rows:
        hz = "" if r["hz"] is None else f"{r['hz']:.1f}"
        t = r["type"] + (f" -> {r['reply']}" if r["reply"] else "")
        print(f"{r['key']:<{w}}  {r['kind']:<10} {r['publisher']:<14} {r['qos']:<8} {hz:>7}  {t}")
    for k in unregistered:
        print(f"warning: traffic on unregistered key {k}")
    return 0


def _resolve_type(key: str, encoding: str):
    t = keys.type_for_key(key)
    if t is None:
        t = codec.message_types().get(codec.schema_of(encoding) or "")
    return t


def cmd_echo(args) -> int:
    bus = open_tool_bus(args, _role_for(args.key))
    done = threading.Event()
    count = [0]
    last = [time.monotonic()]

    def on_msg(key: str, encoding: str, data: bytes) -> None:
        last[0] = time.monotonic()
        t = _resolve_type(key, encoding)
        if t is None:
            line = {"key": key, "error": f"unknown type (encoding {encoding!r})", "bytes": len(data)}
            print(json.dumps(line) if args.json else f"--- {key}: {len(data)} bytes of unknown type {encoding!r}")
        else:
            try:
                d = to_plain(codec.decode(data, t, encoding))
            except codec.DecodeError as e:
                d = {"decode_error": str(e)}
            if args.json:
                print(json.dumps({"key": key, "type": codec.type_name(t), "msg": d}), flush=True)
            else:
                print(f"--- {key} [{codec.type_name(t)}]\n{render_text(d)}", flush=True)
        count[0] += 1
        if args.count and count[0] >= args.count:
            done.set()

    bus.subscribe_raw(args.key, on_msg, qos=Qos.RELIABLE)
    try:
        while not done.wait(0.1):
            if args.timeout and time.monotonic() - last[0] > args.timeout:
                print(f"robotctl echo: nothing on {args.key} for {args.timeout:.1f} s")
                return 1
    except KeyboardInterrupt:
        pass
    finally:
        bus.close()
    return 0


def cmd_hz(args) -> int:
    bus = open_tool_bus(args, _role_for(args.key))
    lock = threading.Lock()
    stamps: list[float] = []
    sizes: list[int] = []

    def on_msg(_key: str, _enc: str, data: bytes) -> None:
        with lock:
            stamps.append(time.monotonic())
            sizes.append(len(data))
            del stamps[: -args.window - 1]
            del sizes[: -args.window]

    bus.subscribe_raw(args.key, on_msg, qos=Qos.RELIABLE)
    t_end = time.monotonic() + args.duration if args.duration else float("inf")
    try:
        while time.monotonic() < t_end:
            time.sleep(1.0)
            with lock:
                st, sz = list(stamps), list(sizes)
            if len(st) < 2:
                print(json.dumps({"key": args.key, "hz": 0.0}) if args.json else f"{args.key}: no messages yet")
                continue
            dts = [b - a for a, b in zip(st, st[1:], strict=False)]
            mean = statistics.fmean(dts)
            rep = {"key": args.key, "hz": round(1.0 / mean, 3), "min_s": round(min(dts), 5), "max_s": round(max(dts), 5),
                   "std_s": round(statistics.pstdev(dts), 5), "window": len(dts),
                   "bytes_per_s": round(statistics.fmean(sz) / mean)}
            if args.json:
                print(json.dumps(rep), flush=True)
            else:
                print(f"{args.key}: {rep['hz']:.2f} Hz  min {rep['min_s']:.4f} s  max {rep['max_s']:.4f} s  "
                      f"std {rep['std_s']:.4f} s  window {rep['window']}  {rep['bytes_per_s'] / 1e6:.2f} MB/s",
                      flush=True)
    except KeyboardInterrupt:
        pass
    finally:
        bus.close()
    return 0


def collect_health(bus, wait: float) -> list[dict]:
    """Alive services (liveliness) joined with their latest HealthStatus."""
    statuses: dict[str, system.HealthStatus] = {}
    lock = threading.Lock()

    def on_status(key: str, enc: str, data: bytes) -> None:
        try:
            m = codec.decode(data, system.HealthStatus, enc)
        except codec.DecodeError:
            return
        with lock:
            statuses[m.service or key.rsplit("/", 1)[-1]] = m

    t0 = time.monotonic()
    bus.subscribe_raw("robot/health/status/*", on_status)
    alive = {k.rsplit("/", 1)[-1] for k in bus.alive("robot/health/*", timeout=min(wait, 1.0))
             if intersects(k, "robot/health/*")}
    # statuses come at each service's health period (1 s by default): wait for a full round
    while time.monotonic() - t0 < wait:
        with lock:
            if alive and alive <= set(statuses):
                break
        time.sleep(0.05)
    with lock:
        names = sorted(alive | set(statuses))
        rows = []
        for n in names:
            m = statuses.get(n)
            rows.append({
                "service": n, "alive": n in alive,
                "state": system.ServiceState.Name(m.state).removeprefix("SERVICE_").lower() if m else "unknown",
                "reason": m.reason if m else "", "pid": m.pid if m else None,
                "uptime_s": round(m.uptime, 1) if m else None, "counters": dict(m.counters) if m else {},
            })
    return rows


def cmd_health(args) -> int:
    bus = open_tool_bus(args)
    try:
        rows = collect_health(bus, args.wait)
    finally:
        bus.close()
    if args.json:
        print(json.dumps({"services": rows}))
        return 0
    if not rows:
        print("no service is alive (is the stack running? `make run`)")
        return 1
    print(f"{'SERVICE':<16} {'ALIVE':<6} {'STATE':<10} {'PID':>7} {'UPTIME':>8}  REASON / COUNTERS")
    for r in rows:
        extra = r["reason"] or " ".join(f"{k}={v}" for k, v in sorted(r["counters"].items()))
        up = f"{r['uptime_s']:.0f}s" if r["uptime_s"] is not None else "-"
        print(f"{r['service']:<16} {'yes' if r['alive'] else 'NO':<6} {r['state']:<10} {r['pid'] or '-':>7} {up:>8}  {extra}")
    return 0
