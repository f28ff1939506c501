"""make bench-gateway: GET /status throughput and latency under load, and POST /estop to a zero wheel command.

The stack runs as processes (a router on a free port and the services of deploy/stack.yaml: simulator with
its Arduino stand-in on a pty, camera ingest, VSLAM, mapper, planner, executive and the gateway), except the
motor bridge, which runs in this process so that the moment it writes the zero WHEEL_CMD to the serial port
is timestamped on the same clock as the HTTP request.

1. `wrk` (Debian; C, two threads: not the bottleneck) with 50 connections on GET /api/v1/status for
   `--duration` s: requests per second and the latency distribution (p50, p99).
2. `--trials` times: release the e-stop, drive at 0.1 m/s (cmd_vel at 20 Hz) until the bridge writes
   non-zero wheel speeds, then POST /api/v1/estop and take the time until the bridge writes a zero command.

A readable table, then the figures as one JSON object on the last line.
"""

from __future__ import annotations

import argparse
import http.client
import json
import os
import re
import shutil
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

from robotctl.stack import DEFAULT_STACK, load_stack, wait_port
from runtime.proc import die_with_parent
from runtime.robot import REPO_ROOT

TOKEN = "bench-token-" + "0" * 20


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def percentile(xs: list[float], q: float) -> float:
    s = sorted(xs)
    return s[min(len(s) - 1, int(round(q / 100 * (len(s) - 1))))]


class Stack:
    def __init__(self, tmp: Path, services: list[str] | None):
        self.tmp = tmp
        self.port = free_port()
        self.http_port = free_port()
        self.link = tmp / "arduino"
        self.procs: list[subprocess.Popen] = []
        self.pids: dict[str, int] = {}
        spec = load_stack(DEFAULT_STACK)
        self.services = [s for s in spec.services if s.enabled and s.name != "motor_bridge"
                         and (services is None or s.name in services)]

    def env(self, name: str, extra: dict) -> dict:
        env = dict(os.environ, ROBOT_SERVICE=name, ROBOT_BUS__CONNECT=json.dumps([f"tcp/127.0.0.1:{self.port}"]),
                   PYTHONUNBUFFERED="1")
        env.update(extra)
        return env

    def start(self) -> None:
        env = self.env("router", {"ROBOT_BUS__LISTEN": json.dumps([f"tcp/127.0.0.1:{self.port}"])})
        env.pop("ROBOT_BUS__CONNECT")
        self._spawn("router", "router", [], env)
        if not wait_port(self.port, 20):
            raise RuntimeError("the router did not start")
        for s in self.services:
            extra = dict(s.env)
            if s.name == "replay":
                extra["ROBOT_PTY_LINK"] = str(self.link)
            if s.name == "executive":
                extra["ROBOT_STATE_DIR"] = str(self.tmp / "executive")
            if s.name == "gateway":
                extra.update(ROBOT_PORT=str(self.http_port), ROBOT_DB_PATH=str(self.tmp / "gateway.sqlite"),
                             ROBOT_API_TOKEN=TOKEN)
            self._spawn(s.name, s.module, s.args, self.env(s.name, extra))

    def pid(self, name: str) -> int:
        return self.procs[self.pids[name]].pid

    def _spawn(self, name, module, args, env) -> None:
        log = open(self.tmp / f"{name}.log", "w")  # noqa: SIM115
        self.pids[name] = len(self.procs)
        self.procs.append(subprocess.Popen([sys.executable, "-m", module, *args], env=env, stdout=log,
                                           stderr=subprocess.STDOUT, start_new_session=True, cwd=REPO_ROOT,
                                           preexec_fn=die_with_parent))

    def stop(self) -> None:
        for p in reversed(self.procs):
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGTERM)
        end = time.monotonic() + 5
        for p in self.procs:
            try:
                p.wait(max(0.1, end - time.monotonic()))
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait(2)


class Http:
    """One kept-alive connection (what a client that cares about latency uses)."""

    def __init__(self, port: int):
        self.port = port
        self.conn = http.client.HTTPConnection("127.0.0.1", port, timeout=10)

    def request(self, method: str, path: str, body: dict | None = None) -> tuple[int, dict]:
        data = json.dumps(body).encode() if body is not None else None
        headers = {"Authorization": f"Bearer {TOKEN}"}
        if data is not None:
            headers["Content-Type"] = "application/json"
        for attempt in (1, 2):
            try:
                self.conn.request(method, f"/api/v1{path}", body=data, headers=headers)
                r = self.conn.getresponse()
                return r.status, json.loads(r.read() or b"null")
            except (http.client.RemoteDisconnected, ConnectionResetError, BrokenPipeError):
                # the server closes a connection idle beyond its keep-alive (uvicorn: 5 s), e.g. during wrk;
                # every request sent here is idempotent, so send it again on a new connection
                self.conn.close()
                self.conn = http.client.HTTPConnection("127.0.0.1", self.port, timeout=10)
                if attempt == 2:
                    raise
        raise AssertionError("unreachable")


def start_bridge(stack: Stack):
    """The motor bridge in this process; every wheel command it writes is timestamped."""
    from motor_bridge.node import MotorBridgeNode, MotorBridgeSettings
    from runtime.bus import Role
    from runtime.bus.zenoh_bus import ZenohBus, zenoh_config

    writes: list[tuple[float, float, float]] = []
    lock = threading.Lock()

    class TimedBridge(MotorBridgeNode):
        def _write_command(self, left: float, right: float) -> None:
            super()._write_command(left, right)
            with lock:
                writes.append((time.monotonic(), left, right))
                if len(writes) > 20000:
                    del writes[:10000]

    settings = MotorBridgeSettings(port=str(stack.link), estop_latch=True, service="motor_bridge")
    bus = ZenohBus("motor_bridge", zenoh_config("client", [], [f"tcp/127.0.0.1:{stack.port}"]), Role.SERVICE)
    node = TimedBridge(bus, settings)
    node.start()

    def since(t0: float) -> list[tuple[float, float, float]]:
        with lock:
            return [w for w in writes if w[0] >= t0]

    return node, since


def run_wrk(port: int, seconds: float, connections: int, threads: int) -> dict:
    out = subprocess.run(["wrk", f"-t{threads}", f"-c{connections}", f"-d{seconds:g}s", "--latency", "--timeout", "5s",
                          f"http://127.0.0.1:{port}/api/v1/status"], capture_output=True, text=True, timeout=seconds + 60)
    text = out.stdout
    rps = float(re.search(r"Requests/sec:\s+([\d.]+)", text).group(1))
    lat = {m.group(1): _ms(m.group(2), m.group(3)) for m in re.finditer(r"^\s+(50|75|90|99)%\s+([\d.]+)(us|ms|s)\s*$",
                                                                          text, re.M)}
    errors = re.search(r"Non-2xx or 3xx responses:\s+(\d+)", text)
    sock = re.search(r"Socket errors: connect (\d+), read (\d+), write (\d+), timeout (\d+)", text)
    total = int(re.search(r"(\d+) requests in", text).group(1))
    return {"rps": rps, "p50_ms": lat.get("50"), "p90_ms": lat.get("90"), "p99_ms": lat.get("99"), "requests": total,
            "non_2xx": int(errors.group(1)) if errors else 0,
            "socket_errors": sum(map(int, sock.groups())) if sock else 0, "raw": text}


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of a process so far (/proc/PID/stat)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _ms(v: str, unit: str) -> float:
    return float(v) * {"us": 1e-3, "ms": 1.0, "s": 1e3}[unit]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--duration", type=float, default=15.0, help="wrk run [s]")
    ap.add_argument("--connections", type=int, default=50)
    ap.add_argument("--threads", type=int, default=2, help="wrk threads")
    ap.add_argument("--trials", type=int, default=40, help="e-stop trials")
    ap.add_argument("--services", default="", help="comma-separated stack services (default: all but the bridge)")
    ap.add_argument("--keep", action="store_true", help="keep the logs folder")
    a = ap.parse_args(argv)
    if shutil.which("wrk") is None:
        print("bench-gateway: wrk is not installed (Debian package wrk; `make setup` installs it)", file=sys.stderr)
        return 2
    tmp = Path(tempfile.mkdtemp(prefix="bench-gateway-"))
    stack = Stack(tmp, [s for s in a.services.split(",") if s] or None)
    if not any(s.name == "gateway" for s in stack.services) or not any(s.name == "replay" for s in stack.services):
        print("bench-gateway: the services must include gateway and replay", file=sys.stderr)
        return 2
    print(f"bench-gateway: stack {', '.join(s.name for s in stack.services)} + motor bridge in this process; "
          f"logs in {tmp}", flush=True)
    node = None
    try:
        stack.start()
        end = time.monotonic() + 120
        while not stack.link.exists() and time.monotonic() < end:
            time.sleep(0.2)
        if not stack.link.exists():
            raise RuntimeError(f"the simulator's stand-in pty did not appear (see {tmp}/replay.log)")
        while time.monotonic() < end:
            try:
                if Http(stack.http_port).request("GET", "/healthz")[0] == 200:
                    break
            except OSError:
                time.sleep(0.3)
        node, since = start_bridge(stack)
        api = Http(stack.http_port)
        while time.monotonic() < end and not api.request("GET", "/status")[1]["services"].get("executive"):
            time.sleep(0.3)
        print("stack up; wrk on GET /api/v1/status ...", flush=True)
        gw_pid = stack.pid("gateway")
        c0, t0 = cpu_seconds(gw_pid), time.monotonic()
        w = run_wrk(stack.http_port, a.duration, a.connections, a.threads)
        c1, t1 = cpu_seconds(gw_pid), time.monotonic()
        w["gw_cpu_ms_per_req"] = (c1 - c0) / max(1, w["requests"]) * 1000
        w["gw_cores"] = (c1 - c0) / (t1 - t0)
        api = Http(stack.http_port)  # a fresh connection: the one above sat idle beyond the keep-alive

        from runtime.bus import Role
        from runtime.bus.zenoh_bus import ZenohBus, zenoh_config
        from runtime.msgs import drive

        tool = ZenohBus("robotctl", zenoh_config("client", [], [f"tcp/127.0.0.1:{stack.port}"]), Role.TOOL)
        cmd = tool.publisher("robot/drive/cmd_vel", drive.VelocityCommand)
        driving = threading.Event()
        stop = threading.Event()

        def drive_loop():
            while not stop.is_set():
                if driving.is_set():
                    cmd.put(drive.VelocityCommand(linear=0.1, angular=0.0, source="bench"))
                time.sleep(0.05)

        threading.Thread(target=drive_loop, daemon=True).start()
        lat: list[float] = []
        misses = 0
        print(f"e-stop trials ({a.trials}) ...", flush=True)
        for i in range(a.trials):
            api.request("DELETE", "/estop")
            driving.set()
            t_rel = time.monotonic()
            deadline = t_rel + 10
            while not any(abs(left) > 0 for _, left, _ in since(t_rel)) and time.monotonic() < deadline:
                time.sleep(0.01)
            if time.monotonic() >= deadline:
                misses += 1
                continue
            time.sleep(0.1 + 0.05 * (i % 5))  # a little later each time: phases against the bridge's 50 ms tick
            t0 = time.monotonic()
            code, _ = api.request("POST", "/estop", {"reason": f"bench trial {i}"})
            deadline = time.monotonic() + 5
            zero = None
            while zero is None and time.monotonic() < deadline:
                zero = next((t for t, left, right in since(t0) if left == 0 and right == 0), None)
                time.sleep(0.001)
            driving.clear()
            if code != 200 or zero is None:
                misses += 1
                continue
            lat.append((zero - t0) * 1000)
        stop.set()
        api.request("DELETE", "/estop")
        tool.close()
    finally:
        if node is not None:
            node.stop()
        stack.stop()
        if not a.keep:
            shutil.rmtree(tmp, ignore_errors=True)

    print()
    print(f"{'figure':<34} {'value':>10}")
    print(f"{'status requests/s (wrk)':<34} {w['rps']:>10.0f}")
    print(f"{'status latency p50 [ms]':<34} {w['p50_ms']:>10.2f}")
    print(f"{'status latency p99 [ms]':<34} {w['p99_ms']:>10.2f}")
    print(f"{'status requests (non-2xx, sock err)':<34} {w['requests']:>10d} ({w['non_2xx']}, {w['socket_errors']})")
    print(f"{'gateway CPU per status request [ms]':<34} {w['gw_cpu_ms_per_req']:>10.3f}")
    print(f"{'gateway CPU during wrk [cores]':<34} {w['gw_cores']:>10.2f}")
    if lat:
        print(f"{'POST /estop -> zero WHEEL_CMD p50 [ms]':<34} {statistics.median(lat):>10.2f}")
        print(f"{'POST /estop -> zero WHEEL_CMD p99 [ms]':<34} {percentile(lat, 99):>10.2f}")
        print(f"{'  max [ms]':<34} {max(lat):>10.2f}")
    print(f"{'e-stop trials (missed)':<34} {len(lat):>10d} ({misses})")
    print(f"load average while measuring: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores (other work counts)")
    result = {"status_rps": round(w["rps"], 1), "status_p50_ms": w["p50_ms"], "status_p99_ms": w["p99_ms"],
              "status_non_2xx": w["non_2xx"], "status_socket_errors": w["socket_errors"],
              "gateway_cpu_ms_per_status": round(w["gw_cpu_ms_per_req"], 3), "gateway_cores": round(w["gw_cores"], 2),
              "estop_to_stop_p50_ms": round(statistics.median(lat), 2) if lat else None,
              "estop_to_stop_p99_ms": round(percentile(lat, 99), 2) if lat else None,
              "estop_trials": len(lat), "estop_missed": misses, "connections": a.connections,
              "wrk_threads": a.threads, "duration_s": a.duration,
              "services": [s.name for s in stack.services] + ["motor_bridge"],
              "load_average_1m": round(os.getloadavg()[0], 1), "cores": os.cpu_count()}
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
