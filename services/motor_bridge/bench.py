"""Motor bridge benchmark: command-to-telemetry round trip and odometry rate.

    python -m motor_bridge.bench [--seconds S] [--rate HZ] [--world W]

1. Serial round trip through the paced Arduino stand-in (`python -m replay.standin`, the firmware's
   core on the physics, 115200 baud paced both ways) and through the unmodified firmware in simavr
   (`firmware/build/fw_harness`, when built): the bridge's port opener (pyserial) and stream decoder
   send WHEEL_CMD frames at --rate Hz on average (jittered period), each with a new sequence number, and time until a telemetry
   frame reports that number (or a later one) as `last_cmd_seq`, the board's last-applied command.
   This includes the line time both ways (12 + 70 bytes at 11.5 bytes/ms) and the wait for the next
   50 Hz telemetry frame (0-20 ms), so ~7-27 ms is the floor on a real board.
2. Odometry rate: the bridge as a process (`python -m motor_bridge`) against the stand-in, with a real
   Zenoh router; robot/drive/odom messages counted by a client for --seconds.

Prints a table, then as the very last line one JSON object (serial_rtt_p50_ms, serial_rtt_p99_ms,
simavr_rtt_p50_ms, simavr_rtt_p99_ms, odom_hz, ... and the parameters).
"""

from __future__ import annotations

import argparse
import json
import os
import random
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import boardproto as bp
from motor_bridge.node import open_serial
from runtime.robot import REPO_ROOT

HARNESS = REPO_ROOT / "firmware" / "build" / "fw_harness"
ELF = REPO_ROOT / "firmware" / "build" / "robot_board.elf"


def percentile(values: list[float], q: float) -> float:
    s = sorted(values)
    if not s:
        return float("nan")
    k = (len(s) - 1) * q
    lo = int(k)
    hi = min(lo + 1, len(s) - 1)
    return s[lo] + (s[hi] - s[lo]) * (k - lo)


def seq_reached(echo: int, seq: int) -> bool:
    """echo is seq or later, modulo 2**16."""
    return ((echo - seq) & 0xFFFF) < 0x8000


def round_trips(port_path: str, seconds: float, rate: float, baud: int = 115200) -> dict:
    """Send WHEEL_CMD at `rate` for `seconds`; RTT of each until echoed as last_cmd_seq in telemetry."""
    port = open_serial(port_path, baud)
    reader = bp.FrameReader()
    pending: dict[int, float] = {}
    rtts: list[float] = []
    lock = threading.Lock()
    stop = threading.Event()
    telemetry = [0]

    def pump() -> None:
        while not stop.is_set():
            data = port.read(max(1, port.in_waiting))  # as the bridge reads: never wait out the timeout
            now = time.perf_counter()
            for f in reader.feed(data):
                if isinstance(f, bp.Telemetry):
                    telemetry[0] += 1
                    with lock:
                        for s in [s for s in pending if seq_reached(f.last_cmd_seq, s)]:
                            rtts.append(now - pending.pop(s))

    # wait for the board to be up (telemetry flowing) before timing anything
    end = time.monotonic() + 5.0
    while telemetry[0] == 0 and time.monotonic() < end:
        for f in reader.feed(port.read(512)):
            if isinstance(f, bp.Telemetry):
                telemetry[0] += 1
    if telemetry[0] == 0:
        port.close()
        raise RuntimeError(f"no telemetry from {port_path}")
    th = threading.Thread(target=pump, daemon=True)
    th.start()
    seq, sent = 0, 0
    rng = random.Random(0)
    t_next = time.perf_counter()
    t_end = t_next + seconds
    while time.perf_counter() < t_end:
        seq = (seq + 1) & 0xFFFF or 1
        sign = 1.0 if (sent // 20) % 2 == 0 else -1.0  # turn in place, reversing every second
        wire = bp.encode_wheel_command(seq, -2.0 * sign, 2.0 * sign)
        with lock:
            pending[seq] = time.perf_counter()
        port.write(wire)
        sent += 1
        # jittered period (0.5-1.5 x): commands land at every phase of the 20 ms telemetry cycle, not
        # at the two phases a fixed 50 ms period would sample
        t_next += (0.5 + rng.random()) / rate
        time.sleep(max(0.0, t_next - time.perf_counter()))
    port.write(bp.encode_wheel_command((seq + 1) & 0xFFFF, 0.0, 0.0))
    time.sleep(0.1)
    stop.set()
    th.join(1.0)
    port.close()
    return {"sent": sent, "echoed": len(rtts), "rtt_ms": [1000.0 * r for r in rtts],
            "decode_errors": sum(reader.errors.values())}


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait_link(link: Path, proc: subprocess.Popen, timeout: float = 10.0) -> None:
    end = time.monotonic() + timeout
    while not link.is_symlink():
        if proc.poll() is not None or time.monotonic() > end:
            raise RuntimeError(f"stand-in did not come up: {proc.stderr.read() if proc.stderr else ''}")
        time.sleep(0.05)


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(5)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def start_standin(world: str, link: Path, *extra: str) -> subprocess.Popen:
    p = subprocess.Popen([sys.executable, "-m", "replay.standin", "--world", world, "--pty-link", str(link), *extra],
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    _wait_link(link, p)
    return p


def bench_standin(world: str, seconds: float, rate: float, tmp: Path) -> dict:
    link = tmp / "standin"
    p = start_standin(world, link)
    try:
        return round_trips(str(link), seconds, rate)
    finally:
        _stop(p)


def bench_simavr(seconds: float, rate: float, tmp: Path) -> dict | None:
    if not (HARNESS.exists() and ELF.exists()):
        return None
    p = subprocess.Popen([str(HARNESS), "--ir", "400,400,400,400,400,400", str(ELF)], stdout=subprocess.PIPE,
                         stderr=subprocess.DEVNULL, text=True)
    try:
        line = p.stdout.readline().strip()
        if not line.startswith("PTY "):
            raise RuntimeError(f"harness said {line!r}")
        return round_trips(line.split()[1], seconds, rate)
    finally:
        _stop(p)
        p.stdout.close()


def bench_odom(world: str, seconds: float, tmp: Path) -> dict:
    from runtime.bus import Role
    from runtime.bus.zenoh_bus import ZenohBus, zenoh_config
    from runtime.clock import from_timestamp
    from runtime.msgs import drive

    port = free_port()
    endpoint = f"tcp/127.0.0.1:{port}"
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    procs: list[subprocess.Popen] = []
    link = tmp / "odom_standin"
    try:
        procs.append(subprocess.Popen([sys.executable, "-m", "router"], stdout=subprocess.DEVNULL,
                                      stderr=subprocess.DEVNULL,
                                      env=dict(env, ROBOT_SERVICE="router", ROBOT_BUS__LISTEN=json.dumps([endpoint]))))
        procs.append(start_standin(world, link))
        procs.append(subprocess.Popen([sys.executable, "-m", "motor_bridge"], stdout=subprocess.DEVNULL,
                                      stderr=subprocess.DEVNULL,
                                      env=dict(env, ROBOT_SERVICE="motor_bridge", ROBOT_PORT=str(link),
                                               ROBOT_BUS__CONNECT=json.dumps([endpoint]))))
        time.sleep(1.0)
        bus = ZenohBus("bench", zenoh_config("client", [], [endpoint]), Role.EVALUATOR)
        arrivals: list[float] = []
        stamps: list[float] = []
        lock = threading.Lock()

        def on_odom(m) -> None:
            with lock:
                arrivals.append(time.perf_counter())
                stamps.append(from_timestamp(m.header.stamp))

        bus.subscribe("robot/drive/odom", drive.Odometry, on_odom)
        end = time.monotonic() + 10.0
        while not arrivals and time.monotonic() < end:
            time.sleep(0.05)
        with lock:
            arrivals.clear()
            stamps.clear()
        time.sleep(seconds)
        with lock:
            a, st = list(arrivals), list(stamps)
        bus.close()
        # publication to delivery on the bus, both on this host's wall clock
        lat = [1000.0 * (ar_wall - s) for ar_wall, s in zip(_to_wall(a), st, strict=True)]
        dts = [1000.0 * (b - x) for x, b in zip(a, a[1:], strict=False)]
        hz = (len(a) - 1) / (a[-1] - a[0]) if len(a) > 1 else 0.0
        return {"odom_hz": hz, "odom_messages": len(a), "odom_gap_p99_ms": percentile(dts, 0.99),
                "odom_bus_latency_p50_ms": percentile(lat, 0.5)}
    finally:
        for p in reversed(procs):
            _stop(p)


def _to_wall(perf: list[float]) -> list[float]:
    off = time.time() - time.perf_counter()
    return [p + off for p in perf]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m motor_bridge.bench", description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=10.0, help="measuring time per link [s]")
    ap.add_argument("--rate", type=float, default=20.0, help="WHEEL_CMD rate [Hz] (the bridge's default)")
    ap.add_argument("--world", default="maze")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="bench-bridge-") as d:
        tmp = Path(d)
        st = bench_standin(args.world, args.seconds, args.rate, tmp)
        sa = bench_simavr(args.seconds, args.rate, tmp)
        od = bench_odom(args.world, min(args.seconds, 5.0), tmp)

    rows = [("stand-in (paced pty)", st)] + ([("simavr (firmware ELF)", sa)] if sa else [])
    print(f"{'link':<24} {'sent':>6} {'echoed':>7} {'p50 ms':>8} {'p99 ms':>8} {'max ms':>8} {'errors':>7}")
    for name, r in rows:
        print(f"{name:<24} {r['sent']:>6} {r['echoed']:>7} {percentile(r['rtt_ms'], 0.5):>8.2f} "
              f"{percentile(r['rtt_ms'], 0.99):>8.2f} {max(r['rtt_ms'], default=float('nan')):>8.2f} "
              f"{r['decode_errors']:>7}")
    if sa is None:
        print(f"simavr: skipped ({HARNESS} or {ELF} missing: run `make -C firmware all harness`)")
    print(f"odometry: {od['odom_hz']:.2f} Hz over {od['odom_messages']} messages (bridge process, Zenoh), "
          f"largest gap p99 {od['odom_gap_p99_ms']:.1f} ms, stamp-to-delivery p50 {od['odom_bus_latency_p50_ms']:.2f} ms")

    def r2(x: float | None) -> float | None:
        return None if x is None or x != x else round(x, 3)

    out = {
        "serial_rtt_p50_ms": r2(percentile(st["rtt_ms"], 0.5)),
        "serial_rtt_p99_ms": r2(percentile(st["rtt_ms"], 0.99)),
        "simavr_rtt_p50_ms": r2(percentile(sa["rtt_ms"], 0.5)) if sa else None,
        "simavr_rtt_p99_ms": r2(percentile(sa["rtt_ms"], 0.99)) if sa else None,
        "odom_hz": r2(od["odom_hz"]),
        "odom_gap_p99_ms": r2(od["odom_gap_p99_ms"]),
        "serial_echoed_fraction": r2(st["echoed"] / max(1, st["sent"])),
        "simavr_echoed_fraction": r2(sa["echoed"] / max(1, sa["sent"])) if sa else None,
        "params": {"seconds": args.seconds, "cmd_rate_hz": args.rate, "baud": 115200, "telemetry_hz": 50,
                   "world": args.world, "simavr": sa is not None},
    }
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
