"""Benchmark of the typed bus across two processes on loopback (`make bench-bus`).

A publisher process (this one) and a subscriber process meet as Zenoh peers. Every message
is really encoded (numpy -> protobuf) and decoded (protobuf -> numpy) by the typed bus.
Latency is publish -> callback, from CLOCK_MONOTONIC stamps (system-wide on Linux).
Phases: small messages at 1 kHz; 640x480 RGB-D (rgb8 + 16-bit depth) paced at 60 Hz;
RGB-D unpaced (sustained throughput). Last line: one JSON object.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import threading
import time

import numpy as np

from runtime.bus import Qos, Role
from runtime.bus.zenoh_bus import ZenohBus, zenoh_config
from runtime.msgs import sensors, slam

W, H = 640, 480


def _stamp(msg) -> None:
    t = time.monotonic_ns()
    msg.header.stamp.seconds, msg.header.stamp.nanos = divmod(t, 1_000_000_000)


def _age_ms(msg) -> float:
    return (time.monotonic_ns() - (msg.header.stamp.seconds * 1_000_000_000 + msg.header.stamp.nanos)) / 1e6


def run_subscriber(endpoint: str) -> int:
    bus = ZenohBus("bench_sub", zenoh_config("peer", ["tcp/127.0.0.1:0"], [endpoint]), Role.EVALUATOR)
    lat: dict[str, list[float]] = {}
    first_last: dict[str, list[float]] = {}
    done = threading.Event()

    def on_small(msg: slam.TrackingState) -> None:
        if msg.header.frame_id == "end":
            done.set()
            return
        lat.setdefault(msg.header.frame_id, []).append(_age_ms(msg))

    def on_rgbd(msg: sensors.RgbdFrame) -> None:
        rgb = np.frombuffer(msg.color.data, np.uint8).reshape(msg.color.height, msg.color.width, 3)
        depth = np.frombuffer(msg.depth.data, "<u2").reshape(msg.depth.height, msg.depth.width)
        assert rgb.shape == (H, W, 3) and depth.shape == (H, W)
        phase = msg.header.frame_id
        lat.setdefault(phase, []).append(_age_ms(msg))
        fl = first_last.setdefault(phase, [time.monotonic(), 0.0])
        fl[1] = time.monotonic()

    bus.subscribe("robot/vslam/tracking", slam.TrackingState, on_small, qos=Qos.RELIABLE)
    bus.subscribe("robot/camera/rgbd", sensors.RgbdFrame, on_rgbd, qos=Qos.LATEST, depth=2)
    print("READY", flush=True)
    done.wait(120)
    print(json.dumps({"latency_ms": lat, "span_s": {k: v[1] - v[0] for k, v in first_last.items()},
                      "dropped_in_buffer": bus.stats()}), flush=True)
    bus.close()
    return 0


def _pct(xs: list[float], q: float) -> float:
    return float(np.percentile(np.asarray(xs), q)) if xs else float("nan")


def run_benchmark(n_small: int, n_rgbd: int) -> dict:
    port = 20000 + os.getpid() % 20000
    endpoint = f"tcp/127.0.0.1:{port}"
    # one publisher process owning both keys would break the one-publisher rule: use two buses
    pub_small_bus = ZenohBus("vslam", zenoh_config("peer", [endpoint], []))
    pub_rgbd_bus = ZenohBus("camera_ingest", zenoh_config("peer", ["tcp/127.0.0.1:0"], [endpoint]))
    sub = subprocess.Popen([sys.executable, "-m", "runtime.bench_bus", "--subscriber", endpoint],
                           stdout=subprocess.PIPE, text=True)
    assert sub.stdout is not None
    if sub.stdout.readline().strip() != "READY":
        raise SystemExit("subscriber did not start")
    small = pub_small_bus.publisher("robot/vslam/tracking", slam.TrackingState)
    rgbd = pub_rgbd_bus.publisher("robot/camera/rgbd", sensors.RgbdFrame)
    time.sleep(1.0)  # let the three sessions discover each other

    rng = np.random.default_rng(0)
    rgb_img = rng.integers(0, 255, (H, W, 3), dtype=np.uint8)
    depth_img = rng.integers(350, 4500, (H, W), dtype=np.uint16)

    def frame(phase: str, i: int) -> sensors.RgbdFrame:
        m = sensors.RgbdFrame(depth_scale=0.001)
        m.header.frame_id, m.header.seq = phase, i
        m.color.width, m.color.height, m.color.encoding, m.color.step = W, H, "rgb8", W * 3
        m.color.data = rgb_img.tobytes()
        m.depth.width, m.depth.height, m.depth.encoding, m.depth.step = W, H, "16UC1", W * 2
        m.depth.data = depth_img.tobytes()
        _stamp(m)
        return m

    def paced(n: int, hz: float, make, pub) -> float:
        t0 = time.monotonic()
        for i in range(n):
            target = t0 + i / hz
            while (d := target - time.monotonic()) > 0:
                time.sleep(min(d, 0.0005) if d < 0.002 else d - 0.001)
            pub.put(make(i))
        return time.monotonic() - t0

    def small_msg(i: int) -> slam.TrackingState:
        m = slam.TrackingState(state=slam.TRACKING_STATE_OK, associated_map_points=i % 500, inliers=80)
        m.header.frame_id, m.header.seq = "small", i
        _stamp(m)
        return m

    print(f"bench-bus: {n_small} small messages at 1 kHz ...", file=sys.stderr)
    paced(n_small, 1000.0, small_msg, small)
    time.sleep(0.3)
    print(f"bench-bus: {n_rgbd} RGB-D frames at 60 Hz ...", file=sys.stderr)
    paced(n_rgbd, 60.0, lambda i: frame("rgbd_60", i), rgbd)
    time.sleep(0.5)
    print(f"bench-bus: {n_rgbd} RGB-D frames unpaced ...", file=sys.stderr)
    t_burst = paced(n_rgbd, 1e9, lambda i: frame("rgbd_max", i), rgbd)
    time.sleep(1.0)
    end = slam.TrackingState()
    end.header.frame_id = "end"
    small.put(end)
    out, _ = sub.communicate(timeout=60)
    pub_small_bus.close()
    pub_rgbd_bus.close()
    res = json.loads(out.strip().splitlines()[-1])
    lat, span = res["latency_ms"], res["span_s"]
    s, r60, rmax = lat.get("small", []), lat.get("rgbd_60", []), lat.get("rgbd_max", [])
    return {
        "small_p50_ms": round(_pct(s, 50), 3), "small_p99_ms": round(_pct(s, 99), 3),
        "small_received": len(s), "small_sent": n_small,
        "rgbd_p50_ms": round(_pct(r60, 50), 3), "rgbd_p99_ms": round(_pct(r60, 99), 3),
        "rgbd_60_received": len(r60), "rgbd_60_sent": n_rgbd,
        "rgbd_fps": round((len(rmax) - 1) / span["rgbd_max"], 1) if len(rmax) > 1 and span.get("rgbd_max") else 0.0,
        "rgbd_publish_fps": round(n_rgbd / t_burst, 1),
        "rgbd_max_received": len(rmax), "rgbd_max_sent": n_rgbd,
        "dropped": (n_small - len(s)) + (n_rgbd - len(r60)),
        "dropped_unpaced": n_rgbd - len(rmax),
        "frame_bytes": W * H * 3 + W * H * 2, "transport": "zenoh peer tcp loopback",
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--subscriber", metavar="ENDPOINT", help=argparse.SUPPRESS)
    ap.add_argument("--small", type=int, default=2000)
    ap.add_argument("--frames", type=int, default=300)
    a = ap.parse_args()
    if a.subscriber:
        return run_subscriber(a.subscriber)
    r = run_benchmark(a.small, a.frames)
    print(f"{'measure':<36}{'value':>12}")
    rows = [
        ("small msg latency p50 [ms]", r["small_p50_ms"]), ("small msg latency p99 [ms]", r["small_p99_ms"]),
        ("small msgs received / sent", f"{r['small_received']}/{r['small_sent']}"),
        ("RGB-D @60 Hz latency p50 [ms]", r["rgbd_p50_ms"]), ("RGB-D @60 Hz latency p99 [ms]", r["rgbd_p99_ms"]),
        ("RGB-D @60 Hz received / sent", f"{r['rgbd_60_received']}/{r['rgbd_60_sent']}"),
        ("RGB-D unpaced received fps", r["rgbd_fps"]), ("RGB-D unpaced publish fps", r["rgbd_publish_fps"]),
        ("RGB-D unpaced received / sent", f"{r['rgbd_max_received']}/{r['rgbd_max_sent']}"),
        ("dropped (small + paced RGB-D)", r["dropped"]),
    ]
    for name, v in rows:
        print(f"{name:<36}{v!s:>12}")
    print(json.dumps(r))
    return 0


if __name__ == "__main__":
    sys.exit(main())
