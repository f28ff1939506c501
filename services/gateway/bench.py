"""make bench-gateway: GET /status throughput and latency under load, and POST /estop to a zero wheel command.

The stack runs as processes (a router on a free port and the services of deploy/stack.yaml: simulator with
its Arduino stand-in on a pty, camera ingest, VSLAM, mapper, planner, executive and the gateway), except the
motor bridge, which runs in this process so that the moment it writes the zero WHEEL_CMD to the serial port
is timestamped on the same clock as the HTTP request. Each service gets the CPU priority `robotctl run` gives it
(deploy/stack.yaml's `nice`, applied by runtime.priority to its session's autogroup and its threads; the table
lists what was applied); `--no-priority` starts them all at nice 0, for a comparison.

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
import math
import os
import re
import resource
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
from runtime.priority import Priority, apply_nice, autogroup_of
from runtime.proc import die_with_parent
from runtime.robot import REPO_ROOT
from runtime.threads import single_threaded_math

TOKEN = "bench-token-" + "0" * 20


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def percentile(xs: list[float], q: float) -> float:
    s = sorted(xs)
    return s[min(len(s) - 1, int(round(q / 100 * (len(s) - 1))))]


class Stack:
    def __init__(self, tmp: Path, services: list[str] | None, priority: bool = True, stack_file: Path = DEFAULT_STACK):
        self.tmp = tmp
        self.port = free_port()
        self.http_port = free_port()
        self.link = tmp / "arduino"
        self.procs: list[subprocess.Popen] = []
        self.pids: dict[str, int] = {}
        self.priorities: dict[str, Priority] = {}  # as `robotctl run` gives them (deploy/stack.yaml's `nice`)
        spec = load_stack(stack_file)
        self.router_nice = spec.router_nice if priority else 0
        self.priority = priority
        self.services = [s for s in spec.services if s.enabled and s.name != "motor_bridge"
                         and (services is None or s.name in services)]

    def env(self, name: str, extra: dict) -> dict:
        env = dict(os.environ, ROBOT_SERVICE=name, ROBOT_BUS__CONNECT=json.dumps([f"tcp/127.0.0.1:{self.port}"]),
                   PYTHONUNBUFFERED="1")
        env.update(extra)
        return single_threaded_math(env)  # as `robotctl run` and the image run the services

    def start(self) -> None:
        env = self.env("router", {"ROBOT_BUS__LISTEN": json.dumps([f"tcp/127.0.0.1:{self.port}"])})
        env.pop("ROBOT_BUS__CONNECT")
        self._spawn("router", "router", [], env, self.router_nice)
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
            self._spawn(s.name, s.module, s.args, self.env(s.name, extra), s.nice if self.priority else 0)

    def pid(self, name: str) -> int:
        return self.procs[self.pids[name]].pid

    def _spawn(self, name, module, args, env, nice: int) -> None:
        log = open(self.tmp / f"{name}.log", "w")  # noqa: SIM115
        self.pids[name] = len(self.procs)
        self.procs.append(subprocess.Popen([sys.executable, "-m", module, *args], env=env, stdout=log,
                                           stderr=subprocess.STDOUT, start_new_session=True, cwd=REPO_ROOT,
                                           preexec_fn=die_with_parent))
        self.priorities[name] = apply_nice(self.procs[-1].pid, nice)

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
                try:
                    p.wait(30)  # a starved process can take a while to go even after SIGKILL (seen at load 35)
                except subprocess.TimeoutExpired:
                    print(f"bench-gateway: pid {p.pid} ({p.args[-1]}) still there after SIGKILL", file=sys.stderr)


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
    received: list[tuple[float, float]] = []  # (monotonic receipt, the gateway's wall stamp) of each engage
    lock = threading.Condition()  # notified on every write: the bench waits without polling (no CPU, no GIL)

    class TimedBridge(MotorBridgeNode):
        def on_estop(self, msg) -> None:
            if msg.engaged:
                with lock:
                    received.append((time.monotonic(), msg.header.stamp.seconds + msg.header.stamp.nanos * 1e-9))
            super().on_estop(msg)

        def _write_command(self, left: float, right: float) -> None:
            super()._write_command(left, right)
            with lock:
                writes.append((time.monotonic(), left, right))
                lock.notify_all()
                if len(writes) > 20000:
                    del writes[:10000]

    settings = MotorBridgeSettings(port=str(stack.link), estop_latch=True, service="motor_bridge")
    bus = ZenohBus("motor_bridge", zenoh_config("client", [], [f"tcp/127.0.0.1:{stack.port}"]), Role.SERVICE)
    node = TimedBridge(bus, settings)
    node.start()

    def wait_write(t0: float, pred, timeout: float) -> float | None:
        """The time of the first write at or after t0 with pred(left, right), waiting up to `timeout`."""
        end = time.monotonic() + timeout
        with lock:
            while True:
                hit = None
                for t, left, right in writes[::-1]:
                    if t < t0:
                        break
                    if pred(left, right):
                        hit = t
                if hit is not None:
                    return hit
                rest = end - time.monotonic()
                if rest <= 0:
                    return None
                lock.wait(rest)

    def engages_since(t0: float) -> list[tuple[float, float]]:
        with lock:
            return [r for r in received if r[0] >= t0]

    return node, wait_write, engages_since


WRK_PACED = """-- every connection waits {delay} ms after each response before its next request
function delay()
  return {delay}
end
"""


def run_wrk(port: int, seconds: float, connections: int, threads: int, pace_ms: int = 0) -> dict:
    """wrk on GET /status; with `pace_ms`, each connection waits that long after every response (a Lua `delay`):
    an offered rate of about connections / (pace + latency) instead of a closed loop. wrk's own CPU is measured."""
    args = ["wrk", f"-t{threads}", f"-c{connections}", f"-d{seconds:g}s", "--latency", "--timeout", "5s"]
    script = None
    if pace_ms:
        script = tempfile.NamedTemporaryFile("w", prefix="bench-gateway-pace-", suffix=".lua", delete=False)  # noqa: SIM115
        script.write(WRK_PACED.format(delay=int(pace_ms)))
        script.close()
        args += ["-s", script.name]
    ru0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.monotonic()
    try:
        proc = subprocess.Popen([*args, f"http://127.0.0.1:{port}/api/v1/status"], stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)
        # wrk's own threads: how long they waited for a CPU (a response read late is latency wrk counts)
        time.sleep(min(0.5, seconds / 4))
        w0, tw0 = _safe_sched(proc.pid), time.monotonic()
        time.sleep(max(0.0, seconds - 2 * min(0.5, seconds / 4)))
        w1, tw1 = _safe_sched(proc.pid), time.monotonic()
        text, _ = proc.communicate(timeout=seconds + 60)
        wall = time.monotonic() - t0
        ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    finally:
        if script is not None:
            os.unlink(script.name)
    rps = float(re.search(r"Requests/sec:\s+([\d.]+)", text).group(1))
    lat = {m.group(1): _ms(m.group(2), m.group(3)) for m in re.finditer(r"^\s+(50|75|90|99)%\s+([\d.]+)(us|ms|s)\s*$",
                                                                          text, re.M)}
    errors = re.search(r"Non-2xx or 3xx responses:\s+(\d+)", text)
    sock = re.search(r"Socket errors: connect (\d+), read (\d+), write (\d+), timeout (\d+)", text)
    total = int(re.search(r"(\d+) requests in", text).group(1))
    return {"rps": rps, "p50_ms": lat.get("50"), "p90_ms": lat.get("90"), "p99_ms": lat.get("99"), "requests": total,
            "non_2xx": int(errors.group(1)) if errors else 0,
            "socket_errors": sum(map(int, sock.groups())) if sock else 0, "raw": text,
            "wrk_waited_for_cpu": sched_during(w0, w1, tw1 - tw0)["busiest_thread_waited_for_cpu"] if w0 and w1
            else None, "wall_s": wall, "wrk_cpu_s": ru.ru_utime + ru.ru_stime - ru0.ru_utime - ru0.ru_stime}


def thread_sched(pid: int) -> dict[int, tuple[float, float, int]]:
    """Per thread of `pid`: (seconds on a CPU, seconds runnable but waiting for one, times it got a CPU) so far
    (/proc/.../schedstat)."""
    out = {}
    for task in Path(f"/proc/{pid}/task").iterdir():
        try:
            run_ns, wait_ns, slices = (int(x) for x in (task / "schedstat").read_text().split())
        except (OSError, ValueError):
            continue
        out[int(task.name)] = (run_ns / 1e9, wait_ns / 1e9, slices)
    return out


def _safe_sched(pid: int) -> dict:
    try:
        return thread_sched(pid)
    except OSError:  # it has ended
        return {}


def sched_during(before: dict, after: dict, seconds: float) -> dict:
    """A process's busiest thread during a window (the gateway's: its HTTP event loop under wrk): the share of the
    window it ran and the share it was runnable but waited for a CPU (other processes had the cores)."""
    zero = (0.0, 0.0, 0)
    deltas = [tuple(a - b for a, b in zip(after[t], before.get(t, zero), strict=True)) for t in after]
    run, wait, _ = max(deltas, default=zero)
    slices = sum(d[2] for d in deltas)
    return {"busiest_thread_ran": run / seconds, "busiest_thread_waited_for_cpu": wait / seconds,
            "all_threads_waited_for_cpu_s": sum(d[1] for d in deltas),
            # how long a thread of the process, once runnable, waited for a CPU on average (a wake-up's delay)
            "mean_wait_for_cpu_ms": sum(d[1] for d in deltas) / slices * 1000 if slices else None}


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
    ap.add_argument("--pace-ms", type=int, default=50, help="paced wrk run: each connection waits this long after "
                    "each response (about connections / pace offered: 1000 req/s at 50 x 50 ms); 0: none")
    ap.add_argument("--paced-duration", type=float, default=10.0, help="paced wrk run [s]")
    ap.add_argument("--idle", type=float, default=3.0, help="measure the gateway's CPU without HTTP load first [s]")
    ap.add_argument("--trials", type=int, default=40, help="e-stop trials")
    ap.add_argument("--services", default="", help="comma-separated stack services (default: all but the bridge)")
    ap.add_argument("--keep", action="store_true", help="keep the logs folder")
    ap.add_argument("--stack", type=Path, default=DEFAULT_STACK, help="stack file (services, settings, nice)")
    ap.add_argument("--no-priority", action="store_true", help="start every service at nice 0 (not as the product "
                    "does: for a comparison with deploy/stack.yaml's priorities)")
    a = ap.parse_args(argv)
    if shutil.which("wrk") is None:
        print("bench-gateway: wrk is not installed (Debian package wrk; `make setup` installs it)", file=sys.stderr)
        return 2
    tmp = Path(tempfile.mkdtemp(prefix="bench-gateway-"))
    stack = Stack(tmp, [s for s in a.services.split(",") if s] or None, priority=not a.no_priority, stack_file=a.stack)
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
        node, wait_write, engages_since = start_bridge(stack)
        api = Http(stack.http_port)
        while time.monotonic() < end and not api.request("GET", "/status")[1]["services"].get("executive"):
            time.sleep(0.3)
        gw_pid = stack.pid("gateway")
        c0, t0 = cpu_seconds(gw_pid), time.monotonic()
        time.sleep(a.idle)
        idle_cores = (cpu_seconds(gw_pid) - c0) / (time.monotonic() - t0)  # the bus inputs alone, no HTTP
        print("stack up; wrk on GET /api/v1/status ...", flush=True)

        def measured(pace_ms: int, seconds: float) -> dict:
            c0, t0, s0 = cpu_seconds(gw_pid), time.monotonic(), thread_sched(gw_pid)
            w = run_wrk(stack.http_port, seconds, a.connections, a.threads, pace_ms)
            c1, t1, s1 = cpu_seconds(gw_pid), time.monotonic(), thread_sched(gw_pid)
            w["gw_cpu_ms_per_req"] = (c1 - c0) / max(1, w["requests"]) * 1000
            w["gw_cores"] = (c1 - c0) / (t1 - t0)
            w["wrk_cores"] = w["wrk_cpu_s"] / w["wall_s"]
            w.update(sched_during(s0, s1, t1 - t0))
            return w

        load0 = os.getloadavg()[0]
        w = measured(0, a.duration)
        load1 = os.getloadavg()[0]
        paced = measured(a.pace_ms, a.paced_duration) if a.pace_ms else None
        api = Http(stack.http_port)  # a fresh connection: the one above sat idle beyond the keep-alive

        from runtime.bus import Role
        from runtime.bus.zenoh_bus import ZenohBus, zenoh_config
        from runtime.msgs import drive

        tool = ZenohBus("robotctl", zenoh_config("client", [], [f"tcp/127.0.0.1:{stack.port}"]), Role.TOOL)
        from runtime.msgs import system

        health: list = []  # the gateway's health counters (cumulative): its garbage collections
        tool.subscribe("robot/health/status/gateway", system.HealthStatus,
                       lambda m: m.counters and health.append(dict(m.counters)))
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
        parts: list[dict] = []
        misses = 0
        print(f"e-stop trials ({a.trials}) ...", flush=True)
        # what the e-stop path's processes waited for a CPU during the trials: the gateway, the router, this process
        # (the motor bridge, with the bench's own driving and timing threads)
        path_pids = {"gateway": gw_pid, "router": stack.pid("router"), "bridge": os.getpid()}
        es0, ets0 = {k: _safe_sched(v) for k, v in path_pids.items()}, time.monotonic()
        for i in range(a.trials):
            api.request("DELETE", "/estop")
            driving.set()
            t_rel = time.monotonic()
            if wait_write(t_rel, lambda left, right: abs(left) > 0, 10.0) is None:
                misses += 1
                continue
            time.sleep(0.1 + 0.05 * (i % 5))  # a little later each time: phases against the bridge's 50 ms tick
            t0, t0_wall = time.monotonic(), time.time()
            code, _ = api.request("POST", "/estop", {"reason": f"bench trial {i}"})
            t_resp = time.monotonic()
            zero = wait_write(t0, lambda left, right: left == 0 and right == 0, 5.0)
            driving.clear()
            if code != 200 or zero is None:
                misses += 1
                continue
            lat.append((zero - t0) * 1000)
            got = engages_since(t0)
            # where the time went: the gateway's publish (its wall-clock stamp on the message), the bridge's receipt,
            # the zero written; and when the HTTP response came back
            parts.append({"total": (zero - t0) * 1000, "response": (t_resp - t0) * 1000,
                          "published": (got[0][1] - t0_wall) * 1000 if got else None,
                          "received": (got[0][0] - t0) * 1000 if got else None})
        stop.set()
        es1, ets1 = {k: _safe_sched(v) for k, v in path_pids.items()}, time.monotonic()
        estop_waits = {k: sched_during(es0[k], es1[k], ets1 - ets0) for k in path_pids if es0[k] and es1[k]}
        api.request("DELETE", "/estop")
        n_health, end = len(health), time.monotonic() + 5
        while len(health) == n_health and time.monotonic() < end:  # one report after everything
            time.sleep(0.1)
        gc_counts = {k: v for k, v in (health[-1] if health else {}).items() if k.startswith("gc_")}
        tool.close()
    finally:
        if node is not None:
            node.stop()
        stack.stop()
        if not a.keep:
            shutil.rmtree(tmp, ignore_errors=True)

    def r(v, n=2):
        return None if v is None else round(v, n)

    def segments() -> dict | None:
        """Each stretch of the e-stop path on its own, over the trials: the gateway (POST sent -> published), the
        bus (published -> the bridge's callback: router, the bridge's receive and dispatcher threads), the
        bridge (callback -> zero written)."""
        full = [p for p in parts if p["published"] is not None and p["received"] is not None]
        if not full:
            return None
        seg = {"gateway": [p["published"] for p in full], "bus": [p["received"] - p["published"] for p in full],
               "bridge": [p["total"] - p["received"] for p in full]}
        return {k: {"p50": r(statistics.median(v)), "max": r(max(v))} for k, v in seg.items()}

    def slowest_parts() -> dict | None:
        if not parts:
            return None
        worst = max(parts, key=lambda p: p["total"])
        return {k: r(v) for k, v in worst.items()}

    rows = [(f"GET /status, closed loop ({a.connections} connections, {a.threads} wrk threads, {a.duration:g} s)",
             None, None)]

    def wrk_rows(x: dict) -> list:
        return [("  requests/s", x["rps"], ".0f"), ("  latency p50 [ms]", x["p50_ms"], ".2f"),
                ("  latency p90 [ms]", x["p90_ms"], ".2f"), ("  latency p99 [ms]", x["p99_ms"], ".2f"),
                ("  requests (non-2xx + socket errors)", f"{x['requests']} ({x['non_2xx'] + x['socket_errors']})", ""),
                ("  gateway CPU per request [ms]", x["gw_cpu_ms_per_req"], ".3f"),
                ("  gateway CPU [cores]", x["gw_cores"], ".2f"),
                ("  gateway busiest thread ran [share]", x["busiest_thread_ran"], ".2f"),
                ("  ... runnable, waiting for a CPU [share]", x["busiest_thread_waited_for_cpu"], ".2f"),
                ("  gateway threads' mean wait for a CPU [ms]", x["mean_wait_for_cpu_ms"] or 0.0, ".3f"),
                ("  wrk CPU [cores]", x["wrk_cores"], ".2f"),
                ("  wrk's busiest thread waited for a CPU [share]", x["wrk_waited_for_cpu"] or 0.0, ".2f")]

    rows += wrk_rows(w)
    if paced is not None:
        rows.append((f"GET /status, paced (each connection waits {a.pace_ms} ms after a response; "
                     f"~{a.connections * 1000 // max(1, a.pace_ms)} req/s offered at most, {a.paced_duration:g} s)",
                     None, None))
        rows += wrk_rows(paced)
    rows.append((f"POST /estop -> zero WHEEL_CMD at the bridge ({len(lat)} trials, {misses} missed)", None, None))
    if lat:
        rows += [("  p50 [ms]", statistics.median(lat), ".2f"), ("  p99 [ms]", percentile(lat, 99), ".2f"),
                 ("  max [ms]", max(lat), ".2f")]
        worst = slowest_parts()
        for k, label in (("published", "gateway published"), ("received", "bridge received"),
                         ("response", "HTTP response back")):
            if worst.get(k) is not None:
                rows.append((f"    slowest trial: {label} at [ms]", worst[k], ".2f"))
        med = {k: statistics.median([p[k] for p in parts if p[k] is not None] or [math.nan])
               for k in ("published", "received", "response")}
        rows += [("  median: gateway published at [ms]", med["published"], ".2f"),
                 ("  median: bridge received at [ms]", med["received"], ".2f"),
                 ("  median: HTTP response back at [ms]", med["response"], ".2f")]
        for k, v in (segments() or {}).items():
            rows.append((f"  {k} stretch p50 / max [ms]", f"{v['p50']:.2f} / {v['max']:.2f}", ""))
        for k, v in estop_waits.items():
            rows.append((f"  during the trials, {k}: mean / busiest thread's wait for a CPU",
                         f"{v['mean_wait_for_cpu_ms'] or 0.0:.3f} ms / {v['busiest_thread_waited_for_cpu']:.2f}", ""))
    rows.append(("gateway CPU with no HTTP load (bus inputs) [cores]", idle_cores, ".3f"))
    if gc_counts:
        rows += [("gateway full GC collections (whole bench)", gc_counts.get("gc_full_collections", 0), "d"),
                 ("  longest full GC pause [ms]", gc_counts.get("gc_full_pause_max_us", 0) / 1000, ".2f"),
                 ("  longest young GC pause [ms]", gc_counts.get("gc_young_pause_max_us", 0) / 1000, ".2f")]
    own = autogroup_of()
    rows.append(("CPU priority (deploy/stack.yaml `nice`, as `robotctl run`): autogroup / process nice"
                 if stack.priority else "CPU priority: --no-priority, every service at nice 0 (not as the product)",
                 None, None))
    for name, p in stack.priorities.items():
        rows.append((f"  {name} (nice {p.asked:+d})", p.applied(" / "), ""))
    rows.append(("  motor bridge (in this process, not re-niced)",
                 f"{own[1] if own else '-'} / {os.getpriority(os.PRIO_PROCESS, 0)}", ""))
    problems = [f"{name}: {msg}" for name, p in stack.priorities.items() for msg in p.problems]
    print()
    for label, v, fmt in rows:
        print(label if v is None else f"{label:<46} {format(v, fmt):>10}")
    for msg in problems:
        print(f"CPU priority not applied as asked: {msg}")
    print(f"load average (1 min) before wrk {load0:.1f}, after wrk {load1:.1f}, at the end {os.getloadavg()[0]:.1f} "
          f"on {os.cpu_count()} cores (all the machine's work counts)")
    result = {"status_rps": round(w["rps"], 1), "status_p50_ms": w["p50_ms"], "status_p99_ms": w["p99_ms"],
              "status_non_2xx": w["non_2xx"], "status_socket_errors": w["socket_errors"],
              "gateway_cpu_ms_per_status": round(w["gw_cpu_ms_per_req"], 3), "gateway_cores": round(w["gw_cores"], 2),
              "gateway_thread_ran": r(w["busiest_thread_ran"]),
              "gateway_thread_waited_for_cpu": r(w["busiest_thread_waited_for_cpu"]),
              "gateway_mean_wait_for_cpu_ms": r(w["mean_wait_for_cpu_ms"], 3),
              "wrk_cores": r(w["wrk_cores"]), "wrk_waited_for_cpu": r(w["wrk_waited_for_cpu"]),
              "paced_pace_ms": a.pace_ms if paced else None,
              "paced_status_rps": r(paced["rps"], 1) if paced else None,
              "paced_status_p50_ms": paced["p50_ms"] if paced else None,
              "paced_status_p99_ms": paced["p99_ms"] if paced else None,
              "paced_gateway_thread_waited_for_cpu": r(paced["busiest_thread_waited_for_cpu"]) if paced else None,
              "estop_to_stop_p50_ms": r(statistics.median(lat)) if lat else None,
              "estop_to_stop_p99_ms": r(percentile(lat, 99)) if lat else None,
              "estop_to_stop_max_ms": r(max(lat)) if lat else None,
              "estop_slowest_trial_ms": slowest_parts(), "estop_stretches_ms": segments(),
              "estop_waited_for_cpu": {k: {"mean_ms": r(v["mean_wait_for_cpu_ms"], 3),
                                           "busiest_thread": r(v["busiest_thread_waited_for_cpu"])}
                                       for k, v in estop_waits.items()} or None,
              "estop_trials": len(lat), "estop_missed": misses, "connections": a.connections,
              "wrk_threads": a.threads, "duration_s": a.duration,
              "gateway_idle_cores": r(idle_cores, 3), "gateway_gc": gc_counts or None,
              "services": [s.name for s in stack.services] + ["motor_bridge"],
              "priority": stack.priority,
              "priorities": {name: [p.autogroup, p.process] for name, p in stack.priorities.items()},
              "priority_problems": problems or None,
              "load_average_1m_before_wrk": round(load0, 1), "load_average_1m_after_wrk": round(load1, 1),
              "load_average_1m": round(os.getloadavg()[0], 1), "cores": os.cpu_count()}
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
