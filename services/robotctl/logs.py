"""Recording and replay verbs: `record` (bus -> MCAP) and `replay` (MCAP -> bus, with robot/clock)."""

from __future__ import annotations

import json
import signal
import sys
import threading
import time
from pathlib import Path

from replay.player import Player, RecordingError, ZenohSink, open_recording
from replay.recorder import BusRecorder, Recorder, describe, robot_description_metadata
from robotctl.connect import add_connect_arg, open_tool_bus
from runtime import keys
from runtime.bus import Role
from runtime.keyexpr import intersects
from runtime.keys import Kind, RegistryError


def register(sub) -> None:
    p = sub.add_parser("record", help="record bus keys into an MCAP file (opens in Foxglove)")
    p.add_argument("--keys", nargs="+", required=True, metavar="K", help="key expressions (wildcards * and ** allowed)")
    p.add_argument("--out", required=True, metavar="FILE.mcap")
    p.add_argument("--duration", type=float, default=0.0, metavar="S", help="stop after S seconds (0: until Ctrl-C)")
    p.add_argument("--evaluator", action="store_true", help="also record sim/** (ground truth, for evaluation)")
    p.add_argument("--no-foxglove", action="store_true", help="do not write the Foxglove-schema views")
    p.add_argument("--compression", choices=("zstd", "lz4", "none"), default="zstd")
    p.add_argument("--force", action="store_true", help="overwrite FILE if it exists")
    p.add_argument("--json", action="store_true", help="progress and summary as JSON lines")
    add_connect_arg(p)
    p.set_defaults(func=cmd_record)

    p = sub.add_parser("replay", help="republish an MCAP recording with its timing; recorded time on robot/clock")
    p.add_argument("file", metavar="FILE.mcap")
    p.add_argument("--rate", type=float, default=1.0, metavar="R", help="playback speed (1: real time)")
    p.add_argument("--loop", action="store_true", help="start over at the end, until Ctrl-C")
    p.add_argument("--start", type=float, default=0.0, metavar="S", help="skip the first S seconds")
    p.add_argument("--clock-hz", type=float, default=50.0, metavar="HZ", help="robot/clock rate between messages")
    p.add_argument("--evaluator", action="store_true", help="also replay recorded sim/** keys")
    p.add_argument("--json", action="store_true", help="progress and summary as JSON lines")
    add_connect_arg(p)
    p.set_defaults(func=cmd_replay)


def _err(verb: str, msg: str, code: int) -> int:
    print(f"robotctl {verb}: {msg}", file=sys.stderr)
    return code


def _stop_on_signals(stop: threading.Event | None = None, fn=None) -> None:
    """Ctrl-C and SIGTERM end the verb cleanly (the file is finished, not cut)."""

    def handler(_sig, _frame) -> None:
        if stop is not None:
            stop.set()
        if fn is not None:
            fn()

    signal.signal(signal.SIGINT, handler)
    signal.signal(signal.SIGTERM, handler)


def _registered(key: str) -> bool:
    try:
        return keys.lookup(key)[0].kind is Kind.TOPIC
    except RegistryError:
        return False


def _pattern_expr(pattern: str) -> str:
    return pattern.replace(keys.SERVICE, "*")


def cmd_record(args) -> int:
    if args.duration < 0:
        return _err("record", f"--duration must be >= 0, got {args.duration}", 2)
    topics = [_pattern_expr(s.pattern) for s in keys.REGISTRY if s.kind is Kind.TOPIC]
    for k in args.keys:
        if not k or k.startswith("/") or k.endswith("/"):
            return _err("record", f"{k!r} is not a key expression", 2)
        if k.startswith("sim/") and not args.evaluator:
            return _err("record", f"{k!r}: sim/** is ground truth for evaluation only; pass --evaluator", 2)
        if not any(intersects(k, t) for t in topics):
            print(f"robotctl record: warning: {k!r} matches no registered topic", file=sys.stderr)
    if not args.evaluator and any(intersects(k, "sim/**") for k in args.keys):
        print("robotctl record: note: sim/** is left out (pass --evaluator to record ground truth)", file=sys.stderr)
    out = Path(args.out)
    if out.exists() and not args.force:
        return _err("record", f"{out} exists (pass --force to overwrite)", 2)
    out.parent.mkdir(parents=True, exist_ok=True)

    bus = open_tool_bus(args, Role.EVALUATOR if args.evaluator else Role.TOOL)
    meta = {"robot_description": robot_description_metadata(),
            "recording": {"keys": json.dumps(args.keys), "evaluator": str(bool(args.evaluator))}}
    stop = threading.Event()
    _stop_on_signals(stop)
    try:
        rec = Recorder(out, metadata=meta, foxglove=not args.no_foxglove, compression=args.compression)
        brec = BusRecorder(bus, rec, args.keys, allow_sim=args.evaluator, accept=_registered)
    except Exception as e:
        bus.close()
        return _err("record", f"cannot record to {out}: {e}", 1)
    t0 = time.monotonic()
    deadline = t0 + args.duration if args.duration else float("inf")
    print(f"recording {' '.join(args.keys)} -> {out} (Ctrl-C to stop)", flush=True)
    try:
        while not stop.is_set():
            stop.wait(max(0.0, min(1.0, deadline - time.monotonic())))
            el = time.monotonic() - t0
            st = brec.stats()
            if args.json:
                print(json.dumps({"elapsed_s": round(el, 3), **st}), flush=True)
            else:
                print(f"[{el:6.1f} s] {describe(st)}", flush=True)
            if time.monotonic() >= deadline:
                break
    finally:
        final = brec.close()
        bus.close()
    el = time.monotonic() - t0
    size = out.stat().st_size
    final.update({"file": str(out), "file_bytes": size, "elapsed_s": round(el, 3),
                  "msgs_per_s": round(final["messages"] / el, 1) if el > 0 else 0.0,
                  "mb_per_s": round(final["bytes"] / el / 1e6, 3) if el > 0 else 0.0,
                  "unregistered_dropped": dict(brec.rejected)})
    if args.json:
        print(json.dumps(final))
    else:
        print(f"recorded {final['messages']} messages ({final['bytes'] / 1e6:.2f} MB payload, "
              f"{final['foxglove_messages']} Foxglove views) in {el:.1f} s to {out} ({size / 1e6:.2f} MB on disk)")
        for k, n in final["per_key"].items():
            print(f"  {k}: {n}")
        for k, n in sorted(brec.rejected.items()):
            print(f"  left out (unregistered or sim/**): {k}: {n}")
    return 0


def cmd_replay(args) -> int:
    if not args.rate > 0:
        return _err("replay", f"--rate must be > 0, got {args.rate}", 2)
    if args.start < 0:
        return _err("replay", f"--start must be >= 0, got {args.start}", 2)
    try:
        rec = open_recording(args.file)
    except RecordingError as e:
        return _err("replay", str(e), 1)
    bus = open_tool_bus(args, Role.EVALUATOR if args.evaluator else Role.TOOL)
    sink = ZenohSink(bus.session)

    def progress(st: dict) -> None:
        if args.json:
            print(json.dumps(st), flush=True)
        else:
            per = " ".join(f"{k}={n}" for k, n in st["per_key"].items())
            print(f"[{st['position_s']:7.2f} / {rec.duration:.2f} s] loop {st['loops']} sent {st['sent']} {per}",
                  flush=True)

    try:
        player = Player(args.file, sink, rate=args.rate, loop=args.loop, start=args.start, clock_hz=args.clock_hz,
                        allow_sim=args.evaluator, on_progress=progress)
    except (RecordingError, ValueError) as e:
        sink.close()
        bus.close()
        return _err("replay", str(e), 1)
    if not args.json:
        print(f"replaying {rec.path}: {rec.duration:.2f} s, {rec.messages} messages, "
              f"{len(player.plan)} keys at {args.rate:g}x" + (" looped" if args.loop else ""), flush=True)
        for k, why in player.refused.items():
            print(f"  not replayed: {k}: {why}", flush=True)
    _stop_on_signals(fn=player.stop)
    try:
        st = player.play()
    except RecordingError as e:
        return _err("replay", str(e), 1)
    finally:
        sink.close()
        bus.close()
    if args.json:
        print(json.dumps({"done": True, **st.as_dict(), "refused": player.refused}))
    else:
        print(f"replayed {st.sent} messages ({st.bytes / 1e6:.2f} MB), {st.clock} clock ticks, {st.loops} loops done")
    return 0
